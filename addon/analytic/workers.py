"""Work shared between threads.

numpy releases the GIL inside its loops, so large array operations on disjoint parts of
a frame run in parallel: each thread takes a contiguous range of rows, and writes only
there. Small operations gain nothing (the threads then wait on each other for the GIL
between numpy calls), so the work split this way is the frame's, in bands of at least
tens of thousands of pixels.
"""

from __future__ import annotations

import os
from collections import deque
from concurrent.futures import ThreadPoolExecutor

THREADS = min(4, os.cpu_count() or 1)  # read at each call: set it to 1 for one thread


def row_ranges(rows: int, parts: int) -> list[tuple[int, int]]:
    """[lo, hi) ranges of rows, ``parts`` of them (fewer when there are few rows)."""
    parts = max(1, min(parts, rows))
    cuts = [rows * i // parts for i in range(parts + 1)]
    return [(lo, hi) for lo, hi in zip(cuts[:-1], cuts[1:], strict=True) if lo < hi]


def each(work, items: list, threads: int | None = None) -> list:
    """[work(item) for item in items], up to ``threads`` at a time."""
    threads = THREADS if threads is None else threads
    if threads <= 1 or len(items) <= 1:
        return [work(item) for item in items]
    with ThreadPoolExecutor(min(threads, len(items))) as pool:
        return list(pool.map(work, items))


def in_order(work, items, threads: int | None = None, ahead: int = 8):
    """work(item) for each item, results in the items' order, ``threads`` at a time."""
    threads = THREADS if threads is None else threads
    if threads <= 1:
        yield from map(work, items)
        return
    with ThreadPoolExecutor(threads) as pool:
        window = deque()
        for item in items:
            window.append(pool.submit(work, item))
            if len(window) >= ahead:
                yield window.popleft().result()
        while window:
            yield window.popleft().result()


_END = object()


def one_ahead(work, items, threads: int | None = None):
    """work(item) for each item, in order, the next item made and worked on a helper
    thread while the caller uses the last one's result: a pipeline of two, for work
    whose results must be taken in order (a depth buffer's) but can be made beforehand."""
    threads = THREADS if threads is None else threads
    if threads <= 1:
        yield from map(work, items)
        return
    it = iter(items)

    def step():
        item = next(it, _END)
        return _END if item is _END else work(item)

    with ThreadPoolExecutor(1) as pool:
        pending = pool.submit(step)
        while (done := pending.result()) is not _END:
            pending = pool.submit(step)
            yield done
