"""Opening and saving .blend files without touching the user's own."""

from __future__ import annotations

import os
import shutil
import stat
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

import bpy

from ..analytic.inputs import InputError
from ..outputs.atomic import stream_kind, umask

# A .blend starts with "BLENDER", or is gzip- or zstd-compressed.
MAGIC = (b"BLENDER", b"\x1f\x8b", b"\x28\xb5\x2f\xfd")


@contextmanager
def quiet():
    """Silence what Blender itself prints on stdout/stderr (file loading chatter)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def check_blend(path: str | os.PathLike) -> Path:
    """The path of a readable .blend file, or InputError naming what is wrong."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"scene file not found: {path}")
    if not path.is_file():
        raise InputError(f"scene is not a file: {path}")
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as err:
        raise InputError(f"cannot read scene file {path}: {err.strerror}") from None
    if not head.startswith(MAGIC):
        raise InputError(f"not a .blend file: {path}")
    return path


def open_blend(path: str | os.PathLike) -> Path:
    """Load a .blend (never saved back; scripts inside it are not run)."""
    path = check_blend(path).resolve()
    try:
        with quiet():
            bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
    except RuntimeError as err:
        # Blender nests its messages ("Loading ... failed: Failed to read ...: Missing DNA
        # block"): the innermost part is the one that says what is wrong.
        lines = str(err).strip().splitlines() or ["unreadable"]
        raise InputError(f"cannot open {path}: {lines[-1].split(': ')[-1]}") from None
    return path


def save_copy(path: str | os.PathLike) -> None:
    """Write the current file to a new path, leaving the open file's own path alone.

    Blender saves into a folder of its own beside the target, then the copy is renamed
    into place: Blender never overwrites a file there, so it leaves no backup (.blend1)
    of one, and a run that dies leaves only that hidden folder, not a file beside the
    output."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".saving"))
        with quiet():
            bpy.ops.wm.save_as_mainfile(filepath=str(tmp / path.name), copy=True, compress=False)
        if stream_kind(path) is not None:  # a device or a pipe: written into, not replaced
            with open(tmp / path.name, "rb") as src, open(path, "wb") as dst:
                shutil.copyfileobj(src, dst)
            return
        mode = stat.S_IMODE(path.stat().st_mode) if path.is_file() else 0o666 & ~umask()
        os.chmod(tmp / path.name, mode)
        os.replace(tmp / path.name, path)
    except (OSError, RuntimeError) as err:  # Blender's "Cannot open file ... for writing"
        why = err.strerror if isinstance(err, OSError) and err.strerror else str(err).strip()
        raise InputError(f"cannot save {path}: {why.splitlines()[-1] if why else err}") from None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
