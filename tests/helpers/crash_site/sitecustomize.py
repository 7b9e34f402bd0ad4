"""For the tests only (on PYTHONPATH of the command they run): in a worker process, a file
named crash*.blend kills it with SIGSEGV, as Blender crashing on a file does (a real one
-- Workbench rendering an empty point cloud -- does not crash every time). The add-on has
no such hook: this wraps ``addon.farm.local.run_task`` as the module is first imported."""

from __future__ import annotations

import importlib.abc
import importlib.util
import multiprocessing
import os
import signal
import sys
from pathlib import Path


class _CrashOnFile(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name != "addon.farm.local":
            return None
        sys.meta_path.remove(self)
        try:
            spec = importlib.util.find_spec(name)
        finally:
            sys.meta_path.insert(0, self)
        run_module = spec.loader.exec_module

        def exec_module(module):
            run_module(module)
            run = module.run_task

            def run_task(task, *rest):
                in_worker = multiprocessing.parent_process() is not None
                if in_worker and Path(task.file).name.startswith("crash"):
                    os.kill(os.getpid(), signal.SIGSEGV)
                return run(task, *rest)

            run_task.__module__, run_task.__qualname__ = module.__name__, "run_task"
            module.run_task = run_task

        spec.loader.exec_module = exec_module
        return spec


sys.meta_path.insert(0, _CrashOnFile())
