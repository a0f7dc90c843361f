"""The results file of a sweep: JSON Lines, written as chunks finish, read back to resume.

The first line names the work (``{"sweep": kind, "fingerprint": ...}``, a hash of every job);
each further line is one finished chunk, ``{"chunk": index, "rows": ...}``, flushed at once. A
line cut short by an interruption is ignored, and so is a second line of the same chunk, so a
resumed sweep has every chunk once.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from reachctl.controller.errors import InputError


def fingerprint(kind: str, jobs: Sequence[Any]) -> str:
    """A hash of the work: the kind and every job's JSON (sorted keys)."""
    text = json.dumps([kind, list(jobs)], sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _read(path: Path, kind: str, mark: str) -> dict[int, Any]:
    done: dict[int, Any] = {}
    with path.open(encoding="utf-8") as f:
        lines = f.read().split("\n")
    try:
        head = json.loads(lines[0])
    except json.JSONDecodeError:
        raise InputError(f"{path}: not a reachctl results file") from None
    if not isinstance(head, dict) or head.get("sweep") != kind:
        raise InputError(f"{path}: not the results file of a {kind}")
    if head.get("fingerprint") != mark:
        raise InputError(
            f"{path}: holds the results of different work; drop --resume to start again"
        )
    for line in lines[1:]:
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            continue  # empty, or cut short by an interruption
        if isinstance(entry, dict) and isinstance(entry.get("chunk"), int):
            done.setdefault(entry["chunk"], entry.get("rows"))
    return done


class ResultsLog:
    """The results file of one piece of work; ``done`` holds the chunks already in it."""

    def __init__(self, path: Path, kind: str, mark: str, resume: bool) -> None:
        self.path = path
        self.done: dict[int, Any] = {}
        if resume and path.is_file() and path.stat().st_size:
            self.done = _read(path, kind, mark)
            self._file: IO[str] = self._open("a")
            self._file.write("\n")  # ends a line cut short
        else:
            self._file = self._open("w")
            self._file.write(json.dumps({"sweep": kind, "fingerprint": mark}) + "\n")
        self._file.flush()

    def _open(self, mode: str) -> IO[str]:
        try:
            return self.path.open(mode, encoding="utf-8")
        except OSError as exc:
            raise InputError(f"{self.path}: {exc.strerror or exc}") from None

    def add(self, index: int, rows: Any) -> None:
        """Write one finished chunk."""
        self.done[index] = rows
        self._file.write(json.dumps({"chunk": index, "rows": rows}) + "\n")
        self._file.flush()

    def close(self) -> None:
        self._file.close()
