"""Reading the user's JSON files, with one clear line for anything wrong in them.

Only regular files are read: a folder, a pipe, a device (``/dev/zero``) or a socket is
refused before a byte is read, and so is a file larger than its kind's bound. A
primitives file is small, and read whole by Python's json. A ray file is read as a
stream, a block at a time, after a first pass has counted its rays and checked that they
fit in the memory available: runs of entries of the usual shape ``{"origin": [x, y, z],
"direction": [dx, dy, dz]}`` (either key order, any JSON whitespace) are matched by one
regular expression and their numbers parsed straight into the component-major arrays the
rays are kept in, 48 bytes a ray where json.loads builds some 600 of objects. Any other
entry is read by Python's json on its own, and a file with more than a "rays" list at its
top is read whole; either way the first bad entry is named. Numbers read as json reads
them: ``float()`` of their text, bit for bit (an integer's ``float(int(text))``, the
same double but for ``-0``, which json reads as the integer 0).
"""

from __future__ import annotations

import codecs
import json
import math
import os
import re
import stat
from pathlib import Path
from typing import BinaryIO

import numpy as np

from .kinds import MAX_COORDINATE, READERS, Fields, Kind
from .kinds.base import shown
from .rays import Rays, make_rays

# A primitives file is read whole by json (some 10 bytes of objects a byte): 64 MB is
# some 400,000 primitives. Reports and other JSON: 256 MB.
PRIMITIVES_LIMIT = 64_000_000
JSON_LIMIT = 256_000_000
# What a ray costs a run at its peak (its arrays, the trace's and the comparison's per
# ray; camera rays are refused by the same figure), and the share of the memory
# available (MemAvailable) a run may plan on.
BYTES_PER_RAY = 330
MEMORY_SHARE = 0.8
# A ray file read whole (not laid out as {"rays": [...]} alone) costs json's objects, some
# 6 bytes a byte of text, and the text itself.
WHOLE_BYTES_PER_BYTE = 8
BLOCK = 1 << 24  # a ray file is read 16 MiB at a time


class InputError(Exception):
    """Bad input: the message names the file, the entry and the problem, in one line."""


class NoCamera(InputError):
    """A scene with no camera to cast rays from: among several files, a status of its own
    (nothing to check there without one), not an unreadable file."""


def available_memory() -> int:
    """Bytes this machine can still give (MemAvailable), or 8 GiB if it does not say."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 8 * 2**30


def _size(n: float) -> str:
    """Bytes as a message gives them: 1.5 GB, 300 MB, 12 kB."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:,.1f}".removesuffix(".0") + f" {unit}"
    return f"{int(n)} bytes"


_NOT_REGULAR = (
    (stat.S_ISFIFO, "a pipe"),
    (stat.S_ISCHR, "a device"),
    (stat.S_ISBLK, "a device"),
    (stat.S_ISSOCK, "a socket"),
)


def open_input(path: str | Path, what: str, limit: int, bound: str = "") -> tuple[BinaryIO, int]:
    """A regular file of at most ``limit`` bytes (``bound``: why), opened for reading, and
    its size; or InputError naming what it is instead. A pipe is opened without waiting for
    a writer (O_NONBLOCK) and refused like any other file that is not regular."""
    path = Path(path)
    nonblock = getattr(os, "O_NONBLOCK", 0)  # not on Windows, which has no FIFOs to wait on
    try:
        fd = os.open(path, os.O_RDONLY | nonblock | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(f"{what} file not found: {path}") from None
    except IsADirectoryError:
        raise InputError(f"{what} file is a folder: {path}") from None
    except OSError as err:
        raise InputError(f"cannot read {what} file {path}: {err.strerror or err}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise InputError(f"{what} file is a folder: {path}")
        if not stat.S_ISREG(info.st_mode):
            kind = next((n for test, n in _NOT_REGULAR if test(info.st_mode)), "a special file")
            raise InputError(f"{what} file {path} is {kind}, not a regular file")
        if info.st_size > limit:
            raise InputError(
                f"{what} file {path} is {_size(info.st_size)}: larger than the "
                f"{_size(limit)} a {what} file may be{bound}"
            )
        if nonblock:
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb"), info.st_size
    except BaseException:
        os.close(fd)
        raise


def _read_all(f: BinaryIO, path: Path, what: str, limit: int) -> bytes:
    """The whole file, a block at a time, or InputError if it grows beyond ``limit``
    while it is read."""
    parts, total = [], 0
    try:
        while total <= limit and (part := f.read(min(BLOCK, limit + 1 - total))):
            parts.append(part)
            total += len(part)
    except OSError as err:
        raise InputError(f"cannot read {what} file {path}: {err.strerror or err}") from None
    if total > limit:
        raise InputError(
            f"{what} file {path} grew while it was read, past the "
            f"{_size(limit)} a {what} file may be"
        )
    return b"".join(parts)


def _what(err: json.JSONDecodeError) -> str:
    """json's message without its trailing "at" ("Unterminated string starting at")."""
    return err.msg.removesuffix(" at")


def _parse(data: bytes, path: Path, what: str) -> object:
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark is fine
    except UnicodeDecodeError as err:
        raise InputError(f"cannot read {what} file {path}: not UTF-8 ({err.reason})") from None
    try:
        return json.loads(text)  # NaN and Infinity read as floats: checked entry by entry
    except json.JSONDecodeError as err:
        raise InputError(f"{path}: not valid JSON ({_what(err)} at line {err.lineno})") from None
    except RecursionError:
        raise InputError(f"{path}: JSON nested too deeply to be a {what} file") from None
    except ValueError as err:  # e.g. an integer of more digits than Python converts
        raise InputError(f"{path}: not usable JSON ({err})") from None


def load_json(path: str | Path, what: str, limit: int = JSON_LIMIT) -> object:
    """A JSON file read whole: a regular file of at most ``limit`` bytes (InputError for
    anything else, or for anything wrong in it)."""
    path = Path(path)
    f, _ = open_input(path, what, limit)
    with f:
        data = _read_all(f, path, what, limit)
    return _parse(data, path, what)


def _vector(value, where: str, limit: bool = True) -> list[float]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 3
        or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in value)
    ):
        raise InputError(f"{where} must be a list of 3 numbers, got {shown(value)}")
    try:
        out = [float(c) for c in value]
    except OverflowError:
        raise InputError(f"{where} has a number too large for a double") from None
    if not all(math.isfinite(c) for c in out):
        raise InputError(f"{where} is not finite: {value}")
    if limit and max(abs(c) for c in out) > MAX_COORDINATE:
        raise InputError(
            f"{where} is outside the supported range (coordinates within "
            f"+-{MAX_COORDINATE:g}): {value}"
        )
    return out


def _entries(data, key: str, path: Path) -> list:
    if not isinstance(data, dict) or not isinstance(data.get(key), list):
        raise InputError(f'{path}: expected an object with a "{key}" list')
    return data[key]


# -- ray files -----------------------------------------------------------------------

_WS = rb"[ \t\n\r]*+"  # JSON's whitespace, exactly (\s would take \f and \v too)
# JSON's number, exactly (no "+1", "01", "1.", ".5", NaN or Infinity: those go to json).
_NUMBER = rb"-?+(?:0|[1-9][0-9]*+)(?:\.[0-9]++)?+(?:[eE][-+]?+[0-9]++)?+"
_TRIPLE = rb"\[" + _WS + (_WS + b"," + _WS).join([_NUMBER] * 3) + _WS + rb"\]"


def _entry(first: bytes, second: bytes) -> bytes:
    return (
        rb"\{"
        + _WS
        + first
        + _WS
        + b":"
        + _WS
        + _TRIPLE
        + _WS
        + b","
        + _WS
        + second
        + _WS
        + b":"
        + _WS
        + _TRIPLE
        + _WS
        + rb"\}"
    )


_KEYS = (b'"origin"', b'"direction"')
# Per key order: a run of whole entries, each with the comma after it (possessive: no
# backtracking, one pass over the text), the list's last entry, and whether the direction
# comes first.
_FAST = tuple(
    (
        re.compile(b"(?:" + _entry(a, b) + _WS + b"," + _WS + b")*+"),
        re.compile(_entry(a, b) + _WS + rb"\]"),
        swapped,
    )
    for (a, b), swapped in ((_KEYS, False), (_KEYS[::-1], True))
)
_HEAD = re.compile(_WS + rb"\{" + _WS + b'"rays"' + _WS + b":" + _WS + rb"\[" + _WS)
_SPACE = re.compile(_WS)
# All but the numbers, once "direction" is gone (no letter of "origin" is in a number).
_TO_SPACES = bytes.maketrans(b'{}[]:,"origin', b" " * 13)
_DECODER = json.JSONDecoder()


class _Text:
    """A ray file's bytes, a window at a time: ``buf[pos:]`` is what is still to read."""

    def __init__(self, f: BinaryIO, path: Path, limit: int, block: int):
        self.f, self.path, self.limit, self.block = f, path, limit, block
        self.buf, self.pos, self.eof = b"", 0, False
        self.lines = 0  # line breaks before buf
        self.start = 0  # the file offset of buf[0]
        self.read = 0

    def fill(self, need: int | None = None) -> None:
        """At least ``need`` bytes (a block) after pos, unless the file ends first."""
        need = self.block if need is None else need
        while not self.eof and len(self.buf) - self.pos < need:
            self.lines += self.buf.count(b"\n", 0, self.pos)
            self.start += self.pos
            try:
                data = self.f.read(max(self.block, need))
            except OSError as err:
                raise InputError(
                    f"cannot read rays file {self.path}: {err.strerror or err}"
                ) from None
            self.read += len(data)
            if self.read > self.limit:
                raise InputError(
                    f"rays file {self.path} grew while it was read, past the "
                    f"{_size(self.limit)} a rays file may be"
                )
            self.buf, self.pos, self.eof = self.buf[self.pos :] + data, 0, not data

    def offset(self) -> int:
        """Where pos is in the file (buf moves as it is filled)."""
        return self.start + self.pos

    def line(self, pos: int) -> int:
        return self.lines + self.buf.count(b"\n", 0, pos) + 1

    def invalid(self, msg: str, pos: int) -> InputError:
        return InputError(f"{self.path}: not valid JSON ({msg} at line {self.line(pos)})")

    def skip_space(self) -> None:
        while True:
            self.pos = _SPACE.match(self.buf, self.pos).end()
            if self.pos < len(self.buf) or self.eof:
                return
            self.fill(1)

    def peek(self) -> int | None:
        self.fill(1)
        return self.buf[self.pos] if self.pos < len(self.buf) else None

    def value(self) -> object:
        """The JSON value at pos, as json.loads reads it; pos moves past it. The window
        decoded grows until the value ends inside it (or the file does)."""
        window = 1 << 10
        while True:
            self.fill(window)
            data = self.buf[self.pos : self.pos + window]
            final = self.eof and self.pos + window >= len(self.buf)
            try:  # not final: an incomplete character at the end waits for the next window
                text, _ = codecs.utf_8_decode(data, "strict", final)
            except UnicodeDecodeError as err:
                raise InputError(
                    f"cannot read rays file {self.path}: not UTF-8 ({err.reason})"
                ) from None
            try:
                value, end = _DECODER.raw_decode(text)
            except json.JSONDecodeError as err:
                # An error at the window's end (or in a string it cuts) may be the end of
                # the window, not of the value: look again with more.
                if not final and (err.pos >= len(text) - 9 or err.msg.startswith("Unterm")):
                    window *= 4
                    continue
                raise self.invalid(_what(err), self.pos + len(text[: err.pos].encode())) from None
            except RecursionError:
                raise InputError(f"{self.path}: JSON nested too deeply to be a rays file") from None
            except ValueError as err:  # an integer of more digits than Python converts
                raise InputError(f"{self.path}: not usable JSON ({err})") from None
            if not final and end >= len(text) - 1:  # a number may go on past the window
                window *= 4
                continue
            self.pos += end if text.isascii() else len(text[:end].encode())
            return value


class _RayReader:
    """Rays read into (3, n) origins and directions, growing only past the count."""

    def __init__(self, path: Path, capacity: int):
        self.path = path
        self.n = 0
        self.origins = np.empty((3, max(capacity, 1)))
        self.directions = np.empty((3, max(capacity, 1)))

    def _room(self, k: int) -> None:
        cap = self.origins.shape[1]
        if self.n + k > cap:  # more entries than the count found: entries json reads
            new = max(2 * cap, self.n + k)
            for name in ("origins", "directions"):
                grown = np.empty((3, new))
                grown[:, : self.n] = getattr(self, name)[:, : self.n]
                setattr(self, name, grown)

    def add(self, ray: object) -> None:
        """One entry as json read it, checked; the first bad one is named."""
        where = f"{self.path}: ray {self.n}"
        if not isinstance(ray, dict):
            raise InputError(f"{where} must be an object with origin and direction")
        origin = _vector(ray.get("origin"), f"{where} origin")
        direction = _vector(ray.get("direction"), f"{where} direction", limit=False)
        if not any(direction):
            raise InputError(f"{where} direction is zero")
        self._room(1)
        self.origins[:, self.n] = origin
        self.directions[:, self.n] = direction
        self.n += 1

    def add_run(self, run: bytes, swapped: bool) -> bool:
        """A run of entries of the usual shape, their numbers parsed at once; False (and
        nothing added) if one of them is bad or the run is not all it seemed."""
        k = run.count(b"{")
        text = run.replace(_KEYS[1], b" ").translate(_TO_SPACES)
        numbers = np.fromstring(text, dtype=np.float64, sep=" ")  # PyOS_string_to_double
        if numbers.size != 6 * k:
            return False
        zeros = np.flatnonzero((numbers == 0) & np.signbit(numbers))
        if zeros.size:  # json reads the integer -0 as 0 (and -0.0 as -0.0)
            tokens = text.split()
            for i in zeros.tolist():
                if tokens[i] == b"-0":
                    numbers[i] = 0.0
        block = numbers.reshape(k, 6)
        origins, directions = block[:, :3], block[:, 3:]
        if swapped:
            origins, directions = directions, origins
        if not (
            np.isfinite(block).all()
            and np.abs(origins).max() <= MAX_COORDINATE
            and np.any(directions != 0, axis=1).all()
        ):
            return False
        self._room(k)
        self.origins[:, self.n : self.n + k] = origins.T
        self.directions[:, self.n : self.n + k] = directions.T
        self.n += k
        return True

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        if n == self.origins.shape[1]:
            return self.origins, self.directions
        return np.ascontiguousarray(self.origins[:, :n]), np.ascontiguousarray(
            self.directions[:, :n]
        )


def _count_rays(f: BinaryIO, path: Path, block: int) -> int:
    """How many "direction" keys the file holds: its rays, or more (never fewer in a file
    of the usual shape), counted a block at a time."""
    key, count, tail = _KEYS[1], 0, b""
    try:
        while chunk := f.read(block):
            data = tail + chunk
            count += data.count(key)  # the key cannot overlap itself: none counted twice
            tail = data[-(len(key) - 1) :]
        f.seek(0)
    except OSError as err:
        raise InputError(f"cannot read rays file {path}: {err.strerror or err}") from None
    return count


def _stream_rays(f: BinaryIO, path: Path, limit: int, count: int, block: int) -> _RayReader | None:
    """The rays of a file laid out as {"rays": [...]} alone, read as a stream; None for
    a file laid out otherwise (to be read whole)."""
    text = _Text(f, path, limit, block)
    text.fill(max(block, 256))  # the head whole, in blocks of any size
    if text.buf.startswith(codecs.BOM_UTF8):
        text.pos = len(codecs.BOM_UTF8)
    head = _HEAD.match(text.buf, text.pos)
    if head is None:
        return None
    text.pos = head.end()
    rays = _RayReader(path, count)
    if text.peek() == ord("]"):
        text.pos += 1
        if _end(text):
            raise InputError(f"{path}: the rays list is empty")
        return None
    while True:
        text.skip_space()  # after a comma the last block ended on
        text.fill()
        for run, _, swapped in _FAST:
            end = run.match(text.buf, text.pos).end()
            if end > text.pos:
                if rays.add_run(text.buf[text.pos : end], swapped):
                    text.pos = end
                else:  # a bad entry among them: json names it
                    stop = text.start + end
                    while text.offset() < stop:
                        _json_entry(text, rays)
                break
        else:  # the list's last entry, or an entry json reads
            done = _last_entry(text, rays) or _json_entry(text, rays)
            if done:
                return rays if _end(text) else None


def _last_entry(text: _Text, rays: _RayReader) -> bool:
    """The list's last entry, of the usual shape, and its "]" (False: not found here)."""
    for _, last, swapped in _FAST:
        match = last.match(text.buf, text.pos)
        if match is not None and rays.add_run(text.buf[text.pos : match.end() - 1], swapped):
            text.pos = match.end()
            return True
    return False


def _json_entry(text: _Text, rays: _RayReader) -> bool:
    """One entry read by json and the comma or bracket after it; whether the list ended."""
    rays.add(text.value())
    text.skip_space()
    after = text.peek()
    if after == ord(","):
        text.pos += 1
        text.skip_space()
        return False
    if after == ord("]"):
        text.pos += 1
        return True
    raise text.invalid("Expecting ',' delimiter", text.pos)


def _end(text: _Text) -> bool:
    """After the rays list: the file's end (True), or more keys (False: read it whole)."""
    text.skip_space()
    after = text.peek()
    if after == ord(","):
        return False
    if after != ord("}"):
        raise text.invalid("Expecting ',' delimiter", text.pos)
    text.pos += 1
    text.skip_space()
    if text.peek() is not None:
        raise text.invalid("Extra data", text.pos)
    return True


def _whole_rays(data: object, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The rays of a file json read whole, as (3, n) arrays."""
    entries = _entries(data, "rays", path)
    if not entries:
        raise InputError(f"{path}: the rays list is empty")
    try:  # the whole list as arrays at once; a malformed one is read entry by entry below
        origins = np.array([ray["origin"] for ray in entries], dtype=np.float64)
        directions = np.array([ray["direction"] for ray in entries], dtype=np.float64)
        good = (
            origins.shape == directions.shape == (len(entries), 3)
            and np.isfinite(origins).all()
            and np.abs(origins).max() <= MAX_COORDINATE
            and np.isfinite(directions).all()
            and np.any(directions != 0, axis=1).all()
            # numbers only: numpy would take True or "1.5" for a coordinate
            and all(
                type(c) in (int, float) for r in entries for c in (*r["origin"], *r["direction"])
            )
        )
    except (TypeError, KeyError, ValueError, OverflowError):
        good = False
    if good:
        return np.ascontiguousarray(origins.T), np.ascontiguousarray(directions.T)
    rays = _RayReader(path, len(entries))
    for ray in entries:
        rays.add(ray)
    return rays.arrays()


def read_rays(path: str | Path, *, block: int = BLOCK) -> Rays:
    """RAYS.json: {"rays": [{"origin": [x, y, z], "direction": [dx, dy, dz]}, ...]}, read
    ``block`` bytes at a time (tests take small blocks, to cross their edges often).

    Refused before it is read if it is larger than the memory available, or holds more
    rays than a run of them would find room for."""
    path = Path(path)
    free = available_memory()
    f, size = open_input(path, "rays", free, " (the memory available)")
    with f:
        count = _count_rays(f, path, block)
        if count * BYTES_PER_RAY > MEMORY_SHARE * free:
            raise InputError(
                f"{path}: {count:,} rays would need about {_size(count * BYTES_PER_RAY)} of "
                f"memory, and {_size(free)} is available"
            )
        rays = _stream_rays(f, path, free, count, block)
        if rays is not None:
            origins, directions = rays.arrays()
        else:  # more than a "rays" list at its top: json reads it whole
            if size * WHOLE_BYTES_PER_BYTE > MEMORY_SHARE * free:
                raise InputError(
                    f'{path}: a ray file with more than a "rays" list at its top is read '
                    f"whole, which for {_size(size)} needs about "
                    f"{_size(size * WHOLE_BYTES_PER_BYTE)}, and {_size(free)} of memory is "
                    "available"
                )
            f.seek(0)
            origins, directions = _whole_rays(
                _parse(_read_all(f, path, "rays", free), path, "rays"), path
            )
    # (n, 3) views of the component-major arrays: make_rays keeps them without a copy.
    return make_rays(origins.T, directions.T)


# -- primitive files -----------------------------------------------------------------


def _label(name: str) -> str:
    """A name as a message gives it: as it is, or as JSON if it would break the line."""
    return name if name.isprintable() and len(name) <= 80 else shown(name, 80)


def read_primitives(path: str | Path) -> list[Kind]:
    """PRIMITIVES.json: {"objects": [{"name", "kind", ...its parameters}, ...]} (README)."""
    path = Path(path)
    entries = _entries(load_json(path, "primitives", PRIMITIVES_LIMIT), "objects", path)
    shapes: list[Kind] = []
    names: set[str] = set()
    for i, obj in enumerate(entries):
        if not isinstance(obj, dict):
            raise InputError(f"{path}: object {i} must be a JSON object")
        name = obj.get("name", f"object {i}")
        if not isinstance(name, str) or not name:
            raise InputError(f"{path}: object {i} needs a non-empty name")
        where = f"{path}: object {i} ({_label(name)})"
        if name in names:
            raise InputError(f"{where}: the name is used twice")
        names.add(name)
        kind = obj.get("kind")
        if not isinstance(kind, str) or kind not in READERS:
            what = (
                f"unknown kind {kind[:40]!r}"
                if isinstance(kind, str)
                else (f"kind must be a string, got {shown(kind, 40)}")
            )
            raise InputError(f"{where}: {what} ({', '.join(READERS)})")
        try:  # what the checks let through must not leave the doubles unsaid
            with np.errstate(over="raise", divide="raise", invalid="raise"):
                shapes.append(READERS[kind].read(name, Fields(obj)))
        except (ValueError, np.linalg.LinAlgError) as err:
            raise InputError(f"{where}: {err}") from None
        except FloatingPointError as err:
            raise InputError(
                f"{where}: its parameters leave the range of double arithmetic ({err})"
            ) from None
    return shapes
