"""Memory a frame's arrays are quick to get: pages touched for the first time cost.

- numpy asks Linux for transparent huge pages on every array of 4 MB or more
  (MADV_HUGEPAGE). Where the kernel then compacts memory to find one at each fault (its
  ``defrag`` set to ``madvise``, as here and on many distributions), a fresh 130 MB of
  arrays took 0.52 s against 0.07 s without, and the first Full-HD frame of a process
  4.7 times the next one's, against 1.2 times. ``own_process`` turns that off for good in
  the command line's own process and its workers (and ``python -m addon`` sets
  NUMPY_MADVISE_HUGEPAGE=0 before numpy loads); inside Blender ``small_pages`` turns it off
  only while the add-on's own work runs.
- glibc gives a large block back to the system when it is freed (it maps blocks from
  128 KiB on, a limit it raises only after the first few are freed), so that the next
  frame faults its pages in again. ``keep_freed_memory`` raises both limits: only for the
  command line's own process; inside Blender the allocator stays as Blender set it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
from collections.abc import Callable, Generator, Iterator
from contextlib import contextmanager

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters
KEEP = 1 << 30  # blocks up to 1 GiB come from the heap, and freed ones stay in it


def keep_freed_memory() -> bool:
    """Whether the allocator now keeps freed blocks (False: not glibc, nothing changed)."""
    name = ctypes.util.find_library("c")
    if not name:
        return False
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, KEEP)) and bool(mallopt(M_TRIM_THRESHOLD, KEEP))


def _huge_page_switch() -> Callable[[bool], bool] | None:
    """numpy's switch of MADV_HUGEPAGE for new arrays (returns its previous state), or None
    where this numpy has none."""
    import numpy as np

    core = getattr(np, "_core", None) or getattr(np, "core", None)
    return getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)


@contextmanager
def small_pages() -> Iterator[None]:
    """numpy's new arrays without huge pages inside the block."""
    switch = _huge_page_switch()
    before = switch(False) if switch is not None else None
    try:
        yield
    finally:
        if switch is not None:
            switch(before)


# numpy's OpenBLAS names its thread-count calls so (numpy 1.26's, numpy 2's).
BLAS_CALLS = (
    "openblas_{}_num_threads64_",
    "scipy_openblas_{}_num_threads64_",
    "openblas_{}_num_threads",
    "scipy_openblas_{}_num_threads",
)
_BLAS: list = []  # [(get, set) or None], found once


def _blas_threads() -> tuple | None:
    """numpy's OpenBLAS thread-count (get, set) calls, or None where numpy has none (a
    build on another BLAS): the library numpy loaded, opened again by its path."""
    if not _BLAS:
        import glob
        import os

        import numpy as np

        found = None
        libs = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
        for path in sorted(glob.glob(os.path.join(libs, "*openblas*"))):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for name in BLAS_CALLS:
                get, put = (
                    getattr(lib, name.format("get"), None),
                    getattr(lib, name.format("set"), None),
                )
                if get is not None and put is not None:
                    get.restype, put.argtypes = ctypes.c_int, (ctypes.c_int,)
                    found = get, put
                    break
            if found:
                break
        _BLAS.append(found)
    return _BLAS[0]


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """numpy's BLAS on one thread inside the block. Its threads spin on the recogniser's
    and the comparison's many small matrices, against the pass's own threads and
    Blender's: a 3 x 3 inverse took 77 us, not 2.6, beside a busy core."""
    calls = _blas_threads()
    if calls is None:
        yield
        return
    get, put = calls
    before = get()
    put(1)
    try:
        yield
    finally:
        put(before)


@contextmanager
def no_collections() -> Iterator[None]:
    """Python's cyclic garbage collector off inside the block (and back as it was after).
    Recognising a scatter makes about a dozen objects an instance, none in a cycle, and
    each pass of the collector over them all costs as much as making them: 10^5
    instances took 1.9 s with it, 1.0 s without (10^6: 19 s, 13 s). Only for blocks
    that make many lasting objects and no cycles: what they leave to collect waits for
    the collector's next pass."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


@contextmanager
def our_work() -> Iterator[None]:
    """What the add-on's work runs in inside Blender: small pages, one BLAS thread."""
    with small_pages(), one_blas_thread():
        yield


def each_step_as_our_work(steps: Generator):
    """The generator ``steps`` resumed as our work each time (small pages, one BLAS thread;
    not between, when Blender runs other work: a modal operator's steps), closed with it;
    returns its value."""
    try:
        while True:
            with our_work():
                try:
                    item = next(steps)
                except StopIteration as stop:
                    return stop.value
            yield item
    finally:
        steps.close()


def own_process() -> None:
    """The command line's own process (and its workers'): freed memory kept, no huge
    pages, one BLAS thread (as ``python -m addon`` sets before numpy loads), for good."""
    keep_freed_memory()
    switch = _huge_page_switch()
    if switch is not None:
        switch(False)
    calls = _blas_threads()
    if calls is not None:
        calls[1](1)
