"""Writing output files: whole or not at all, readable as the user's umask says.

A reader never finds half a file (it is written beside its final name and renamed into
place), a failure leaves nothing behind, and a new file gets the permissions any program
of the user's would give it (0666 less the umask: 0644 under umask 022), not the 0600
of a temporary file, so that CI collectors and other users can read it; a file replaced
keeps the permissions it had. Devices and pipes (``/dev/stdout``, ``-``) are written
into, never replaced. ``Claim`` keeps two live runs from writing one summary.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import os
import stat
import sys
import tempfile
import threading
from pathlib import Path

from ..analytic.inputs import InputError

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


STDOUT = "-"


def stream_kind(path: str | os.PathLike, what: str = "output") -> str | None:
    """What an output path is when it is not a file to replace: "stdout" for ``-``, the
    kind of a character device or pipe it is or links to (/dev/null, /dev/stdout, a FIFO:
    written straight into), None for a regular file or a path not there yet (replaced
    whole), InputError for anything else (a folder, a socket, a block device)."""
    if str(path) == STDOUT:
        return "stdout"
    try:
        mode = os.stat(path).st_mode  # through symlinks: /dev/stdout is one
    except (FileNotFoundError, NotADirectoryError):
        return None  # not there, or a dangling symlink (replaced, never followed)
    except OSError as err:
        raise InputError(f"cannot write {what} {path}: {err.strerror or err}") from None
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISCHR(mode):
        return "character device"
    if stat.S_ISFIFO(mode):
        return "pipe"
    kinds = {stat.S_ISDIR: "a folder", stat.S_ISSOCK: "a socket", stat.S_ISBLK: "a block device"}
    kind = next((name for test, name in kinds.items() if test(mode)), "no regular file")
    raise InputError(f"cannot write {what} {path}: it is {kind}, not a file")


def check_writable(path: str | os.PathLike, what: str = "output") -> Path:
    """The path, or InputError naming why it cannot be written (before any work is done).

    Beyond permissions, a file is made and removed in the nearest folder that exists:
    root passes every permission test, yet /proc or a read-only mount refuses files."""
    path = Path(path)
    try:
        if path.is_dir():
            raise InputError(f"{what} path is a folder: {path}")
        kind = stream_kind(path, what)
        if kind == "stdout":
            return path
        if kind is not None:
            if not os.access(path, os.W_OK):
                raise InputError(f"cannot write {what} {path}: permission denied")
            return path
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
                raise InputError(
                    f"cannot write {what} {path}: a name in it is longer than {longest} bytes"
                )
        if not os.access(parent, os.W_OK | os.X_OK):
            raise InputError(f"cannot write {what} {path}: permission denied in {parent}")
        fd, probe = tempfile.mkstemp(dir=parent, prefix=".analytic-raycast-", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise InputError(f"cannot write {what} {path}: {err.strerror or err}") from None
    return path


def write_bytes(path: str | os.PathLike, data: bytes, what: str = "output") -> None:
    """Write ``data`` to ``path`` whole, or InputError (one line) and nothing written.

    A regular file (or a new one) is written beside its final name and renamed into place,
    keeping the permissions of the file it replaces (else the umask's). ``-`` is standard
    output; a character device or a pipe (or a link to one: /dev/stdout) is written
    straight into, never replaced by a file."""
    path = Path(path)
    kind = stream_kind(path, what)
    if kind == "stdout":
        sys.stdout.flush()
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
        return
    if kind is not None:
        try:
            with open(path, "wb") as f:
                f.write(data)
        except OSError as err:
            raise InputError(f"cannot write {what} {path}: {err.strerror or err}") from None
        return
    tmp = None
    try:
        try:
            mode = stat.S_IMODE(os.stat(path).st_mode)  # a replaced file keeps its mode
        except FileNotFoundError:
            mode = 0o666 & ~umask()
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), mode)
            f.write(data)
        os.replace(tmp, path)
        tmp = None
    except OSError as err:
        raise InputError(f"cannot write {what} {path}: {err.strerror or err}") from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


class Claim:
    """A lock on an output only one live run may write at a time (a summary, a report):
    ``.NAME.lock`` beside it, held with flock for as long as the run lasts, so that a
    second run into the same folder is refused in one line instead of losing one run's
    work without a word. The lock goes with its process, however that ends."""

    def __init__(self, path: str | os.PathLike, what: str) -> None:
        self.path, self.what, self.fd = Path(path), what, None
        self.made: list[Path] = []

    @property
    def lock(self) -> Path:
        return self.path.with_name(f".{self.path.name}.lock")

    def __enter__(self) -> Claim:
        if stream_kind(self.path) is not None:
            return self  # a stream has no folder to share
        try:
            folder = self.path.parent.absolute()
            self.made = [p for p in (folder, *folder.parents) if not p.exists()]
            folder.mkdir(parents=True, exist_ok=True)
            while True:
                fd = os.open(self.lock, os.O_RDWR | os.O_CREAT, 0o666 & ~umask())
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    holder = os.read(fd, 64).decode("ascii", "replace").strip() or "?"
                    os.close(fd)
                    raise InputError(
                        f"another run (process {holder}) is writing the {self.what} "
                        f"{self.path}: wait for it to end, or write into another folder"
                    ) from None
                # The lock file may have been removed by its last holder after this opened
                # it: then the lock is on a name no one else sees. Take the one there now.
                try:
                    same = os.stat(self.lock).st_ino == os.fstat(fd).st_ino
                except FileNotFoundError:
                    same = False
                if same:
                    break
                os.close(fd)
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode())
            self.fd = fd
        except OSError as err:
            self.__exit__()
            why = err.strerror or err
            raise InputError(f"cannot lock {self.what} {self.path}: {why}") from None
        except InputError:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                self.lock.unlink()
            os.close(self.fd)  # releases the lock
            self.fd = None
        for folder in self.made:  # the folders made for the lock, if nothing else came
            with contextlib.suppress(OSError):
                folder.rmdir()


def blender_exit_on_stderr() -> None:
    """What Blender prints as this process ends goes to stderr, not stdout: its allocator's
    "Error: Not freed memory blocks: N" (bpy 5.0.1 leaks 14 blocks a mesh reading a file
    of Blender 5.1 or later) would follow a report written to ``-``. The atexit handlers
    run before the C++ destructors that print it."""

    if _EXIT_ON_STDERR:
        return
    _EXIT_ON_STDERR.append(True)

    def move() -> None:
        with contextlib.suppress(OSError, ValueError):
            sys.stdout.flush()
            os.dup2(2, 1)

    atexit.register(move)


_EXIT_ON_STDERR: list = []  # registered once a process
