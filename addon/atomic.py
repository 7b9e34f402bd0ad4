"""Writing output files: whole or not at all, readable as the user's umask says.

A reader never finds half a file (it is written beside its final name and renamed into
place), a failure leaves nothing behind, and the file gets the permissions any program
of the user's would give it (0666 less the umask: 0644 under umask 022), not the 0600
of a temporary file, so that CI collectors and other users can read it.
"""

from __future__ import annotations

import os
import tempfile
import threading
from pathlib import Path

from .inputs import InputError

_lock = threading.Lock()


def umask() -> int:
    """The process's umask, read without changing it where the system says it."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    with _lock:  # elsewhere: set and restore it at once
        mask = os.umask(0o22)
        os.umask(mask)
    return mask


def check_writable(path: str | os.PathLike, what: str = "output") -> Path:
    """The path, or InputError naming why it cannot be written (before any work is done).

    Beyond permissions, a file is made and removed in the nearest folder that exists:
    root passes every permission test, yet /proc or a read-only mount refuses files."""
    path = Path(path)
    try:
        if path.is_dir():
            raise InputError(f"{what} path is a folder: {path}")
        parent = path.parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise InputError(f"cannot write {what} {path}: {parent} is a file, not a folder")
        try:
            longest = os.pathconf(parent, "PC_NAME_MAX")
        except (OSError, ValueError):
            longest = 255
        for name in path.parts[len(parent.parts) :]:  # the folders to make, and the file
            if len(os.fsencode(name)) > longest:
                raise InputError(f"cannot write {what} {path}: a name in it is longer than "
                                 f"{longest} bytes")  # fmt: skip
        if not os.access(parent, os.W_OK | os.X_OK):
            raise InputError(f"cannot write {what} {path}: permission denied in {parent}")
        fd, probe = tempfile.mkstemp(dir=parent, prefix=".analytic-raycast-", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise InputError(f"cannot write {what} {path}: {err.strerror or err}") from None
    return path


def write_bytes(path: str | os.PathLike, data: bytes, what: str = "output") -> None:
    """Write ``data`` to ``path`` atomically, with the umask's permissions; InputError
    (one line) if it cannot be written."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o666 & ~umask())
            f.write(data)
        os.replace(tmp, path)
        tmp = None
    except OSError as err:
        raise InputError(f"cannot write {what} {path}: {err.strerror or err}") from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
