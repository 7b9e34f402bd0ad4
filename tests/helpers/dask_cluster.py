"""A Dask LocalCluster on loopback in a process of its own (python dask_cluster.py
WORKERS THREADS [PRELOAD]): it prints the scheduler's address and runs until its
standard input closes. Its own process, so that the workers it spawns start from a
clean interpreter (spawned from one that imported bpy, they inherit bpy's sys.path and
cannot import it again). DASK_* environment variables configure it as any Dask."""

from __future__ import annotations

import sys

if __name__ == "__main__":
    from distributed import LocalCluster

    workers, threads = int(sys.argv[1]), int(sys.argv[2])
    preload = sys.argv[3:] or None
    with LocalCluster(
        n_workers=workers,
        threads_per_worker=threads,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        preload=preload,
    ) as cluster:
        print(cluster.scheduler_address, flush=True)
        sys.stdin.read()
