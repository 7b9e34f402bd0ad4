"""A Dask worker preload for the tests: a task on a file named crash*.blend kills its
worker process with SIGSEGV, as Blender crashing on a file would. Only the tests' own
LocalCluster loads it (dask_cluster.py PRELOAD); the add-on has no such hook."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import addon.farm.on_dask as dask_run


def crashing(validate):
    def validate_on_worker(task):
        if Path(task.file).name.startswith("crash"):
            os.kill(os.getpid(), signal.SIGSEGV)
        return validate(task)

    validate_on_worker.crashing = True
    return validate_on_worker


# The client sends the task function by name: the worker finds this one (once, however
# often the preload runs).
if not getattr(dask_run.validate_on_worker, "crashing", False):
    dask_run.validate_on_worker = crashing(dask_run.validate_on_worker)
