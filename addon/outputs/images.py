"""Per-pixel maps of one analysis on a ray grid: what a person opens first.

Each map is an (rows, cols, 3) array at the ray grid's size, row 0 at the top as Blender
renders, with the scale that decodes it. Pixels whose ray hits nothing are black.
"""

from __future__ import annotations

import colorsys
import zlib
from pathlib import Path

import numpy as np

from ..analytic.tracer import Trace
from ..judge.answer import UNMODELLED
from ..judge.compare import Comparison
from .png import write_png

DEPTH_FLOOR = 0.1  # the farthest hit is this grey, so that it stays apart from a miss


def palette(name: str) -> list[float]:
    """A stable colour for an object: the same name gives the same colour in every file."""
    hue = (zlib.crc32(name.encode("utf-8")) % 3600) / 3600
    return list(colorsys.hsv_to_rgb(hue, 0.7, 0.95))


APART = 0.12  # colours closer than this in every channel are too close to tell apart
TONES = ((0.7, 0.95), (0.95, 0.7), (0.45, 1.0), (0.9, 0.45))  # (saturation, value)
GOLDEN = 0.6180339887498949


def palettes(names: list[str]) -> np.ndarray:
    """(m, 3) colours for the objects: each its stable palette() colour, unless that is too
    close to the colour of an object before it in name order; then the first colour apart
    from all of them along a golden-ratio walk of hues and tones. The report's palette
    is the key either way."""
    cell = APART
    taken: dict[tuple, list] = {}
    out = np.zeros((len(names), 3))

    def free(rgb) -> bool:
        key = tuple(int(c // cell) for c in rgb)
        for dk in np.ndindex(3, 3, 3):
            for other in taken.get(tuple(k + d - 1 for k, d in zip(key, dk, strict=True)), ()):
                if max(abs(a - b) for a, b in zip(rgb, other, strict=True)) < APART:
                    return False
        return True

    for j in sorted(range(len(names)), key=lambda j: names[j]):
        rgb = palette(names[j])
        hue = (zlib.crc32(names[j].encode("utf-8")) % 3600) / 3600
        for step in range(1, 64):
            if free(rgb):
                break
            sat, val = TONES[step % len(TONES)]
            rgb = list(colorsys.hsv_to_rgb((hue + step * GOLDEN) % 1.0, sat, val))
        taken.setdefault(tuple(int(c // cell) for c in rgb), []).append(rgb)
        out[j] = rgb
    return out


# The coverage map's colours: checked, not checked, on a coarse mesh (linear RGB).
COVERAGE = {
    "checked": (0.1, 0.75, 0.2),
    "not checked": (0.9, 0.15, 0.1),
    "coarse": (0.95, 0.8, 0.1),
}


def maps(
    trace: Trace, comparison: Comparison | None = None, coarse: list[str] | None = None
) -> tuple[dict, dict]:
    """The maps as arrays, and the scales written into the report; ``coarse`` names the
    coarse meshes the coverage map marks."""
    rows, cols = trace.rays.shape
    n = len(trace.rays)
    hit = trace.nearest >= 0
    k = trace.nearest[hit]
    grid = trace.rays.grid
    full = grid.full if grid is not None else None

    def image(values: np.ndarray) -> np.ndarray:
        window = values.reshape(rows, cols, 3)
        if full is None:
            return window
        # A render border that is not cropped: the whole frame, black outside the border.
        whole = np.zeros((*full, 3))
        r0, c0 = grid.first[0] // grid.stride, grid.first[1] // grid.stride
        whole[r0 : r0 + rows, c0 : c0 + cols] = window
        return whole

    normal = np.zeros((n, 3))
    normal[hit] = (trace.hit_normal[k] + 1) / 2
    t = trace.hit_t[k]
    near, far = (float(t.min()), float(t.max())) if len(t) else (None, None)
    depth = np.zeros(n)
    if len(t):
        span = (far - near) or 1.0
        depth[hit] = DEPTH_FLOOR + (1 - DEPTH_FLOOR) * (far - t) / span
    names = [s.name for s in trace.shapes]
    colours = palettes(names).reshape(-1, 3)
    ids = np.zeros((n, 3))
    ids[hit] = colours[trace.hit_obj[k]]
    arrays = {
        "normal": image(normal),
        "depth": image(np.repeat(depth[:, None], 3, axis=1)),
        "object_id": image(ids),
        "hit_mask": image(np.repeat(hit[:, None].astype(float), 3, axis=1)),
    }
    scales = {
        "normal": {"encoding": "RGB = (n + 1) / 2 of the unit outward normal; black: no hit"},
        "depth": {
            "encoding": f"grey = {DEPTH_FLOOR} + {1 - DEPTH_FLOOR} (far - t) / (far - near); "
            "black: no hit",
            "near": near,
            "far": far,
        },
        "object_id": {
            "encoding": "a colour per object; black: no hit",
            "palette": dict(zip(names, colours.tolist(), strict=True)),
        },
        "hit_mask": {"encoding": "white: the analytic ray hits, black: it misses"},
    }
    if comparison is not None:
        # What the verdict covers: where Blender's ray casting stops, checked (on a
        # modelled primitive), on a coarse mesh, or not checked.
        obj = comparison.other.obj
        cover = np.zeros((n, 3))
        cover[obj >= 0] = COVERAGE["checked"]
        cover[obj == UNMODELLED] = COVERAGE["not checked"]
        names = [s.name for s in trace.shapes]
        marked = [j for j, name in enumerate(names) if name in set(coarse or ())]
        cover[np.isin(obj, marked)] = COVERAGE["coarse"]
        arrays["coverage"] = image(cover)
        scales["coverage"] = {
            "encoding": "where Blender's ray casting stops: green checked against a modelled "
            "primitive, yellow on a coarse mesh, red not checked; black: it stops nowhere",
            "colours": {k: list(v) for k, v in COVERAGE.items()},
        }
        for key, values, unit in (
            ("surface_diff", comparison.surface_error, "scene units"),
            ("normal_diff", comparison.normal_error_deg, "degrees"),
        ):
            known = np.isfinite(values)
            top = float(values[known].max()) if known.any() else 0.0
            grey = np.zeros(n)
            grey[known] = values[known] / top if top > 0 else 0.0
            arrays[key] = image(np.repeat(grey[:, None], 3, axis=1))
            scales[key] = {
                "encoding": f"grey = difference / max, in {unit}, against Blender's ray_cast; "
                "black: zero or not compared",
                "max": top,
            }
    return arrays, scales


# Every picture a file's images folder may hold (its maps and the overlay snapshot).
PICTURE_FILES = ("normal", "depth", "object_id", "hit_mask", "coverage", "surface_diff")
PICTURE_FILES += ("normal_diff", "snapshot")


def clear_maps(folder: str | Path) -> None:
    """Remove the pictures an earlier run left in a file's images folder: the new set
    replaces them, and none that this run does not write stays beside its report."""
    for key in PICTURE_FILES:
        (Path(folder) / f"{key}.png").unlink(missing_ok=True)


def write_maps(
    folder: str | Path,
    trace: Trace,
    comparison: Comparison | None,
    coarse: list[str] | None = None,
) -> dict:
    """Write every map as FOLDER/<map>.png; returns the report's "images" entry."""
    folder = Path(folder)
    arrays, scales = maps(trace, comparison, coarse)
    for key, arr in arrays.items():
        write_png(folder / f"{key}.png", arr)
        scales[key]["file"] = str(folder / f"{key}.png")
    rows, cols = next(iter(arrays.values())).shape[:2]
    return {"size": [cols, rows], "stride": trace.rays.stride, "maps": scales}
