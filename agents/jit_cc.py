"""A caching C compiler for CasADi's just-in-time compilation of the planners' NLP functions.

CasADi's ``shell`` compiler runs ``<compiler> <flags> <source> -o <object>`` for every NLP it
builds, although a planner's NLPs are the same from one run to the next. This wrapper stands in
for ``<compiler>``: it keys the object file on the source text, the flags and the compiler
command, and copies it from the cache (``$GOOP_JIT_CACHE``, default ``~/.cache/goop/jit``) when
it was compiled before, else compiles and stores it. Used by :func:`agents.nlp.jit_options`::

    python agents/jit_cc.py gcc -O1 -fPIC -c source.c -o source.o
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path


def cache_dir() -> Path:
    return Path(os.environ.get("GOOP_JIT_CACHE", Path.home() / ".cache" / "goop" / "jit"))


def main(argv: list[str]) -> int:
    if "-o" not in argv or argv.index("-o") + 1 >= len(argv):
        return subprocess.call(argv)
    out = argv[argv.index("-o") + 1]
    sources = [a for a in argv if a.endswith((".c", ".cpp"))]
    key = hashlib.sha256()
    for a in argv:
        if a not in sources and a != out:
            key.update(a.encode() + b"\0")
    for src in sources:
        key.update(Path(src).read_bytes())
    cached = cache_dir() / (key.hexdigest() + Path(out).suffix)
    if cached.exists():
        shutil.copyfile(cached, out)
        return 0
    status = subprocess.call(argv)
    if status == 0:
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_suffix(f".{os.getpid()}.tmp")
        shutil.copyfile(out, tmp)
        os.replace(tmp, cached)  # atomic: concurrent builds never see a partial file
    return status


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
