"""Overlay geometry: what the viewport draws, what a bake writes, what a snapshot shows.

Plain arrays built once from an analysis result (no geometry is recomputed here beyond
placing the marks), in five layers: bounding rectangles in the image plane (or
bounding-sphere outlines for rays that are not parallel), rays, normals at the hits, the
rays that disagree with Blender's ray_cast, and markers (points): both hits of each
disagreement, and the error heat at Blender's hits.

What shows is chosen by category (``CATEGORIES``): by default what the user came for, the
hits, the normals, the disagreements and the heat; misses, culled rays and bounds on
request. Marks keep out of the way of the view: a camera's ray that hits is drawn from a
little before its hit (its own object's size), a miss across the objects' bounding sphere
only, never from the camera's eye; each mark is sized to its object (and kept thinner
than the spacing of the rays around it on a camera grid).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..analytic.kinds import rect
from ..analytic.tracer import Trace
from ..analytic.vec import unit_rows
from ..judge.answer import NO_HIT
from ..judge.compare import NORMAL_OFF, Comparison
from .legend import HEAT_STEPS, heat_legend, heat_step_colors, ramp

# What can be shown, in the panel's order; the default, and what each layer draws from.
CATEGORIES = ("hits", "normals", "disagreements", "heat", "misses", "culled", "bounds")
DEFAULT_CATEGORIES = ("hits", "normals", "disagreements", "heat")
LAYERS = ("Bounds", "Rays", "Normals", "Disagreements", "Markers")  # baked as one object each
STYLES = {  # per layer: each style's name and colour (RGBA, linear)
    "Bounds": (("candidate", (1.0, 0.75, 0.05, 1.0)), ("culled", (0.35, 0.35, 0.4, 1.0))),
    "Rays": (
        ("hit", (0.1, 0.8, 0.2, 1.0)),
        ("missed", (0.75, 0.2, 0.15, 1.0)),
        ("culled", (0.3, 0.3, 0.9, 1.0)),
    ),
    "Normals": (
        ("agree", (0.0, 0.85, 1.0, 1.0)),
        ("off", (1.0, 0.5, 0.0, 1.0)),
        ("flipped", (1.0, 0.0, 1.0, 1.0)),
        ("not compared", (0.8, 0.8, 0.8, 1.0)),
    ),
    "Disagreements": (("ray", (1.0, 0.0, 0.6, 1.0)),),
    "Markers": (
        ("analytic hit", (1.0, 1.0, 1.0, 1.0)),
        ("ray_cast hit", (1.0, 0.05, 0.05, 1.0)),
        ("heat", (1.0, 1.0, 0.0, 1.0)),
    ),
}
# Which category shows which style of a layer.
SHOWN_BY = {
    "Bounds": ("bounds", "bounds"),
    "Rays": ("hits", "misses", "culled"),
    "Normals": ("normals",) * 4,
    "Disagreements": ("disagreements",),
    "Markers": ("disagreements", "disagreements", "heat"),
}
CATEGORY_NAMES = {name: [s[0] for s in styles] for name, styles in STYLES.items()}
COLORS = {name: [s[1] for s in styles] for name, styles in STYLES.items()}
HEAT = 2  # the Markers' heat style
NOT_COMPARED = 3  # the Normals' style without a ray_cast normal to judge
NORMAL_COLORS = ("heat", "agreement", "direction")  # how normals are coloured
# Sizes, as shares of each mark's object's bounding radius r (and of the ray spacing s
# around it on a camera grid): lengths, then radii of the baked tubes and spheres.
NORMAL_SHARE = 0.3  # a normal's length
RAY_LEAD = 0.6  # how far before its hit a ray is drawn
TUBE = {"Bounds": 0.004, "Rays": 0.004, "Normals": 0.016, "Disagreements": 0.012}
TUBE_SPACING = 0.1  # no tube thicker than this share of the ray spacing
MARKER = {"analytic hit": 0.05, "ray_cast hit": 0.05, "heat": 0.03}
MARKER_SPACING = 0.25
# On screen (viewport, snapshot): line widths and point sizes in pixels, per base width.
SCREEN_WIDTH = {"Bounds": 0.75, "Rays": 0.5, "Normals": 1.5, "Disagreements": 2.0}
SCREEN_POINT = {"analytic hit": 4.0, "ray_cast hit": 4.0, "heat": 2.5}
CIRCLE_SEGMENTS = 48


@dataclass
class Lines:
    """Segments start[i] -> end[i], each of a style (an index into the layer's STYLES), a
    baked tube radius, and a value (the error the heat shows; NaN: none)."""

    start: np.ndarray  # (k, 3)
    end: np.ndarray  # (k, 3)
    category: np.ndarray  # (k,) int8
    radius: np.ndarray = None  # (k,) scene units
    value: np.ndarray = None  # (k,)
    ray: np.ndarray = None  # (k,) the ray each belongs to (-1: none)

    def __post_init__(self) -> None:
        k = len(self.start)
        self.radius = np.zeros(k) if self.radius is None else np.asarray(self.radius, float)
        self.value = np.full(k, np.nan) if self.value is None else np.asarray(self.value, float)
        self.ray = np.full(k, -1) if self.ray is None else np.asarray(self.ray)

    def __len__(self) -> int:
        return len(self.start)

    def subset(self, keep: np.ndarray) -> Lines:
        return Lines(
            self.start[keep],
            self.end[keep],
            self.category[keep],
            self.radius[keep],
            self.value[keep],
            self.ray[keep],
        )

    def counts(self, kind: str) -> dict[str, int]:
        return {n: int(np.sum(self.category == i)) for i, n in enumerate(CATEGORY_NAMES[kind])}

    def colors(self, kind: str, by_direction: bool = False) -> np.ndarray:
        """(k, 4) RGBA per segment: its style's, or RGB = the direction's xyz mapped from
        [-1, 1] to [0, 1] (a normal map's colours) when ``by_direction``."""
        if not by_direction:
            return np.asarray(COLORS[kind], dtype=np.float32)[self.category]
        d = unit_rows(self.end - self.start) if len(self) else np.zeros((0, 3))
        return np.c_[(d + 1) / 2, np.ones(len(d))].astype(np.float32)


@dataclass
class Points:
    """Markers at[i], each of a style of the Markers layer, a baked sphere radius and a value."""

    at: np.ndarray  # (k, 3)
    category: np.ndarray  # (k,) int8
    radius: np.ndarray  # (k,)
    value: np.ndarray  # (k,)
    ray: np.ndarray  # (k,)

    def __len__(self) -> int:
        return len(self.at)

    def subset(self, keep: np.ndarray) -> Points:
        return Points(
            self.at[keep], self.category[keep], self.radius[keep], self.value[keep], self.ray[keep]
        )

    def counts(self, kind: str = "Markers") -> dict[str, int]:
        return {n: int(np.sum(self.category == i)) for i, n in enumerate(CATEGORY_NAMES[kind])}


@dataclass
class Overlay:
    bounds: Lines
    rays: Lines
    normals: Lines
    disagreements: Lines
    markers: Points
    normal_length: float  # a fixed length (> 0), or 0 for each object's own
    legend: dict = field(default_factory=dict)  # measure -> {"min", "max", "units"} or None

    def of(self, kind: str) -> Lines | Points:
        return {
            "Bounds": self.bounds,
            "Rays": self.rays,
            "Normals": self.normals,
            "Disagreements": self.disagreements,
            "Markers": self.markers,
        }[kind]

    def counts(self) -> dict[str, dict[str, int]]:
        return {kind: self.of(kind).counts(kind) for kind in LAYERS}

    def shown(self, kind: str, categories) -> np.ndarray:
        """Which marks of a layer the categories show (a bool per mark)."""
        chosen = set(categories)
        styles = np.array([c in chosen for c in SHOWN_BY[kind]])
        return styles[self.of(kind).category]

    def select(self, categories) -> dict[str, Lines | Points]:
        """The layers the categories show something of, with those marks only."""
        out = {}
        for kind in LAYERS:
            if any(c in categories for c in SHOWN_BY[kind]):
                out[kind] = self.of(kind).subset(self.shown(kind, categories))
        return out

    def heat_fraction(self, values: np.ndarray, measure: str) -> np.ndarray:
        """Where values lie on the legend's range of a measure, 0 to 1 (NaN stays NaN)."""
        scale = self.legend.get(measure)
        if scale is None:
            return np.full(len(values), np.nan)
        lo, hi = scale["min"], scale["max"]
        return (values - lo) / (hi - lo) if hi > lo else np.where(np.isnan(values), np.nan, 0.0)

    def colors(self, kind: str, marks: Lines | Points, normal_colors: str = "heat") -> np.ndarray:
        """(k, 4) RGBA per mark as drawn on screen: the heat ramp for heat markers and for
        normals coloured by heat (grey where there is no ray_cast normal), the direction or
        the style otherwise."""
        if kind == "Markers":
            rgba = np.asarray(COLORS[kind], np.float32)[marks.category]
            heat = marks.category == HEAT
            rgba[heat] = ramp(self.heat_fraction(marks.value[heat], "gap"))
            return rgba
        if kind == "Normals" and normal_colors == "direction":
            return marks.colors(kind, by_direction=True)
        rgba = marks.colors(kind)
        if kind == "Normals" and normal_colors == "heat":
            known = ~np.isnan(marks.value)
            rgba[known] = ramp(self.heat_fraction(marks.value[known], "normal_angle"))
            rgba[~known] = COLORS[kind][NOT_COMPARED]
        return rgba

    def bake_styles(self, kind: str, marks, normal_colors: str = "heat") -> tuple[np.ndarray, list]:
        """Styles for a bake (one material each): (k,) the style of each mark, and the
        styles' (name, colour). The heat is kept in HEAT_STEPS steps of the ramp."""
        styles = list(STYLES[kind])
        index = marks.category.astype(np.int32)
        steps = [(f"heat {i + 1:02d}", c) for i, c in enumerate(heat_step_colors())]
        if kind == "Markers" or (kind == "Normals" and normal_colors == "heat"):
            measure = "gap" if kind == "Markers" else "normal_angle"
            heat = (index == HEAT) if kind == "Markers" else ~np.isnan(marks.value)
            step = np.floor(self.heat_fraction(marks.value, measure) * HEAT_STEPS)
            step = np.clip(np.nan_to_num(step), 0, HEAT_STEPS - 1).astype(np.int32)
            if kind == "Markers":
                styles = styles[:HEAT] + steps
                index = np.where(heat, HEAT + step, index)
            else:
                styles = steps + [styles[NOT_COMPARED]]
                index = np.where(heat, step, HEAT_STEPS)
        return index, styles

    def shown_legend(self, categories, normal_colors: str = "heat") -> dict:
        """The legend of the heat the categories show: the markers' gap, the normals'
        angle when they are coloured by it."""
        shows = {
            "gap": "heat" in categories,
            "normal_angle": "normals" in categories and normal_colors == "heat",
        }
        return {m: s for m, s in self.legend.items() if shows[m] and s is not None}

    def info(self, categories, normal_colors: str = "heat") -> dict:
        """What a report says of the overlays drawn or baked: categories and legend."""
        return {
            "categories": [c for c in CATEGORIES if c in categories],
            "normal_colors": normal_colors,
            "legend": self.legend,
        }


def parse_categories(text: str) -> tuple[str, ...]:
    """``--overlays``: a comma-separated list of categories, ``all`` or ``default``;
    ValueError naming an unknown one."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    if names == ["all"]:
        return CATEGORIES
    if names == ["default"]:
        return DEFAULT_CATEGORIES
    bad = [n for n in names if n not in CATEGORIES]
    if bad or not names:
        raise ValueError(
            f"unknown overlay categor{'ies' if len(bad) > 1 else 'y'} "
            f"{', '.join(map(repr, bad)) or repr(text)} (known: "
            f"{', '.join(CATEGORIES)}, or all, default)"
        )
    return tuple(c for c in CATEGORIES if c in names)


def _empty_lines() -> Lines:
    return Lines(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int8))


def objects_sphere(trace: Trace) -> tuple[np.ndarray, float]:
    """A sphere holding every object (their bounding spheres), or the unit sphere."""
    if not trace.shapes:
        return np.zeros(3), 1.0
    spheres = [s.bounding_sphere() for s in trace.shapes]
    c = np.array([s[0] for s in spheres])
    r = np.array([s[1] for s in spheres])
    centre = ((c - r[:, None]).min(axis=0) + (c + r[:, None]).max(axis=0)) / 2
    return centre, float(np.max(np.linalg.norm(c - centre, axis=1) + r))


def object_radii(trace: Trace) -> np.ndarray:
    """(m,) each object's bounding radius: the size its marks are drawn at."""
    return np.array([s.bounding_sphere()[1] for s in trace.shapes] or [1.0])


def ray_spacing(trace: Trace, points: np.ndarray, rays: np.ndarray) -> np.ndarray:
    """How far apart neighbouring rays of a camera grid run at the given points of rays
    ``rays``: the pixel pitch times the stride at that distance from the eye (inf for rays
    that are no grid)."""
    grid = trace.rays.grid
    if grid is None:
        return np.full(len(rays), np.inf)
    tr, _, _, tl = grid.corners
    pitch = float(np.linalg.norm(tr - tl)) / grid.width * grid.stride
    if grid.ortho:
        return np.full(len(rays), pitch)
    return pitch / grid.depth * np.linalg.norm(points - grid.eye, axis=1)


def _loop(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed polyline through (m, p, 3) points as m*p segments."""
    return points.reshape(-1, 3), np.roll(points, -1, axis=1).reshape(-1, 3)


def bounds_lines(trace: Trace) -> Lines:
    """Rectangles for parallel rays (at each object's depth), else bounding-sphere outlines."""
    shapes = trace.shapes
    if not shapes:
        return _empty_lines()
    candidate = trace.candidate_objects
    rays = trace.rays
    if rays.parallel:
        u, v, w = rays.basis
        corners = []
        for s in shapes:
            x0, x1, y0, y1 = rect(s, u, v, trace.bounds)
            depth = s.bounding_sphere()[0] @ w
            xy = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
            corners.append(xy[:, :1] * u + xy[:, 1:] * v + depth * w)
        start, end = _loop(np.array(corners))
        per = 4
    else:
        # The outline of each bounding sphere seen from the first ray's origin: the circle
        # where the view cone touches it, centre C - (r^2/D) along the view and radius
        # r sqrt(1 - r^2/D^2) at distance D.
        eye = rays.eye if rays.eye is not None else rays.origins[0]
        phi = np.linspace(0, 2 * np.pi, CIRCLE_SEGMENTS, endpoint=False)
        loops = []
        for s in shapes:
            c, r = s.bounding_sphere()
            view = c - eye
            dist = np.linalg.norm(view)
            view = view / dist if dist > 0 else np.array([0.0, 0, 1])
            if dist > r:
                centre, radius = c - (r * r / dist) * view, r * np.sqrt(1 - (r / dist) ** 2)
            else:  # the eye is inside: draw the great circle facing it
                centre, radius = c, r
            a = np.cross(view, [1.0, 0, 0] if abs(view[0]) < 0.9 else [0, 1.0, 0])
            a /= np.linalg.norm(a)
            b = np.cross(view, a)
            loops.append(centre + radius * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b))
        start, end = _loop(np.array(loops))
        per = CIRCLE_SEGMENTS
    category = np.repeat(np.where(candidate, 0, 1), per).astype(np.int8)
    radius = np.repeat(TUBE["Bounds"] * object_radii(trace), per)
    return Lines(start, end, category, radius)


def _across_objects(trace: Trace, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The stretch [t0, t1] of rays ``idx`` inside the objects' bounding sphere (a stretch
    as long as its radius about the closest approach for a ray that passes it by), from
    the ray's origin on and before its end."""
    centre, radius = objects_sphere(trace)
    o, d = trace.rays.origins[idx], trace.rays.directions[idx]
    mid = np.einsum("ij,ij->i", centre - o, d)
    miss2 = np.sum((o + mid[:, None] * d - centre) ** 2, axis=1)
    half = np.sqrt(np.maximum(radius * radius - miss2, (radius / 2) ** 2))
    t1 = np.minimum(mid + half, trace.rays.t_max_at(idx))
    t0 = np.maximum(mid - half, 0.0)
    return t0, np.maximum(t1, t0)


def ray_lines(trace: Trace) -> Lines:
    """Each ray that hits, to its nearest hit: a camera's (or a view's) from RAY_LEAD of its
    object's size before the hit, other rays from their own origin (a ray file's, an
    Empty's: a point the user chose); a miss (or a ray culled everywhere) across the
    objects' bounding sphere."""
    rays = trace.rays
    n = len(rays)
    hit = trace.nearest >= 0
    k = trace.nearest[hit]
    r = object_radii(trace)
    start_t, end_t = np.zeros(n), np.zeros(n)
    radius = np.full(n, TUBE["Rays"] * float(np.median(r)))
    end_t[hit] = trace.hit_t[k]
    if rays.grid is not None:  # not from the eye: the rays' converging tubes would fill it
        start_t[hit] = np.maximum(end_t[hit] - RAY_LEAD * r[trace.hit_obj[k]], 0.0)
    spacing = ray_spacing(trace, trace.hit_point[k], np.flatnonzero(hit))
    radius[hit] = np.minimum(TUBE["Rays"] * r[trace.hit_obj[k]], TUBE_SPACING * spacing)
    miss = np.flatnonzero(~hit)
    start_t[miss], end_t[miss] = _across_objects(trace, miss)
    o, d = rays.origins, rays.directions
    category = np.where(hit, 0, np.where(trace.candidates_per_ray > 0, 1, 2)).astype(np.int8)
    return Lines(
        o + start_t[:, None] * d, o + end_t[:, None] * d, category, radius, ray=np.arange(n)
    )


def normal_lines(trace: Trace, comparison: Comparison | None, length: float = 0.0) -> Lines:
    """The unit normal at every ray's nearest hit, NORMAL_SHARE of its object's size long
    (or ``length`` when one is given), styled by agreement with ray_cast's; the value is
    the angle between the two (NaN where ray_cast hit another object, or none)."""
    first = trace.nearest[trace.nearest >= 0]
    rays_hit = np.flatnonzero(trace.nearest >= 0)
    start = trace.hit_point[first]
    normal = trace.hit_normal[first]
    r = object_radii(trace)[trace.hit_obj[first]]
    size = np.full(len(first), float(length)) if length > 0 else NORMAL_SHARE * r
    category = np.full(len(first), NOT_COMPARED, np.int8)
    value = np.full(len(first), np.nan)
    if comparison is not None:
        # Compared only where Blender's ray_cast hit the same object as the nearest hit.
        same = comparison.other.obj[rays_hit] == trace.hit_obj[first]
        category[same] = 0
        category[same & (comparison.why[rays_hit] == NORMAL_OFF)] = 1
        category[same & comparison.flipped[rays_hit]] = 2
        value[same] = comparison.normal_error_deg[rays_hit][same]
    spacing = ray_spacing(trace, start, rays_hit)
    radius = np.minimum(TUBE["Normals"] / NORMAL_SHARE * size, TUBE_SPACING * spacing)
    return Lines(start, start + size[:, None] * normal, category, radius, value, rays_hit)


def disagreement_marks(trace: Trace, comparison: Comparison | None) -> tuple[Lines, Points]:
    """Each disagreeing ray, from RAY_LEAD of its first hit's object's size before the
    nearer of its two hits (the analytic one, ray_cast's) to the farther, and a marker on
    each hit; and a heat marker at every ray_cast hit on a modelled object, whose value is
    that hit's distance from the exact surface."""
    empty = Points(
        np.zeros((0, 3)), np.zeros(0, np.int8), np.zeros(0), np.zeros(0), np.zeros(0, int)
    )
    if comparison is None:
        return _empty_lines(), empty
    rays, r = trace.rays, object_radii(trace)
    median = float(np.median(r))
    bad = np.flatnonzero(~comparison.agree)
    o, d = rays.origins[bad], rays.directions[bad]
    k = trace.nearest[bad]
    ours = k >= 0
    t_a = np.where(ours, trace.hit_t[np.maximum(k, 0)], np.nan)
    other = comparison.other
    theirs = other.obj[bad] != NO_HIT
    t_b = np.where(theirs, np.linalg.norm(other.point[bad] - o, axis=1), np.nan)
    first = np.fmin(t_a, t_b)
    size = np.where(ours, r[trace.hit_obj[np.maximum(k, 0)]], median)
    lead = RAY_LEAD * size if rays.grid is not None else np.inf  # as ray_lines draws them
    start = o + np.maximum(first - lead, 0.0)[:, None] * d
    end = o + np.fmax(t_a, t_b)[:, None] * d
    lines = Lines(start, end, np.zeros(len(bad), np.int8), TUBE["Disagreements"] * size, ray=bad)
    at = [trace.hit_point[k[ours]], other.point[bad[theirs]]]
    category = [np.zeros(int(ours.sum()), np.int8), np.ones(int(theirs.sum()), np.int8)]
    radius = [MARKER["analytic hit"] * size[ours], MARKER["ray_cast hit"] * size[theirs]]
    # The heat: every ray_cast hit whose distance from its object's exact surface is known.
    known = np.flatnonzero(np.isfinite(comparison.surface_error) & (other.obj >= 0))
    spots = other.point[known]
    spacing = ray_spacing(trace, spots, known)
    at.append(spots)
    category.append(np.full(len(known), HEAT, np.int8))
    radius.append(np.minimum(MARKER["heat"] * r[other.obj[known]], MARKER_SPACING * spacing))
    value = [
        np.full(int(ours.sum()), np.nan),
        np.full(int(theirs.sum()), np.nan),
        comparison.surface_error[known],
    ]
    ray = [bad[ours], bad[theirs], known]
    points = Points(
        np.concatenate(at),
        np.concatenate(category),
        np.concatenate(radius),
        np.concatenate(value),
        np.concatenate(ray),
    )
    return lines, points


def build_overlay(
    trace: Trace,
    comparison: Comparison | None = None,
    normal_length: float | None = None,
    every: int = 1,
) -> Overlay:
    """Every mark of one analysis; ``normal_length`` > 0 draws every normal that long
    instead of at each object's own size. ``every`` > 1 thins a camera grid's marks to
    those of every ``every``-th ray across and down (each disagreement is kept)."""
    length = float(normal_length) if normal_length and normal_length > 0 else 0.0
    disagreements, markers = disagreement_marks(trace, comparison)
    overlay = Overlay(
        bounds_lines(trace),
        ray_lines(trace),
        normal_lines(trace, comparison, length),
        disagreements,
        markers,
        length,
        heat_legend(comparison),
    )
    if every > 1 and trace.rays.shape is not None:
        rows, cols = np.divmod(np.arange(len(trace.rays)), trace.rays.shape[1])
        keep = (rows % every == 0) & (cols % every == 0)
        keep = np.r_[keep, True]  # ray -1: no ray's (the bounds)
        for name in ("rays", "normals", "markers"):
            marks = getattr(overlay, name)
            mine = keep[marks.ray]
            if name == "markers":
                mine |= marks.category != HEAT
            setattr(overlay, name, marks.subset(mine))
    return overlay


def snapshot_every(stride: int) -> int:
    """How to thin a grid of this stride for a saved file or a snapshot: a mark every
    MARK_PIXELS pixels at most."""
    return max(1, -(-MARK_PIXELS // stride))


MARK_PIXELS = 8


def screen_scale(
    overlay: Overlay, categories, view: np.ndarray, projection: np.ndarray, width: int
) -> float:
    """How much to thicken the baked marks for a render of ``width`` pixels through these
    view and projection matrices so that the typical one is SCREEN_PIXELS wide, as the gpu
    drawing makes them (never thinner than baked: at least 1)."""
    at, radius = [], []
    for kind, marks in overlay.select(categories).items():
        at.append(marks.at if kind == "Markers" else (marks.start + marks.end) / 2)
        radius.append(marks.radius)
    if not at or not len(np.concatenate(at)):
        return 1.0
    at, radius = np.concatenate(at), np.concatenate(radius)
    w = (np.c_[at, np.ones(len(at))] @ (projection @ view).T)[:, 3]
    pixel = 2 * np.abs(w) / (abs(projection[0, 0]) * width)  # one pixel, in scene units there
    keep = (radius > 0) & np.isfinite(pixel) & (w > 0)
    if not keep.any():
        return 1.0
    return float(max(1.0, np.median(SCREEN_PIXELS * pixel[keep] / (2 * radius[keep]))))


SCREEN_PIXELS = 1.5  # the width a baked mark gets in a snapshot rendered from the bake

# A unit icosahedron: each marker is baked as one, at its radius.
_T = (1 + 5**0.5) / 2
ICOSAHEDRON = np.array(
    [
        (-1, _T, 0),
        (1, _T, 0),
        (-1, -_T, 0),
        (1, -_T, 0),
        (0, -1, _T),
        (0, 1, _T),
        (0, -1, -_T),
        (0, 1, -_T),
        (_T, 0, -1),
        (_T, 0, 1),
        (-_T, 0, -1),
        (-_T, 0, 1),
    ]
) / np.sqrt(1 + _T * _T)
ICOSAHEDRON_FACES = np.array(
    [
        (0, 11, 5),
        (0, 5, 1),
        (0, 1, 7),
        (0, 7, 10),
        (0, 10, 11),
        (1, 5, 9),
        (5, 11, 4),
        (11, 10, 2),
        (10, 7, 6),
        (7, 1, 8),
        (3, 9, 4),
        (3, 4, 2),
        (3, 2, 6),
        (3, 6, 8),
        (3, 8, 9),
        (4, 9, 5),
        (2, 4, 11),
        (6, 2, 10),
        (8, 6, 7),
        (9, 8, 1),
    ]
)


def marker_mesh(points: Points) -> tuple[np.ndarray, np.ndarray]:
    """Markers as small icosahedra: (12 k, 3) vertices and (20 k, 3) triangles."""
    k = len(points)
    verts = points.at[:, None, :] + points.radius[:, None, None] * ICOSAHEDRON[None]
    faces = ICOSAHEDRON_FACES[None] + 12 * np.arange(k)[:, None, None]
    return verts.reshape(-1, 3), faces.reshape(-1, 3)
