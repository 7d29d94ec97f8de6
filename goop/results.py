"""Resumable result tables: a CSV file of rows appended as they are produced, which a rerun reads
back to skip the work already done.

``ResultsCSV(path, fields, key)`` is one such file (``key(row)`` identifies a row's piece of
work): :meth:`~ResultsCSV.resume` reads the rows already there, drops the failed ones (rewriting
the file atomically, so they are done again) and returns the others by key; :meth:`~ResultsCSV.appender`
appends rows, each flushed and synced to disk as it is written, so an interrupted run keeps every
finished row. The Table I study (``results.csv``) and ``goop evaluate`` (``episodes.csv``) use it.
"""

from __future__ import annotations

import contextlib
import csv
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
        if not self.path.exists():
            return []
        with self.path.open(newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames is not None and reader.fieldnames != self.fields:
                raise ValueError(f"{str(self.path)!r} has other columns than this run writes; "
                                 "use another output folder (or start afresh)")
            return list(reader)

    def resume(self, keep: Callable[[Mapping[str, str]], bool] = lambda row: True) -> dict[Hashable, dict[str, str]]:
        """The rows already done, by key; rows for which ``keep(row)`` is false (failed work) are
        removed from the file, so that they are done again."""
        rows = self.rows()
        kept = [r for r in rows if keep(r)]
        if len(kept) != len(rows):
            self.rewrite(kept)
        return {self.key(r): r for r in kept}

    @contextlib.contextmanager
    def appender(self) -> Iterator[Callable[[Mapping[str, Any]], None]]:
        """Yield ``append(row)``, which writes one row (missing columns empty) and syncs it to
        disk; the header is written first when the file is new."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new_file = not self.path.exists() or self.path.stat().st_size == 0
        with self.path.open("a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.fields)
            if new_file:
                writer.writeheader()
                _sync(f)

            def append(row: Mapping[str, Any]) -> None:
                writer.writerow({c: row.get(c, "") for c in self.fields})
                _sync(f)

            yield append

    def rewrite(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Replace the file's rows by ``rows``, atomically."""
        with atomic_output(self.path) as tmp, tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.fields)
            writer.writeheader()
            writer.writerows({c: r.get(c, "") for c in self.fields} for r in rows)


def _sync(f: Any) -> None:
    f.flush()
    os.fsync(f.fileno())
