"""Episode records as JSON lines: each finished episode is appended and flushed at once, so an
interrupted run resumes without losing or repeating work."""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable, Hashable, Iterable, Iterator
from pathlib import Path
from typing import Any


def read_records(path: str | os.PathLike) -> list[dict[str, Any]]:
    """All complete records of ``path``. A line that is not JSON (the torn last line of a run
    that was killed while writing) is skipped with a warning naming it: its episode is not in
    the result, so a resumed run plays it again."""
    path = Path(path)
    if not path.exists():
        return []
    records = []
    with path.open() as f:
        for number, line in enumerate(f, start=1):
            line = line.strip()
            if not line:
                continue
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                warnings.warn(
                    f"{path}:{number}: not a JSON record (a torn write?), skipped: {line[:60]!r}",
                    stacklevel=2,
                )
    return records


class RecordWriter:
    """Appends records to a JSON-lines file, one ``write`` per finished episode."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("a")
        if self._file.tell() > 0 and not _ends_with_newline(self.path):
            # A torn last line: end it, or the next record would be glued to it and lost too.
            self._file.write("\n")
            self._file.flush()

    def write(self, record: dict[str, Any]) -> None:
        self._file.write(json.dumps(record) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> RecordWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def canonical_json(value: Any) -> str:
    """``value`` as JSON with sorted keys: equal settings give equal text, whether they come
    from a spec or from a record read back (tuples then read as lists, as JSON has them)."""
    return json.dumps(value, sort_keys=True)


def _ends_with_newline(path: Path) -> bool:
    with path.open("rb") as f:
        f.seek(-1, os.SEEK_END)
        return f.read(1) == b"\n"


def pending(
    keys: Iterable[Hashable], done: Iterable[dict[str, Any]], key_of: Callable[[dict], Hashable]
) -> Iterator[Hashable]:
    """The ``keys`` that no record in ``done`` has (``key_of(record)``), in order."""
    finished = {key_of(r) for r in done}
    return (k for k in keys if k not in finished)
