"""numba's on-disk cache, keyed on every source a module's kernels compile in.

numba keys a cached kernel on its own file's time stamp only, so a kernel that inlines or calls
a jitted function of another file (the lanes of ``sample_kernels``, the model of
``models/cartpole.py``) would load stale machine code after that other file changes. Each
module with ``cache=True`` kernels calls :func:`follow_sources` at its end: it finds the files
whose code its kernels reach (through their globals and closures, across modules), hashes them,
and drops the module's cache files when the hash differs from the one recorded beside them, so
the kernels compile afresh on their next call.
"""

from __future__ import annotations

import hashlib
import sys
import types
from pathlib import Path
from typing import Any

from numba.core.dispatcher import Dispatcher
from numba.core.extending import _Intrinsic

_STAMP = ".sources-"


def kernel_sources(module: types.ModuleType) -> list[Path]:
    """The source files whose code the module's jitted functions reach, its own first."""
    own = Path(module.__file__).resolve()
    files = {own}
    # (object, whether a kernel names it)
    stack: list[tuple[Any, bool]] = [(v, False) for v in vars(module).values()]
    seen: set[int] = set()
    while stack:
        obj, from_kernel = stack.pop()
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        if isinstance(obj, Dispatcher) or (from_kernel and isinstance(obj, types.FunctionType)):
            # A plain function that a kernel calls is one numba compiles in through an
            # ``overload`` or ``register_jitable`` (lane_math's sin and cos): its file counts.
            fn = obj.py_func if isinstance(obj, Dispatcher) else obj
            files.add(Path(fn.__code__.co_filename).resolve())
            stack.extend((v, True) for v in _referenced(fn))
        elif from_kernel and isinstance(obj, _Intrinsic):
            # An intrinsic's code generator is compiled into the kernel (the kernel team's
            # atomics): its file counts.
            files.add(Path(obj._defn.__code__.co_filename).resolve())
        elif isinstance(obj, types.ModuleType):
            # A kernel may read any attribute of a module it holds (numba resolves them when it
            # compiles): every jitted function there counts.
            stack.extend((v, True) for v in vars(obj).values() if isinstance(v, Dispatcher))
    # Not numba's or numpy's own jitted helpers, which change only with a version. A user's
    # task and the driver generated for it live outside this package and count.
    return [own, *sorted(f for f in files - {own} if not _library(f))]


def _library(path: Path) -> bool:
    """Whether ``path`` belongs to numba, numpy or scipy."""
    return any(part in ("numba", "numpy", "scipy") for part in path.parts)


def _referenced(fn: types.FunctionType) -> list[Any]:
    """The globals a function's code names (its nested functions' too) and its closure's
    contents."""
    names: set[str] = set()
    codes = [fn.__code__]
    while codes:
        code = codes.pop()
        names.update(code.co_names)
        codes.extend(c for c in code.co_consts if isinstance(c, types.CodeType))
    out = [fn.__globals__[n] for n in names if n in fn.__globals__]
    for cell in fn.__closure__ or ():
        try:
            out.append(cell.cell_contents)
        except ValueError:  # an empty cell
            pass
    return out


def sources_digest(files: list[Path]) -> str:
    """A short hash of the files' contents."""
    h = hashlib.sha256()
    for f in files:
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def follow_sources(module_name: str) -> bool:
    """Drop the cache files of ``module_name``'s kernels when a source they reach changed since
    the cache was written; True when it dropped them. The cache is wherever numba keeps the
    module's kernels: ``__pycache__`` beside the module, or under ``NUMBA_CACHE_DIR`` when that
    is set (numba's own locator says which)."""
    module = sys.modules[module_name]
    own = Path(module.__file__)
    digest = sources_digest(kernel_sources(module))
    dropped = False
    for cache in _cache_folders(module):
        dropped |= _drop_stale(cache, own.stem, digest)
    return dropped


def _cache_folders(module: types.ModuleType) -> list[Path]:
    """The folders numba caches ``module``'s own ``cache=True`` kernels in (one, in practice);
    ``__pycache__`` beside the module where none has a cache yet."""
    folders = {
        Path(obj._cache._cache_path)
        for obj in vars(module).values()
        if isinstance(obj, Dispatcher)
        and obj.py_func.__module__ == module.__name__
        and hasattr(obj._cache, "_cache_path")
    }
    return sorted(folders) or [Path(module.__file__).parent / "__pycache__"]


def _drop_stale(cache: Path, stem: str, digest: str) -> bool:
    """Drop ``stem``'s cache files in ``cache`` unless they were written from the sources of
    ``digest``; record the digest. True when files were dropped."""
    stamp = cache / f"{stem}{_STAMP}{digest}"
    if stamp.exists():
        return False
    dropped = False
    try:
        cache.mkdir(parents=True, exist_ok=True)
        for old in cache.glob(f"{stem}.*"):
            if old.suffix in (".nbi", ".nbc") or old.name.startswith(f"{stem}{_STAMP}"):
                dropped |= old.suffix in (".nbi", ".nbc")
                old.unlink(missing_ok=True)
        stamp.touch()
    except OSError:  # a read-only install: numba then caches elsewhere, or not at all
        return False
    return dropped
