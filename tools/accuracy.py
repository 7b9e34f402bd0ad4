"""make accuracy: docs/ACCURACY.md, every figure measured by this run.

Part 1: the numerical extremes of tests/extremes.py against the 60-digit reference.
Part 2: through Blender, far from the origin: the analytic answer from Blender's
single-precision data against Blender's own ray_cast, both against the reference.
Part 3: the frame pass's kernels against the reference, on sampled pixels of frames.
"""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "tools")]

import bpy  # noqa: E402
from bench_scenes import ALL_KINDS, camera, primitives  # noqa: E402
from helpers.extremes import cases  # noqa: E402
from helpers.reference import errors, errors_at, hit  # noqa: E402

from addon.analytic.rays import grid_rays, make_rays  # noqa: E402
from addon.analytic.tracer import trace  # noqa: E402
from addon.blender.analyse import analyse_scene  # noqa: E402
from addon.blender.files import quiet  # noqa: E402


def extremes_table() -> list[str]:
    rows = [
        "| case | rays | hits | distance error | point error | normal error, rad | unit | goal |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for case in cases():
        rays = make_rays(case.origins, case.directions)
        result = trace(rays, [case.shape], complete=True)
        e = errors(result, case.shape, rays.origins, rays.given)
        goal = "≤ 1e-12" if case.conditioned else "measured (ill conditioned)"
        ok = (
            e["mismatch"] == 0
            and e["finite"]
            and (not case.conditioned or max(e["distance"], e["point"]) <= 1e-12)
        )
        rows.append(
            f"| {case.name} | {len(rays)} | {e['hits']} | {e['distance']:.2g} | "
            f"{e['point']:.2g} | {e['normal']:.2g} | {e['unit']:.1g} | {goal}: "
            f"{'met' if ok else '**not met**'} |"
        )
    return rows


def far_from_origin() -> list[str]:
    rows = [
        "| offset | analytic: largest distance error | Blender ray_cast: largest distance "
        "error | relative to the offset: analytic, ray_cast |",
        "| --- | --- | --- | --- |",
    ]
    rng = np.random.default_rng(5)
    for e in range(0, 8):
        s = 10.0**e
        with quiet():
            bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.mesh.primitive_cube_add(
            size=2, location=(s, 0.7 * s, 0.3 * s), rotation=(0.3, 0.2, 0.1)
        )
        bpy.context.view_layer.update()
        loc = np.array(bpy.context.object.matrix_world)[:3, 3]  # as Blender stores it
        n = 200
        o = loc + np.c_[rng.uniform(-0.5, 0.5, (n, 2)), np.full(n, -5.0)]
        rays = make_rays(o, np.tile([0.0, 0.0, 1.0], (n, 1)))
        result = analyse_scene(bpy.context.scene, rays)
        box = result.objects[0].shape  # the cube, exact with respect to its stored data
        err_a, err_b = 0.0, 0.0
        for i in range(n):
            ref = hit(box, o[i], rays.given[i])
            if ref is None:
                continue
            t_ref = float(ref[0])
            k = result.trace.nearest[i]
            err_a = max(err_a, abs(result.trace.hit_t[k] - t_ref) if k >= 0 else np.inf)
            p = result.comparison.other.point[i]
            t_b = float(np.linalg.norm(p - o[i])) if np.all(np.isfinite(p)) else np.inf
            err_b = max(err_b, abs(t_b - t_ref))
        rows.append(f"| 1e{e} | {err_a:.2g} | {err_b:.2g} | {err_a / s:.1g}, {err_b / s:.1g} |")
    return rows


def frame_pass() -> list[str]:
    """The frame pass's kernels (column and row parts, each kind's frame_kernel) against
    the reference, on sampled pixels of a 160 x 90 frame, near and far from the origin:
    one primitive of every kind in view."""
    rows = [
        "| camera | offset | object | pixels checked | hits | distance error | point error | "
        "normal error, rad | hit by one only |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    rng = np.random.default_rng(11)
    for ortho in (True, False):
        for offset in (0.0, 1e7):
            shift = np.array([1.0, -0.6, 0.3]) * offset
            grid = camera(160, 90, ortho)
            grid.matrix[:3, 3] += shift
            rays = grid_rays(grid)
            for shape in primitives(8, cover=2.0, seed=3, kinds=ALL_KINDS):
                shape = moved(shape, shift)
                result = trace(rays, [shape], complete=False)
                hits = np.flatnonzero(result.nearest >= 0)
                misses = np.flatnonzero(result.nearest < 0)
                idx = np.r_[
                    rng.choice(hits, min(200, len(hits)), replace=False),
                    rng.choice(misses, min(40, len(misses)), replace=False),
                ]
                e = errors_at(result, shape, rays, idx)
                rows.append(
                    f"| {'orthographic' if ortho else 'perspective'} | {offset:.3g} | "
                    f"{shape.kind} | {len(idx)} | {e['hits']} | {e['distance']:.2g} | "
                    f"{e['point']:.2g} | {e['normal']:.2g} | {e['mismatch']} |"
                )
    return rows


def moved(shape, shift: np.ndarray):
    """The same primitive translated by ``shift``: its parameters' points moved."""
    from addon.analytic.kinds import READERS, Fields

    params = dict(shape.params())
    for key in ("center", "c1", "c2", "apex"):
        if key in params:
            params[key] = (np.asarray(params[key]) + shift).tolist()
    return READERS[shape.kind].read(shape.name, Fields(params))


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "ACCURACY.md"
    lines = [
        "# Accuracy",
        "",
        f"Written by `make accuracy` (tools/accuracy.py) on "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: Python "
        f"{platform.python_version()}, numpy {np.__version__}, bpy {bpy.app.version_string}. "
        "The reference is a 60-digit mpmath evaluation of the textbook formulas "
        "(tests/helpers/reference.py); the same cases run as tests in tests/test_accuracy.py.",
        "",
        "## The extremes",
        "",
        "Errors are the largest over the rays: distance and point relative to the problem's "
        "scale (the largest of the ray origin's coordinates, the object's reach and the "
        "distance), the normal's angle to the reference normal, and how far the normal's "
        "length is from 1. Every case also checks that no output is NaN or infinite and that "
        "exactly the rays the reference hits are hit (the seed's rule: on an edge, in a face "
        "plane or tangent is no hit).",
        "",
        *extremes_table(),
        "",
        "The normal at a hit is the unit vector from the centre (or the axis) to the point, "
        "so its error is the point's absolute error over the radius: far from the origin, "
        "where a double's spacing is 1.5e-8 at 1e8, a unit sphere's normal is good to about "
        "1e-8 rad when it is worked from the point (as a tracer's is; a small object far out: "
        "a sphere of 1e-6 at 2.3e3, 4.6e-8 rad).",
        "",
        "Near tangency the problem itself is ill conditioned: a ray whose closest approach is "
        "r(1 − δ) meets the sphere at a chord of half-length r√(2δ), so a relative error ε in "
        "the data moves the hit by about r√ε. The closest-approach form keeps the error at that "
        "floor instead of the b² − 4ac form's r√(ε·(|o|/r)²).",
        "",
        "## Far from the origin, through Blender",
        "",
        "A cube (rotated, size 2) placed at (s, 0.7 s, 0.3 s) and 200 rays cast at it from 5 "
        "units away. The reference intersects the cube exactly as Blender stores it (single "
        "precision vertices and matrix), so the analytic answer differs from it by double-"
        "precision rounding only, while Blender's own ray_cast computes in single precision "
        "and loses accuracy in proportion to the coordinates' size.",
        "",
        *far_from_origin(),
        "",
        "## The frame pass",
        "",
        "A whole camera frame goes through the fast path, whose kernels use the frame's "
        "structure (a column part plus a row part) instead of each ray on its own. Here a "
        "sphere, a capped cylinder and a box, each alone in a 160 × 90 frame, 200 of its hit "
        "pixels and 40 others checked against the reference, near the origin and 1e7 from "
        "it (camera and objects moved together); errors relative to the problem's scale as "
        "above. (tests/test_fast_path.py holds every pixel of such frames to within 1e-12 of "
        "the simple path.)",
        "",
        *frame_pass(),
        "",
    ]
    out.write_text("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
