"""Writing files safely: the one atomic writer and the one output-suffix check.

Every file goop writes (records, figures, videos, CSV tables, scenario files) goes through
:func:`atomic_output`: the content is written to a fresh temporary file (a unique name from
``mkstemp``, so two processes never share one) in the target's folder and renamed to the target
only when complete, with the permissions a plain ``open(path, "w")`` would have given it. An
interrupted or failed write leaves the old file (or nothing) behind, never half a file.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator, Sequence

__all__ = ["atomic_output", "atomic_write_text", "check_suffix"]


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path`` (same suffix, so writers that pick a format by
    suffix work); rename it to ``path`` when the block succeeds, remove it when the block raises.
    Creates missing parent folders."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        _publish(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see the module docstring); returns the path."""
    with atomic_output(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def check_suffix(path: str | os.PathLike, what: str, suffixes: Sequence[str]) -> str:
    """The lower-case suffix of ``path`` if it is one of ``suffixes``, else a ``ValueError``
    naming the ``what`` (e.g. "video") file, its suffix and the accepted ones."""
    suffix = Path(path).suffix.lower()
    if suffix not in suffixes:
        raise ValueError(
            f"unsupported {what} format {suffix or '(no suffix)'!r} in {str(path)!r}; expected one of {list(suffixes)}"
        )
    return suffix


def _publish(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Rename the finished temporary file ``tmp`` to ``path`` with the usual permissions
    (``mkstemp`` makes files private)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)
