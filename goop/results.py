"""Resumable result tables: a CSV file of rows appended as they are produced, which a rerun reads
back to skip the work already done.

``ResultsCSV(path, fields, key)`` is one such file (``key(row)`` identifies a row's piece of
work): :meth:`~ResultsCSV.resume` reads the rows already there, drops the failed ones (rewriting
the file atomically, so they are done again) and returns the others by key; :meth:`~ResultsCSV.appender`
appends rows, each written in one system call and synced to disk, so an interrupted run keeps every
finished row whole (and a torn last line, from a crash mid-write, is dropped when the file is read back). The Table I study (``results.csv``) and ``goop evaluate`` (``episodes.csv``) use it.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
from pathlib import Path
from typing import Any, Callable, Hashable, Iterable, Iterator, Mapping, Sequence

from goop_env.files import atomic_output

__all__ = ["ResultsCSV"]


class ResultsCSV:
    """The CSV file ``path`` with columns ``fields``; ``key(row)`` names the work a row records."""

    def __init__(self, path: str | os.PathLike, fields: Sequence[str], key: Callable[[Mapping[str, Any]], Hashable]):
        self.path, self.fields, self.key = Path(path), list(fields), key

    def rows(self) -> list[dict[str, str]]:
        """The rows in the file (none if it does not exist). A file with other columns raises
        ``ValueError`` (appending to it would mix two layouts)."""
        return self._read()[0]

    def _read(self) -> tuple[list[dict[str, str]], bool]:
        """The complete rows, and whether a torn last line (no line end: a crash mid-write) was dropped."""
        if not self.path.exists():
            return [], False
        with self.path.open(newline="") as f:
            text = f.read()
        torn = bool(text) and not text.endswith("\n")
        if torn:
            text = text[: text.rfind("\n") + 1]
        reader = csv.DictReader(io.StringIO(text, newline=""))
        if reader.fieldnames is not None and reader.fieldnames != self.fields:
            raise ValueError(f"{str(self.path)!r} has other columns than this run writes; "
                             "use another output folder (or start afresh)")
        return list(reader), torn

    def resume(self, keep: Callable[[Mapping[str, str]], bool] = lambda row: True) -> dict[Hashable, dict[str, str]]:
        """The rows already done, by key; rows for which ``keep(row)`` is false (failed work) are
        removed from the file, so that they are done again."""
        rows, torn = self._read()
        kept = [r for r in rows if keep(r)]
        if torn or len(kept) != len(rows):
            self.rewrite(kept)
        return {self.key(r): r for r in kept}

    @contextlib.contextmanager
    def appender(self) -> Iterator[Callable[[Mapping[str, Any]], None]]:
        """Yield ``append(row)``, which writes one row (missing columns empty) and syncs it to
        disk; the header is written first when the file is new."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new_file = not self.path.exists() or self.path.stat().st_size == 0
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            def write(line: Callable[[csv.DictWriter], Any]) -> None:
                buffer = io.StringIO(newline="")
                line(csv.DictWriter(buffer, fieldnames=self.fields))
                os.write(fd, buffer.getvalue().encode())  # one call: a signal cannot tear a row
                os.fsync(fd)

            if new_file:
                write(lambda w: w.writeheader())

            def append(row: Mapping[str, Any]) -> None:
                write(lambda w: w.writerow({c: row.get(c, "") for c in self.fields}))

            yield append
        finally:
            os.close(fd)

    def rewrite(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Replace the file's rows by ``rows``, atomically."""
        with atomic_output(self.path) as tmp, tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.fields)
            writer.writeheader()
            writer.writerows({c: r.get(c, "") for c in self.fields} for r in rows)

