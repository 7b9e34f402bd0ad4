"""The seed exercise end to end: a Blender scene, read back, cast, printed beside ray_cast."""

from __future__ import annotations

from pathlib import Path

import bpy
import numpy as np
from mathutils import Vector

from ..analytic import cull
from ..analytic.kinds import BOUNDS_MODES, rect
from ..analytic.seed import seed_rays, seed_shapes
from ..judge.answer import NO_HIT
from ..judge.compare import STATUS
from ..judge.verdict import judge
from ..outputs.overlays import build_overlay
from ..outputs.report import build_report, write_json
from .analyse import Analysis, analyse_scene
from .bake import bake
from .build import add_object
from .files import quiet, save_copy
from .snapshot import snapshot

# The seed's exercise is about culling: its rays, misses and bounds are shown too.
DEMO_OVERLAYS = ("hits", "misses", "culled", "normals", "bounds")

SEGMENTS = 64  # the demo meshes' resolution: sagitta r (1 - cos(pi / 64)) ~ 1.2e-3 r
SNAPSHOT_SIZE = (960, 540)
# A camera looking at the seed scene from below and aside, so that rays along +z and
# the rectangles in planes of constant z are seen in depth.
SNAPSHOT_EYE, SNAPSHOT_TARGET = (-40.0, -55.0, -5.0), (34.0, 52.0, 28.0)


def build_seed_scene(segments: int = SEGMENTS, cylinder2_capped: bool = False) -> None:
    """A new, empty file holding the seed's five objects as Blender meshes, and a camera."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    for shape in seed_shapes(cylinder2_capped):
        add_object(shape, segments=segments)
    data = bpy.data.cameras.new("Snapshot Camera")
    data.lens = 40
    cam = bpy.data.objects.new("Snapshot Camera", data)
    bpy.context.scene.collection.objects.link(cam)
    cam.location = SNAPSHOT_EYE
    look = Vector(SNAPSHOT_TARGET) - Vector(SNAPSHOT_EYE)
    cam.rotation_euler = look.to_track_quat("-Z", "Y").to_euler()
    bpy.context.scene.camera = cam
    world = bpy.data.worlds.new("Demo World")
    world.color = (0.12, 0.12, 0.13)
    bpy.context.scene.world = world
    r = bpy.context.scene.render
    r.resolution_x, r.resolution_y = SNAPSHOT_SIZE


def _num(x: float) -> str:
    """Six significant digits, as the tables are read; the report keeps every digit."""
    text = f"{x:.6g}"
    return "0" if text == "-0" else text


def _vec(v) -> str:
    return "(" + ", ".join(_num(c) for c in v) + ")"


def _value(val) -> str:
    """A parameter: a flag, a number, a vector or a list of vectors."""
    if isinstance(val, bool):
        return "yes" if val else "no"
    depth = np.ndim(val)
    if depth == 0:
        return _num(val)
    return _vec(val) if depth == 1 else "[" + ", ".join(_vec(e) for e in val) + "]"


def format_tables(analysis: Analysis) -> str:
    """The seed's tables, from the analysis of the scene Blender holds."""
    tr, cmp = analysis.trace, analysis.comparison
    rays = tr.rays
    u, v, _ = rays.basis
    pix = rays.pixels()
    lines = [f"Seed scene read back from Blender {analysis.blender}:"]
    for obj in analysis.objects:
        s = obj.shape
        if s is None:
            lines.append(f"  {obj.name:<11} unsupported: {obj.reason}")
            continue
        params = ", ".join(f"{k}={_value(val)}" for k, val in s.params().items())
        lines.append(f"  {obj.name:<11} {s.kind:<8} {params}")
    lines += ["", "Bounding rectangles in the image (xy) plane: [x_min, x_max, y_min, y_max]"]
    lines.append(f"  {'object':<11} {'seed':<28} tight")
    for s in tr.shapes:
        cells = ["[" + ", ".join(_num(c) for c in rect(s, u, v, b)) + "]" for b in BOUNDS_MODES]
        lines.append(f"  {s.name:<11} {cells[0]:<28} {cells[1]}")
    lines += ["", "Cull decisions (rays along +z):"]
    header = "".join(
        f"  ray {i + 1} at ({_num(x)}, {_num(y)})".ljust(44) for i, (x, y) in enumerate(pix.T)
    )
    lines.append(f"  {'object':<11}{header}")
    for j, s in enumerate(tr.shapes):
        cells = []
        for i in range(len(rays)):
            code = int(tr.cull_codes[i, j])
            cells.append(
                (
                    "  could hit" if code == cull.CANDIDATE else f"  culled: {cull.REASONS[code]}"
                ).ljust(44)
            )
        lines.append(f"  {s.name:<11}{''.join(cells)}")
    lines += [
        "",
        "Bounding spheres (Q4, the test for rays of many directions, as a perspective",
        "camera casts): |C - S - mu d|, mu = (C - S).d, against the radius r",
    ]
    lines.append(
        f"  {'object':<11} {'centre':<22} {'r':<9}"
        + "".join(f"ray {i + 1}".ljust(30) for i in range(len(rays)))
    )
    o, d = rays.origins.T, rays.directions.T
    for s in tr.shapes:
        centre, radius = s.bounding_sphere()
        _, perp = cull.closest_approach(centre[:, None] - o, d)
        codes = cull.sphere_test(centre[:, None] - o, d, radius * radius, (len(rays),))
        cells = [
            f"{_num(np.sqrt(perp[:, i] @ perp[:, i]))} "
            + ("could hit" if codes[i] == cull.CANDIDATE else "culled")
            for i in range(len(rays))
        ]
        lines.append(
            f"  {s.name:<11} {_vec(centre):<22} {_num(radius):<9}"
            + "".join(c.ljust(30) for c in cells)
        )
    lines += ["", "Hits, nearest first (analytic)                          Blender ray_cast"]
    for i in range(len(rays)):
        hits = tr.hits_of(i)
        left = [
            f"{tr.shapes[tr.hit_obj[k]].name:<11} t={_num(tr.hit_t[k]):<10} "
            f"normal={_vec(tr.hit_normal[k])}"
            for k in range(hits.start, hits.stop)
        ] or ["no hit"]
        right = "not compared"
        if cmp is not None:
            if cmp.other.obj[i] == NO_HIT:
                right = "no hit"
            else:
                t_b = np.linalg.norm(cmp.other.point[i] - rays.origins[i])
                right = f"{cmp.other.name[i]} t={_num(t_b)} normal={_vec(cmp.other.normal[i])}"
            right += f"  [{STATUS[int(cmp.status[i])]}]"
        lines.append(f"  ray {i + 1}: {left[0]:<54} {right}")
        lines += [f"         {x}" for x in left[1:]]
    return "\n".join(lines)


def run_demo(out: str | Path = "out", segments: int = SEGMENTS) -> tuple[Analysis, dict]:
    """Build, analyse, print and save the seed exercise. Returns the analysis and report."""
    out = Path(out)
    build_seed_scene(segments)
    analysis = analyse_scene(bpy.context.scene, seed_rays(), "tight")
    report = build_report(
        judge(analysis.objects, analysis.trace, analysis.comparison),
        analysis.blender,
        analysis.timings,
        source={"scene": "seed exercise (built by demo)", "rays": "seed rays along +z"},
        compare=analysis.compare,
    )
    overlay = build_overlay(analysis.trace, analysis.comparison, normal_length=6.0)
    shot = snapshot(
        bpy.context.scene,
        overlay,
        out / "snapshot.png",
        line_width=3.0,
        categories=DEMO_OVERLAYS,
        normal_colors="agreement",
    )
    report["snapshot"] = shot
    print(format_tables(analysis))
    if shot["overlays"] != "gpu":
        print(f"snapshot: overlays {shot['overlays']}")
    write_json(out / "report.json", report)
    # seed.blend opens with the overlays, thick enough to see across the seed's 60 units
    bake(bpy.context.scene, overlay, DEMO_OVERLAYS, "agreement", scale=4.0)
    save_copy(out / "seed.blend")
    return analysis, report
