"""Where independent pieces of work run: in this process, in a local process pool, or on a Ray
cluster. ``goop benchmark``, ``goop evaluate`` and ``goop leaderboard`` all hand their work here
(``--workers N``, ``--backend process|ray``, ``--ray-address``), so a larger sweep runs on a
cluster unchanged.

    for result in execute(work, items, workers=4, backend="process"):
        ...   # results as they finish, in any order

``work`` is a module-level function (or a ``functools.partial`` of one) of one item; it and the
items must pickle (the process pool spawns fresh interpreters; Ray ships them to its workers).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Iterator, Sequence

__all__ = ["BACKENDS", "execute", "check_backend"]

BACKENDS = ("process", "ray")
"""``process``: this process (one worker) or a local pool of spawned processes; ``ray``: a Ray
cluster (``ray_address``), or a local Ray with ``workers`` CPUs."""


def check_backend(backend: str, workers: int) -> None:
    """A ``ValueError`` naming a bad ``backend`` or ``workers``."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")


def execute(work: Callable[[Any], Any], items: Sequence[Any], *, workers: int = 1, backend: str = "process",
            ray_address: str | None = None) -> Iterator[Any]:
    """Yield ``work(item)`` for every item as each finishes (in any order with several workers)."""
    check_backend(backend, workers)
    if not items:
        return
    if backend == "ray":
        yield from _ray(work, items, workers, ray_address)
    elif workers == 1:
        for item in items:
            yield work(item)
    else:
        yield from _pool(work, items, workers)


# -- helpers --------------------------------------------------------------------------------


def _pool(work: Callable[[Any], Any], items: Iterable[Any], workers: int) -> Iterator[Any]:
    import multiprocessing as mp

    pool = mp.get_context("spawn").Pool(workers)
    try:
        yield from pool.imap_unordered(work, items)
        pool.close()
    finally:  # an interrupted run stops its workers too
        pool.terminate()
        pool.join()


def _ray(work: Callable[[Any], Any], items: Sequence[Any], workers: int, address: str | None) -> Iterator[Any]:
    try:
        import ray
    except ImportError as err:
        raise ValueError("--backend ray needs Ray: pip install -c constraints.txt 'goop[ray]'") from err
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, log_to_driver=False, include_dashboard=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(work)
        pending = [remote.remote(item) for item in items]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                yield ray.get(ref)
    finally:
        if started:
            ray.shutdown()
