"""The heat legend, all of it: the ramp of the error heat, each measure's range over the
rays compared, its text, and its picture (a colour ramp per measure with its min, max and
units, in a small bitmap font of its own, numpy only), so that every snapshot has it,
whether the overlays were drawn by the gpu module or rendered from the bake."""

from __future__ import annotations

import numpy as np

from ..judge.compare import Comparison

# The error heat's colour ramp, low to high (linear RGB), and the steps a bake keeps.
RAMP = np.array(
    [(0.05, 0.15, 0.9), (0.0, 0.7, 0.9), (0.1, 0.85, 0.2), (0.95, 0.85, 0.05), (0.95, 0.1, 0.05)]
)
HEAT_STEPS = 12
UNITS = {"gap": "scene units", "normal_angle": "deg"}


def ramp(fraction: np.ndarray) -> np.ndarray:
    """(k, 4) RGBA of the heat ramp at fractions in [0, 1] (NaN: the ramp's low end)."""
    f = np.clip(np.nan_to_num(np.asarray(fraction, dtype=np.float64)), 0, 1) * (len(RAMP) - 1)
    i = np.minimum(f.astype(int), len(RAMP) - 2)
    w = (f - i)[:, None]
    rgb = RAMP[i] * (1 - w) + RAMP[i + 1] * w
    return np.c_[rgb, np.ones(len(rgb))]


def heat_step_colors() -> list[tuple]:
    """The colours of a bake's heat steps (the ramp at each step's middle)."""
    return [tuple(c) for c in ramp((np.arange(HEAT_STEPS) + 0.5) / HEAT_STEPS)]


def heat_legend(comparison: Comparison | None) -> dict:
    """The range of each heat measure over every ray compared (what the report's extremes
    are taken over): {"gap": {"min", "max", "units"}, "normal_angle": ...}, None without."""
    out = {}
    for measure, values in (
        ("gap", None if comparison is None else comparison.surface_error),
        ("normal_angle", None if comparison is None else comparison.normal_error_deg),
    ):
        finite = values[np.isfinite(values)] if values is not None else np.zeros(0)
        out[measure] = (
            {"min": float(finite.min()), "max": float(finite.max()), "units": UNITS[measure]}
            if len(finite)
            else None
        )
    return out


def legend_text(legend: dict) -> list[str]:
    """A line per heat measure, as the panel and the snapshot print it."""
    names = {"gap": "gap", "normal_angle": "normal angle"}
    return [
        f"{names[m]} {s['min']:.3g} - {s['max']:.3g} {s['units']}"
        for m, s in legend.items()
        if s is not None
    ]


# 5 x 7 glyphs of the characters the legend prints ("#" on).
GLYPHS = {
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("####.", "....#", "....#", ".###.", "....#", "....#", "####."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    "-": (".....", ".....", ".....", ".###.", ".....", ".....", "....."),
    "+": (".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."),
    " ": (".....",) * 7,
    "a": (".....", ".....", ".###.", "....#", ".####", "#...#", ".####"),
    "c": (".....", ".....", ".###.", "#....", "#....", "#...#", ".###."),
    "d": ("....#", "....#", ".##.#", "#..##", "#...#", "#...#", ".####"),
    "e": (".....", ".....", ".###.", "#...#", "#####", "#....", ".###."),
    "g": (".....", ".####", "#...#", "#...#", ".####", "....#", ".###."),
    "i": ("..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###."),
    "l": (".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "m": (".....", ".....", "##.#.", "#.#.#", "#.#.#", "#...#", "#...#"),
    "n": (".....", ".....", "#.##.", "##..#", "#...#", "#...#", "#...#"),
    "o": (".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###."),
    "p": (".....", ".....", "####.", "#...#", "####.", "#....", "#...."),
    "r": (".....", ".....", "#.##.", "##..#", "#....", "#....", "#...."),
    "s": (".....", ".....", ".####", "#....", ".###.", "....#", "####."),
    "t": (".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##."),
    "u": (".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#"),
}
BITMAPS = {c: np.array([[ch == "#" for ch in row] for row in rows]) for c, rows in GLYPHS.items()}
GLYPH_W, GLYPH_H = 5, 7
BAR_W, BAR_H = 96, 6  # the ramp, in font pixels
PAD = 2


def _text(picture: np.ndarray, text: str, x: int, y: int, scale: int, color) -> None:
    """Write ``text`` with its top left corner at (x, y) (row 0 at the top), clipped."""
    h, w = picture.shape[:2]
    for i, ch in enumerate(text):
        glyph = BITMAPS.get(ch, BITMAPS[" "])
        big = np.kron(glyph, np.ones((scale, scale), bool))
        gx = x + i * (GLYPH_W + 1) * scale
        rows, cols = np.nonzero(big)
        rows, cols = rows + y, cols + gx
        keep = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        picture[rows[keep], cols[keep], :3] = color


def draw_legend(picture: np.ndarray, legend: dict) -> dict | None:
    """Draw each heat measure's ramp, with its text (measure, min - max, units) above it,
    at the picture's bottom left (``picture``: (h, w, 4) float RGBA, row 0 at the top,
    changed in place). Returns where each ramp went ({measure: [row, col0, col1]}), or
    None when there is nothing to show."""
    shown = [(m, s) for m, s in legend.items() if s is not None]
    if not shown:
        return None
    h, w = picture.shape[:2]
    scale = max(1, h // 300)
    line = (GLYPH_H + PAD) * scale
    block = line + (BAR_H + 2 * PAD) * scale
    texts = legend_text(dict(shown))
    width = max(len(t) for t in texts) * (GLYPH_W + 1) * scale
    width = min(max(width, BAR_W * scale) + 2 * PAD * scale, w)
    top = max(0, h - block * len(shown) - PAD * scale)
    picture[top:, :width, :3] *= 0.35  # a darker backdrop, so the text reads on any scene
    where = {}
    for k, ((measure, _), text) in enumerate(zip(shown, texts, strict=True)):
        y = top + k * block + PAD * scale
        _text(picture, text, PAD * scale, y, scale, (1.0, 1.0, 1.0))
        bar_y = y + line
        c0, c1 = PAD * scale, min(w, PAD * scale + BAR_W * scale)
        colours = ramp(np.linspace(0, 1, c1 - c0))[:, :3]
        picture[bar_y : bar_y + BAR_H * scale, c0:c1, :3] = colours[None]
        where[measure] = [bar_y + BAR_H * scale // 2, c0, c1]
    return where
