"""The command line as a pipeline runs it, and the files it reads."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent


def run_cli(*args, cwd=None, path: tuple = ()) -> subprocess.CompletedProcess:
    """``python -m addon ARGS`` in a fresh interpreter, as a pipeline would call it
    (``path``: folders put on its PYTHONPATH after the repository's)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(map(str, (ROOT, *path))))
    return subprocess.run(
        [sys.executable, "-m", "addon", *map(str, args)],
        cwd=cwd or ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def write_json(path: Path, data) -> Path:
    path.write_text(json.dumps(data))
    return path
