"""The command line's share of recognition over the machine's cores: forked processes
that see the scene's arrays as they are (nothing is sent to them but a start signal) and
take jobs in chunks from a shared count until none is left; only the answers come back.

Recognition (``analytic.recognise.meshes``) takes this as its ``share``; inside Blender it
runs in Blender's own process, without one.
"""

from __future__ import annotations

import gc
import multiprocessing
import warnings
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")

# Fewer jobs than this are done in this process: forking costs more than they take.
PARALLEL_MIN = 256
# Jobs a process takes at a time from the shared count of those taken.
JOB_CHUNK = 16
_WORK: tuple | None = None  # (run, count, taken) for the forked processes


def _take_chunks(here: bool) -> list[tuple[int, list]]:
    """Chunks of jobs, taken in turn with the other processes until none is left: their
    first job's place and their answers (the faster process takes more)."""
    run, count, taken = _WORK  # type: ignore[misc]
    out = []
    while True:
        with taken.get_lock():
            lo = taken.value
            taken.value = lo + JOB_CHUNK
        if lo >= count:
            return out
        hi = min(lo + JOB_CHUNK, count)
        out.append((lo, [run(q, here) for q in range(lo, hi)]))


def _run_chunk(_: int) -> list[tuple[int, list]]:
    return _take_chunks(False)


def forked(processes: int) -> Callable[[Callable[[int, bool], T], int], list[T]]:
    """A share of ``count`` jobs over ``processes`` processes, this one and forks of it:
    ``run(place, here)`` is called once per job, ``here`` true in this process."""

    def share(run: Callable[[int, bool], T], count: int) -> list[T]:
        global _WORK
        n = min(processes, count // max(PARALLEL_MIN // 2, 1))
        if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            return [run(q, True) for q in range(count)]
        context = multiprocessing.get_context("fork")
        _WORK = (run, count, context.Value("q", 0))
        # The collector would visit every object of the process from each fork, copying
        # the pages they are on: what exists now is left out of its collections.
        gc.freeze()
        try:
            with warnings.catch_warnings():
                # Python 3.12+ warns that a fork of a process with threads (Blender's, the
                # pass's idle workers) may deadlock if the child takes a lock one of them
                # holds: the children only run numpy on what they inherit (every module
                # already imported, no Blender call, OpenBLAS re-made at the fork).
                warnings.filterwarnings(
                    "ignore", "This process .* is multi-threaded", DeprecationWarning
                )
                pool = context.Pool(n - 1)
            with pool:
                theirs = pool.map_async(_run_chunk, range(n - 1))
                chunks = _take_chunks(True)
                for more in theirs.get():
                    chunks += more
        finally:
            _WORK = None
            gc.unfreeze()
        out: list = [None] * count
        for lo, found in chunks:
            out[lo : lo + len(found)] = found
        return out

    return share
