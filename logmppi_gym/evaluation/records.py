"""Episode records as JSON lines: each finished episode is appended and flushed at once, so an
interrupted run resumes without losing or repeating work."""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any


def read_records(path: str | os.PathLike) -> list[dict[str, Any]]:
    """All complete records of ``path`` (a torn last line from a crash is ignored)."""
    path = Path(path)
    if not path.exists():
        return []
    records = []
    with path.open() as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return records


class RecordWriter:
    """Appends records to a JSON-lines file, one ``write`` per finished episode."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("a")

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


def pending(
    keys: Iterable[tuple], done: Iterable[dict[str, Any]], fields: tuple[str, ...]
) -> Iterator[tuple]:
    """The ``keys`` not yet in ``done``, matched on ``fields``."""
    finished = {tuple(r[f] for f in fields) for r in done}
    return (k for k in keys if k not in finished)
