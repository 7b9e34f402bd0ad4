"""The HTML report: DIR/index.html and the pictures beside it, one self-contained folder.

The page loads nothing from the network (no external script, style or font; its Content
Security Policy forbids it) and names its pictures by relative paths inside the folder,
so the folder can be moved or archived as a CI artifact. The files' cases are embedded
as JSON and a small script draws the table a page at a time (failures first, sortable,
filterable; its state is in the address's #fragment, so a view can be linked) and the
chosen file's pictures and disagreeing rays. Nothing here imports bpy.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import html
import json
import os
import re
import stat
from importlib.resources import files
from pathlib import Path, PurePath
from urllib.parse import quote

from ... import __version__
from ..atomic import write_bytes
from ..report import jsonable
from ..schema import summarise
from .cases import case_order

# The pictures a file can have, in the order the page shows them.
PICTURES = {
    "snapshot": "Overlay snapshot",
    "normal": "Normal",
    "depth": "Depth",
    "object_id": "Object id",
    "hit_mask": "Hit mask",
    "coverage": "Coverage",
    "surface_diff": "Surface difference",
    "normal_diff": "Normal difference",
}
PICTURE_FOLDER = "pictures"
ENTRY_KEYS = (
    "file",
    "scene",
    "report",
    "status",
    "reason",
    "rays",
    "hits",
    "ray_cast_hits",
    "disagreements",
    "silhouette",
    "occluded",
    "flipped",
    "max_surface_error",
    "max_normal_error_deg",
    "checked_rays",
    "coverage",
    "failures",
    "coarse",
    "frame",
)
ROW_KEYS = ENTRY_KEYS + (
    "seconds",
    "worst",
    "rays_shown",
    "disagreements_listed",
    "warnings",
    "camera",
    "objects",
    "modelled",
)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MAX_PICTURE_BYTES = 256 << 20  # a 16k x 16k map is about 100 MB


def _picture_file(entry: object) -> str | None:
    """The PNG path of a report's picture entry: a map's {"file": ...} or a bare path."""
    if isinstance(entry, str):
        return entry
    if isinstance(entry, dict) and isinstance(entry.get("file"), str):
        return entry["file"]
    return None


def vet_picture(path: str, case: dict) -> tuple[Path | None, str | None]:
    """A picture a report names, if it may be shown: inside the report's folder tree
    (``case["trees"]``, resolved with every symlink followed; a relative path taken from
    the report's own folder, never the current one), a regular file and a PNG by its
    signature. Else (None, why not): a path in a report is a request to read a file."""
    trees = [Path(t) for t in case.get("trees") or ()]
    base = case.get("report_dir")
    try:
        given = Path(path)
        if not given.is_absolute():
            if base is None:
                return None, "a relative path with no report folder to take it from"
            given = Path(base) / given
        real = given.resolve(strict=True)
        if not any(real == t or t in real.parents for t in trees):
            return None, "outside the report's folder"
        info = real.stat()
        if not stat.S_ISREG(info.st_mode):
            return None, "not a regular file"
        if info.st_size > MAX_PICTURE_BYTES:
            return None, f"larger than {MAX_PICTURE_BYTES >> 20} MB"
        with open(real, "rb") as f:
            if f.read(len(PNG_SIGNATURE)) != PNG_SIGNATURE:
                return None, "not a PNG file"
    except (OSError, ValueError, RuntimeError):  # gone, unreadable, a NUL in it, a loop
        return None, "not found"
    return real, None


def link(rel: PurePath) -> str:
    """A relative URL of a path inside the page's folder: each segment percent-encoded (a
    file named "javascript:..." or holding # ? % stays a file), led by "./"."""
    return "./" + "/".join(quote(part, safe="") for part in rel.parts)


def place_pictures(case: dict, k: int, folder: Path, made: list[Path]) -> list[dict]:
    """The case's pictures for the page: those already in ``folder`` (the maps of
    ``validate --html`` without ``--images``) are used where they are, the others copied
    to folder/pictures/<k>/ (each copy appended to ``made``). A picture that may not be
    shown (``vet_picture``) is listed with its path and why, not shown."""
    images = _dict(case.get("images"))
    maps = _dict(images.get("maps"))
    sources = {"snapshot": images.get("snapshot"), **maps}
    out = []
    for key, title in PICTURES.items():
        path = _picture_file(sources.get(key))
        if path is None:
            continue
        scale = {k: v for k, v in _dict(maps.get(key)).items() if k != "file"}
        item = {"key": key, "title": title, "scale": scale, "src": None, "path": path, "why": None}
        real, why = vet_picture(path, case)
        if real is not None and folder in real.parents:
            item["src"] = link(real.relative_to(folder))
        elif real is not None:
            data = real.read_bytes()[: MAX_PICTURE_BYTES + 1]
            if data.startswith(PNG_SIGNATURE) and len(data) <= MAX_PICTURE_BYTES:
                rel = PurePath(PICTURE_FOLDER, str(k), f"{key}.png")
                write_bytes(folder / rel, data, "picture")
                made.append(folder / rel)
                item["src"] = link(rel)
            else:  # changed since it was looked at
                why = "not a PNG file"
        item["why"] = why
        out.append(item)
    return out


def _dict(value: object) -> dict:
    return value if isinstance(value, dict) else {}


def shared_folder(paths: list[str]) -> str | None:
    """The folder all the (absolute) paths lie under, or None."""
    paths = [p for p in paths if p]
    if not paths or not all(PurePath(p).is_absolute() for p in paths):
        return None
    return os.path.commonpath([str(PurePath(p).parent) for p in paths])


def page_data(cases: list[dict], folder: Path, made: list[Path] | None = None) -> dict:
    """What the page's script draws: totals and one row per file (pictures placed), each
    file named by its path under the folder they share."""
    cases = case_order(cases)
    summary = summarise([{k: v for k, v in c.items() if k in ENTRY_KEYS} for c in cases])
    under = shared_folder([c.get("file") for c in cases])
    rows = []
    for k, case in enumerate(cases):
        row = {key: case.get(key) for key in ROW_KEYS}
        row["i"] = k
        row["name"] = os.path.relpath(row["file"], under) if under and row["file"] else row["file"]
        if case.get("frame_asked"):  # a row per frame, the file's together
            row["name"] = f"{row['name']} (frame {case['frame']})"
        row["pictures"] = place_pictures(case, k, folder, made if made is not None else [])
        rows.append(row)
    return {
        "version": __version__,
        "totals": summary["totals"],
        "passed": summary["passed"],
        "under": under,
        "files": rows,
    }


def not_shown(data: dict) -> list[str]:
    """One line per picture a report names that the page does not show, and why."""
    return [
        f"{row['report'] or row['file']}: picture {p['key']} not shown: {p['path']!r} is {p['why']}"
        for row in data["files"]
        for p in row["pictures"]
        if p["src"] is None
    ]


def _script_json(data: dict) -> str:
    """JSON safe inside a <script> element: no '<', '>' or '&' of its own (and no NaN,
    which a report read back may hold: null, as the reports write it)."""
    text = json.dumps(jsonable(data), separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _hash(text: str) -> str:
    """A CSP source for an inline element of exactly this text."""
    digest = hashlib.sha256(text.encode("utf-8")).digest()
    return f"'sha256-{base64.b64encode(digest).decode()}'"


def policy(page: str) -> str:
    """The page's Content Security Policy: nothing from anywhere but its own folder's
    pictures, and only its own style and script, by their hashes (no 'unsafe-inline':
    nothing a report's text could become runs or styles the page)."""
    style = re.search(r"<style>(.*?)</style>", page, re.S).group(1)
    script = re.search(r"<script>(.*?)</script>", page, re.S).group(1)
    return (
        f"default-src 'none'; img-src 'self' file:; style-src {_hash(style)}; "
        f"script-src {_hash(script)}; base-uri 'none'; form-action 'none'"
    )


def render_page(data: dict) -> str:
    """index.html's text."""
    page = files(__package__).joinpath("page.html").read_text(encoding="utf-8")
    t = data["totals"]
    title = (
        f"Analytic Raycast: {t['files']:,} files, {t['passed']:,} passed, {t['failed']:,} failed"
    )
    return (
        page.replace("@CSP@", html.escape(policy(page)))
        .replace("@TITLE@", html.escape(title))
        .replace("@DATA@", _script_json(data))
    )


def write_html(folder: str | os.PathLike, cases: list[dict]) -> tuple[Path, list[str]]:
    """Write folder/index.html (last, whole) and its pictures; the page's path and a line
    for each picture not shown. On a failure nothing of it is left: the pictures copied
    and the folders made are removed again."""
    folder = Path(folder).resolve()
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    made: list[Path] = []
    try:
        data = page_data(cases, folder, made)
        page = folder / "index.html"
        write_bytes(page, render_page(data).encode("utf-8"), "HTML report")
    except BaseException:
        for path in made:
            path.unlink(missing_ok=True)
        for path in sorted(
            {p for m in made for p in m.parents if folder in p.parents},
            key=lambda p: len(p.parts),
            reverse=True,
        ):
            with contextlib.suppress(OSError):
                path.rmdir()  # only if empty: pictures/<k>/
        for path in missing:  # innermost first
            with contextlib.suppress(OSError):
                path.rmdir()
        raise
    return page, not_shown(data)
