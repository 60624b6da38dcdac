"""The next iteration's noise, drawn on a helper thread while the caller is between iterations.

The unscaled noise of an iteration (:func:`~logmppi_gym.agents.fused.sample_kernels.
standard_rows`: standard normals, or NLN's ``z_n exp(mu_ln + std_ln z_ln)``) depends on the
iteration's key and nothing else, not on the state or the nominal sequence. So while the caller
steps its environment, a core that the parallel kernel used and that now idles can draw the
next iteration's rows, in order; the fused driver then reads the rows drawn so far and draws
the rest itself. The values are the very ones the driver would draw (the same compiled
building block, stored to memory either way), so an episode is the same to the bit with and
without the helper, however far it got.

The helper is a thread that stays inside one ``nogil`` numba call for its whole life: it sleeps
on a Linux futex between jobs and never takes the GIL, so neither starting a job nor stopping
one waits for the interpreter. It runs at idle priority (``SCHED_IDLE``): it takes only time
no other thread wants, so it never slows the caller or the kernel's threads. After a job it
stays awake for a few milliseconds (at that priority), because the caller stops it just
before its kernel starts, and a virtual CPU that has gone to sleep is slow to wake for the
kernel's thread. The caller and the helper share an ``int32`` control word array and the
buffer; each side orders its accesses to them with full fences (``fence seq_cst``, which is
also a compiler barrier). Linux on x86-64 only: elsewhere :func:`available` is false and the
driver draws everything itself.

A core is idle between iterations only when OpenMP's threads sleep there: by default GNU
OpenMP keeps them spinning for several milliseconds after each parallel loop, and then the
helper draws nothing and the fused backend gives it up (:data:`GIVE_UP_AFTER`). Setting
``GOMP_SPINCOUNT`` (e.g. 10000) before torch is imported lets it work; whether that pays
depends on the machine (docs/performance.md, 2026-12-20).
"""

from __future__ import annotations

import os
import sys
import threading
import weakref

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from logmppi_gym.agents.fused.sample_kernels import scratch_buffers, standard_rows
from logmppi_gym.numba_cache import follow_sources

# Control words (int32, the futex's word size).
_JOB = 0  # job number; the caller increments it to post a job (the helper sleeps on it)
_STATE = 1  # the posted job's state, below (the caller sleeps on it)
_STOP = 2  # nonzero: finish the current row and stop
_ROWS = 3  # rows of the buffer finished in the current job
_QUIT = 4  # nonzero with a new job: leave the helper's loop
_WORDS = 8
# States (0 before the first job): a posted job is taken by the helper or cancelled by the
# caller, by compare-exchange, so a caller whose helper never got a core does not wait for it.
_POSTED, _RUNNING, _DONE, _CANCELLED = range(1, 5)

_SYS_FUTEX = 202  # x86-64
_FUTEX_WAIT_PRIVATE = 128
_FUTEX_WAKE_PRIVATE = 129
# The fused backend stops using the helper after this many iterations in a row in which it drew
# no row: then it finds no idle core between iterations, and posting and cancelling its jobs
# (about 30 us an iteration) buys nothing.
GIVE_UP_AFTER = 16
# Spin-wait hints the helper lingers awake for after a job: 200000 took 5.5 ms on the AMD EPYC
# host, longer than an env step.
_LINGER = 200000
# How many fenced reads the caller spins for the helper's answer before it sleeps: the helper
# answers within one row, a few microseconds, and a futex wake-up takes tens.
_SPINS = 2000


def available() -> bool:
    """Whether the helper can run here: x86-64 Linux (the futex syscall's number)."""
    import platform

    return sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")


@intrinsic
def _futex(typingctx, address, op, value):
    """``syscall(SYS_futex, address, op, value, NULL, NULL, 0)``; returns its result."""
    sig = types.int64(types.intp, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(i64, [i64], var_arg=True)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "syscall")
        zero = ir.Constant(i64, 0)
        address_, op_, value_ = args
        builder.fence("seq_cst")
        result = builder.call(fn, [ir.Constant(i64, _SYS_FUTEX), address_, op_, value_, zero,
                                   zero, zero])  # fmt: skip
        builder.fence("seq_cst")
        return result

    return sig, codegen


@intrinsic
def _fence(typingctx):
    """A full memory fence, which is also a compiler barrier: reads after it are made anew."""
    sig = types.none()

    def codegen(context, builder, signature, args):
        builder.fence("seq_cst")
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _compare_exchange(typingctx, address, expected, desired):
    """Atomically: if the int32 at ``address`` is ``expected``, make it ``desired``; returns
    whether it did."""
    sig = types.boolean(types.intp, types.int32, types.int32)

    def codegen(context, builder, signature, args):
        address_, expected_, desired_ = args
        pointer = builder.inttoptr(address_, ir.IntType(32).as_pointer())
        pair = builder.cmpxchg(pointer, expected_, desired_, "seq_cst", "seq_cst")
        return builder.extract_value(pair, 1)

    return sig, codegen


@intrinsic
def _pause(typingctx):
    """The spin-wait hint (x86 ``pause``), a compiler barrier too."""
    sig = types.none()

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [])
        builder.call(
            cgutils.get_or_insert_function(builder.module, fnty, "llvm.x86.sse2.pause"), []
        )
        builder.fence("seq_cst")
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True)
def _word_address(control, index):
    return control.ctypes.data + 4 * index


@numba.njit(fastmath=True, error_model="numpy", cache=True, nogil=True)
def _serve(nln, mu_ln, std_ln, block, keys, out, control):  # pragma: no cover - helper thread
    """The helper's life: wait for a job, take it unless cancelled, draw the rows of the key
    ``keys[0]`` into ``out`` ``(N m, M)`` in order until done or stopped, report, and again,
    until told to quit."""
    rows, num_samples = out.shape
    step = 1 if nln else 2
    scratch = scratch_buffers(block)
    job_address = _word_address(control, _JOB)
    state_address = _word_address(control, _STATE)
    seen = 0
    while True:
        _fence()
        job = control[_JOB]
        # Linger awake a while first: the caller stops a job just before its kernel starts, and
        # a core that has gone to sleep wakes slowly for the kernel's thread.
        spins = 0
        while job == seen and spins < _LINGER:
            _pause()
            spins += 1
            job = control[_JOB]
        while job == seen:
            _futex(job_address, _FUTEX_WAIT_PRIVATE, seen)
            job = control[_JOB]
        seen = job
        if control[_QUIT] != 0:
            return
        if not _compare_exchange(state_address, _POSTED, _RUNNING):
            continue
        key = keys[0]
        for q in range((rows + step - 1) // step):
            _fence()
            if control[_STOP] != 0:
                break
            row = q * step
            for first in range(0, num_samples, block):
                count = min(block, num_samples - first)
                # Drawn in the scratch, then copied: drawn into the buffer's rows themselves
                # (an eighth faster), a Gaussian pair of fewer than 8 samples came out with other
                # last bits than the driver's own draw.
                standard_rows(key, q, num_samples, first, count, nln, mu_ln, std_ln, scratch)
                out[row, first : first + count] = scratch[0][:count]
                if not nln and row + 1 < rows:
                    out[row + 1, first : first + count] = scratch[1][:count]
            _fence()
            control[_ROWS] = min(row + step, rows)
        _fence()
        control[_STATE] = _DONE
        _futex(state_address, _FUTEX_WAKE_PRIVATE, 1)


@numba.njit(cache=True, nogil=True)
def _post(control, key, keys):
    """Post the job of drawing for ``key``; the helper has none."""
    _fence()
    keys[0] = key
    control[_STOP] = 0
    control[_ROWS] = 0
    control[_STATE] = _POSTED
    _fence()
    control[_JOB] = control[_JOB] + 1
    _futex(_word_address(control, _JOB), _FUTEX_WAKE_PRIVATE, 1)


@numba.njit(cache=True, nogil=True)
def _settle(control):
    """End the posted job: cancel it if the helper has not taken it, else stop it and wait
    until the helper has left it. Returns the rows it finished."""
    state_address = _word_address(control, _STATE)
    if _compare_exchange(state_address, _POSTED, _CANCELLED):
        return 0
    _fence()
    control[_STOP] = 1
    spins = 0
    while True:
        _fence()
        state = control[_STATE]
        if state == _DONE:
            break
        if spins < _SPINS:
            spins += 1
        else:
            _futex(state_address, _FUTEX_WAIT_PRIVATE, state)
    _fence()
    return control[_ROWS]


@numba.njit(cache=True, nogil=True)
def _shut_down(control):
    """Tell the helper to stop its job, if any, and leave; waits for nothing (a forked child
    that never made a helper may call it on its parent's words)."""
    _fence()
    control[_STOP] = 1
    control[_QUIT] = 1
    _fence()
    control[_JOB] = control[_JOB] + 1
    _futex(_word_address(control, _JOB), _FUTEX_WAKE_PRIVATE, 1)


def _helper(*args) -> None:  # pragma: no cover - helper thread
    """The helper thread: idle priority, then :func:`_serve` until told to quit."""
    # SCHED_IDLE: it runs only on a core nothing else wants, so it never takes time from the
    # caller or the kernel's threads, on an idle machine or a busy one.
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        os.nice(19)
    _serve(*args)


class NoiseAhead:
    """Draws an iteration's unscaled noise rows ahead, on a helper thread.

    Args:
        nln, mu_ln, std_ln: the recipe's noise (:class:`~logmppi_gym.planning.Perturbations`).
        block: samples per block of the draw (the driver's, for its scratch size).
        rows: ``N * m``.
        num_samples: ``M``.

    :meth:`start` hands the helper a key; :meth:`collect` stops it and returns the buffer
    ``(N m, M)`` float32 and how many of its first rows hold that key's noise (0 for another
    key). The helper is made on the first :meth:`start` (again in a forked child, which has
    none) and leaves when this object is collected or :meth:`close` is called.
    """

    def __init__(self, nln: bool, mu_ln: np.ndarray, std_ln: np.ndarray, block: int,
                 rows: int, num_samples: int) -> None:  # fmt: skip
        self._noise = (bool(nln), np.asarray(mu_ln, np.float32), np.asarray(std_ln, np.float32))
        self._block = int(block)
        self.buffer = np.empty((rows, num_samples), np.float32)
        self._keys = np.zeros(1, np.uint64)  # the posted job's key, read by the helper
        self._control = np.zeros(_WORDS, np.int32)
        self._pid: int | None = None
        self._busy = False
        self._finalizer: weakref.finalize | None = None

    def _ensure_helper(self) -> None:
        """Make the helper thread unless this process has one."""
        if self._pid == os.getpid():
            return
        if self._finalizer is not None:  # a forked child: the helper is its parent's
            self._finalizer.detach()
        # A fresh control array: a forked child's copy may hold a job its parent had posted.
        self._control = control = np.zeros(_WORDS, np.int32)
        self._busy = False
        args = (*self._noise, self._block, self._keys, self.buffer, control)
        # Compiled (or loaded) here, told to quit at once: the helper then holds no numba lock
        # at any time, which a process forking meanwhile would copy held.
        control[_JOB], control[_QUIT] = 1, 1
        _serve(*args)
        control[:] = 0
        thread = threading.Thread(target=_helper, name="logmppi-gym noise ahead", daemon=True,
                                  args=args)  # fmt: skip
        thread.start()
        self._pid = os.getpid()
        self._finalizer = weakref.finalize(self, _shut_down, self._control)
        # Not at exit: the process ends the daemon thread, which then has nothing to finish.
        self._finalizer.atexit = False

    def start(self, key: np.uint64) -> None:
        """Draw the rows of ``key`` from now on (stopping the job before, if any)."""
        self._ensure_helper()
        if self._busy:
            _settle(self._control)
        _post(self._control, np.uint64(key), self._keys)
        self._busy = True

    def collect(self, key: np.uint64) -> tuple[np.ndarray, int]:
        """Stop the helper; ``(buffer, rows)`` with ``rows`` the rows drawn for ``key`` (the
        buffer is then the caller's until the next :meth:`start`)."""
        if not self._busy or self._pid != os.getpid():
            return self.buffer[:0], 0
        rows = int(_settle(self._control))
        self._busy = False
        if np.uint64(key) != self._keys[0]:
            return self.buffer[:0], 0
        return self.buffer, rows

    def close(self) -> None:
        """Let the helper thread leave (it is made again by the next :meth:`start`)."""
        if self._finalizer is not None and self._pid == os.getpid():
            if self._busy:
                _settle(self._control)
            self._finalizer()
        self._pid = None
        self._busy = False

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state.update(_pid=None, _busy=False, _finalizer=None)
        return state


follow_sources(__name__)
