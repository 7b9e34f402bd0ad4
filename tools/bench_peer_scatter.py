"""make bench-peer, the scatter table: the analytic pass beside Mitsuba 3 on frames of many
spheres, the scatter issue's peer table measured.

N spheres (N = 10^3, 10^4, 10^5; tools/bench_scenes.primitives, covering a Full-HD frame
about 1.5 times) under the bench's orthographic camera (the issue's table) and its
perspective one: the analytic pass (``trace`` on
``grid_rays``, the rays made in the pass, best of REPEATS after a first run) and
Mitsuba 3's ``scene.ray_intersect`` on the same rays in float32 (separate ``sphere``
shapes, tools/bench_mitsuba.py in .venv-bench, best of REPEATS after its first call; its
scene build timed apart). Where the two hit different spheres or one misses, a sample of
those rays (SAMPLE) is judged by the 60-digit reference of tests/helpers/reference.py,
against the spheres the ray's line comes near.

Writes docs/bench/peer_scatter.json and docs/SCATTER_PEER.md; nothing unless every
measurement ran (without Mitsuba it exits non-zero with one line).

    python tools/bench_peer_scatter.py [--out docs] [--sizes 1000,10000,100000]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "tools")]

from bench_peer import (  # noqa: E402
    VARIANT,
    PeerError,
    check,
    machine,
    mitsuba_scene,
    peer,
    per_ray,
    timed,
)
from bench_peer_report import g  # noqa: E402
from bench_scenes import camera, primitives  # noqa: E402
from helpers.reference import hit  # noqa: E402

from addon.analytic.rays import grid_rays  # noqa: E402
from addon.analytic.tracer import trace  # noqa: E402

REPEATS = 2  # the issue's: best of two (ours) and of three (Mitsuba) after the first
PEER_REPEATS = 3
SAMPLE = 200  # disagreeing rays judged by the reference, per size
SIZES = (1_000, 10_000, 100_000)


def nearest_by_reference(centres, radii, shapes, o, d) -> int:
    """The 60-digit nearest sphere of the ray (o, d), -1 for none: every sphere whose
    bounding ball the line comes within a margin of, by the reference's own hit."""
    du = d / np.linalg.norm(d)
    f = centres - o
    miss = np.linalg.norm(f - (f @ du)[:, None] * du, axis=1)
    best, best_t = -1, None
    for j in np.flatnonzero(miss <= radii * (1 + 1e-6) + 1e-9).tolist():
        h = hit(shapes[j], o, d)
        if h is not None and (best_t is None or h[0] < best_t):
            best, best_t = j, h[0]
    return best


def size_row(count: int, width: int, height: int, ortho: bool, rng) -> dict:
    shapes = primitives(count, cover=1.5, kinds=("sphere",))
    grid = camera(width, height, ortho)
    rays = grid_rays(grid)
    rays32 = np.concatenate([rays.origins, rays.directions], axis=1).astype(np.float32)
    ours = timed(lambda: trace(grid_rays(grid), shapes, complete=False), REPEATS)
    mine = per_ray(trace(rays, shapes, complete=False))
    with tempfile.TemporaryDirectory() as home:
        stats, theirs = peer(rays32, mitsuba_scene(shapes), PEER_REPEATS, Path(home))
    a_obj, m_obj = mine[0], theirs["owner"]
    differ = np.flatnonzero(a_obj != m_obj)
    sample = np.sort(rng.choice(differ, min(SAMPLE, len(differ)), replace=False))
    centres = np.array([s.center for s in shapes])
    radii = np.array([s.radius for s in shapes])
    sides = {"analytic": 0, "mitsuba": 0, "neither": 0}
    for i in sample.tolist():
        ref = nearest_by_reference(centres, radii, shapes, rays.origins[i], rays.directions[i])
        side = "analytic" if ref == a_obj[i] else "mitsuba" if ref == m_obj[i] else "neither"
        sides[side] += 1
    return {
        "spheres": count,
        "view": "orthographic" if ortho else "perspective",
        "rays": len(rays),
        "analytic": ours,
        "mitsuba": {k: stats[k] for k in ("first_s", "steady_best_s", "scene_build_s")},
        "peer": {k: stats.get(k) for k in ("mitsuba", "drjit", "llvm", "embree", "threads")},
        "hits": {"analytic": int((a_obj >= 0).sum()), "mitsuba": int((m_obj >= 0).sum())},
        "disagree": len(differ),
        "judged": len(sample),
        "sided_with": sides,
    }


def markdown(results: dict) -> str:
    m = results["machine"]
    lines = [
        "# Scatters beside Mitsuba 3",
        "",
        f"Written by `make bench-peer` (tools/bench_peer_scatter.py) on {m['date']}: "
        f"{m['cpu']}, {m['cores']} cores, {m['memory_gb']} GB; Python {m['python']}, numpy "
        f"{m['numpy']}; Mitsuba {m['mitsuba']} (variant `{VARIANT}`), Dr.Jit {m['drjit']}, "
        f"Embree {'on' if m['embree'] else 'off'}, {m['threads']} threads, in `.venv-bench`. "
        "Every figure comes from this run (docs/bench/peer_scatter.json).",
        "",
        "N spheres covering a Full-HD frame about 1.5 times, under the bench's orthographic "
        "camera (the scatter issue's table) and its perspective one "
        "(tools/bench_scenes.py), the same 2,073,600 rays to both. The analytic pass: "
        f"`trace` on `grid_rays` (the rays made in it), best of {REPEATS} after a first run, "
        "in double precision. Mitsuba: `scene.ray_intersect` on all rays at once, separate "
        f"`sphere` shapes, float32, best of {PEER_REPEATS} after its first call; its scene "
        "build apart. Where the two hit different spheres or one misses, a sample of "
        f"{SAMPLE} such rays is judged by the 60-digit reference (tests/helpers/reference.py).",
        "",
        "| view | spheres | analytic pass, best, s | Mitsuba frame, best, s "
        "| Mitsuba scene build, s | Mitsuba / analytic | rays that differ "
        "| of those judged, the reference sides with analytic / Mitsuba / neither |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in results["rows"]:
        ours, theirs = row["analytic"]["best_s"], row["mitsuba"]["steady_best_s"]
        s = row["sided_with"]
        lines.append(
            f"| {row['view']} | {row['spheres']:,} | {g(ours)} | {g(theirs)} | "
            f"{g(row['mitsuba']['scene_build_s'])} | {theirs / ours:.1f}× | "
            f"{row['disagree']:,} | {s['analytic']} / {s['mitsuba']} / {s['neither']} "
            f"(of {row['judged']}) |"
        )
    lines += [
        "",
        "The scatter issue's goal is a pass at least ten times faster than Mitsuba's frame "
        "at 10^5 spheres; the column Mitsuba / analytic says how far it is.",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "docs"))
    parser.add_argument("--sizes", default=",".join(str(n) for n in SIZES))
    args = parser.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    rng = np.random.default_rng(5)
    rows = []
    try:
        check()
        for ortho in (True, False):
            for count in sizes:
                start = time.perf_counter()
                rows.append(size_row(count, 1920, 1080, ortho, rng))
                print(
                    f"bench-peer: {count:,} spheres, {rows[-1]['view']}, done in "
                    f"{time.perf_counter() - start:.0f} s",
                    file=sys.stderr,
                )
    except PeerError as exc:
        sys.exit(f"bench-peer: Mitsuba 3 could not run, nothing written: {exc}")
    results = {"machine": machine() | rows[0]["peer"], "rows": rows}
    out = Path(args.out)
    (out / "bench").mkdir(parents=True, exist_ok=True)
    (out / "bench" / "peer_scatter.json").write_text(json.dumps(results, indent=1))
    (out / "SCATTER_PEER.md").write_text(markdown(results))
    print(f"bench-peer: wrote {out / 'SCATTER_PEER.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
