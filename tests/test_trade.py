"""The mesh-resolution trade: each kind's formula for its mesh's deviation at a resolution,
checked against meshes built at that resolution and read back by the recogniser: the
resolution suggested for a target meets it, the next coarser one does not. And the same
through Blender: its own Add > Mesh primitives, the report's `trade`, the panel's lines."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from helpers.scenes import add_mesh_scene

from addon.analytic.kinds import Cone, Cylinder, Disc, Ellipsoid, EllipticCylinder, Sphere
from addon.analytic.recognise import (
    RECOGNISERS,
    mesh_of,
    resolution_for,
    resolution_now,
    triangles_now,
)
from addon.analytic.recognise.meshes import recognise_mesh
from addon.analytic.recognise.resolution import NoResolution, meets
from addon.blender.analyse import analyse_scene
from addon.blender.recognise import recognise_scene
from addon.judge.trade import panel_lines
from addon.judge.verdict import judge
from addon.outputs.report import build_report

SHEAR = np.array([[1.1, 0.3, 0.0], [0.0, 0.7, 0.2], [0.2, 0.0, 1.6]])
# A primitive of each kind with a resolution, built by its own mesh builder (Blender's
# layout of vertices), and the resolution to aim the targets at.
CASES = {
    "uv sphere": (Sphere("s", (0.3, -0.2, 0.1), 1.7), {}, 24),
    "ellipsoid": (Ellipsoid("e", (1.0, 2.0, -1.0), SHEAR), {}, 20),
    "cylinder": (Cylinder("c", (0, 0, -1), (0.4, 0.3, 1.5), 0.8), {"fill": "NGON"}, 30),
    "open tube": (Cylinder("t", (0, 0, 0), (0, 0, 3), 1.2, False), {}, 17),
    "elliptic cylinder": (EllipticCylinder("ec", (0, 0, 0), SHEAR), {"fill": "TRIFAN"}, 26),
    "cone": (Cone.right("k", (0, 0, 0), (0.2, 0.1, 2), 1.0, 0.0), {}, 28),
    "truncated cone": (
        Cone.right("tk", (0, 0, 0), (0, 0, 1.5), 1.3, 0.4),
        {"fill": "TRIFAN"},
        19,
    ),
    "elliptic cone": (Cone("ek", (0, 0, 0), SHEAR, 0.3, True), {}, 22),
    "disc": (Disc.spanned("d", (0, 0, 1), (1.5, 0, 0.2), (0, 0.6, 0.3)), {}, 25),
}


def level_of(res) -> int:
    return res.params.get("segments") or res.params.get("vertices")


def read(shape, level: int, fill: str | None):
    """The shape's mesh at ``level`` (a UV sphere's rings half its segments), read back."""
    rings = level // 2 if shape.kind in ("sphere", "ellipsoid") else None
    arrays = mesh_of(shape, level, rings, fill)
    m = arrays.matrix
    verts = arrays.verts @ m[:3, :3].T + m[:3, 3]
    tris = [(f[0], f[i], f[i + 1]) for f in arrays.faces for i in range(1, len(f) - 1)]
    found = recognise_mesh(verts, np.array(tris), np.eye(4))
    assert found.shape is not None, found.reason
    return found, len(tris)


@pytest.mark.parametrize("case", CASES)
def test_the_suggested_mesh_meets_the_target_and_the_next_coarser_does_not(case):
    shape, opts, aim = CASES[case]
    fill = opts.get("fill")
    found, _ = read(shape, 12, fill)  # read once, as the add-on reads a scene's object
    fitted, detail = found.shape, found.detail
    recogniser = RECOGNISERS[type(fitted)]
    levels = recogniser.resolution_levels(fitted, detail)
    step = levels.step
    at = lambda n: recogniser.resolution_at(fitted, n, detail)  # noqa: E731
    for measure in ("gap", "normal_deg"):
        if getattr(at(aim - step), measure) == 0:  # a disc's normals are exact at any
            assert resolution_for(fitted, None, 1e-3, detail).params["vertices"] == 3
            continue
        target = float(np.sqrt(getattr(at(aim), measure) * getattr(at(aim - step), measure)))
        args = (target, None) if measure == "gap" else (None, target)
        res = resolution_for(fitted, *args, detail)
        assert level_of(res) == aim and meets(res, *args)
        if fitted.kind in ("sphere", "ellipsoid"):
            assert res.params == {"segments": aim, "rings": aim // 2}
        # Built at that resolution and at the next coarser, and read back.
        mine, triangles = read(shape, aim, fill)
        coarser, _ = read(shape, aim - step, fill)
        key = "surface" if measure == "gap" else "normal_deg"
        assert getattr(mine.deviation, key) <= target < getattr(coarser.deviation, key), measure
        assert res.triangles == triangles
    # Both targets: the finer of the two resolutions.
    g, a = at(aim).gap * 1.001, at(aim // 2 + 2).normal_deg * 1.001 or None
    both = resolution_for(fitted, g, a, detail)
    only = [level_of(resolution_for(fitted, *t, detail)) for t in ((g, None), (None, a))]
    assert level_of(both) == max(only)


def test_the_formula_gives_each_recognised_mesh_its_measured_deviation(empty_scene, rng):
    """The formula at the resolution a mesh was read with is that mesh's deviation, for
    every Add > Mesh primitive under a random non-uniform scale and rotation."""
    add_mesh_scene(rng)
    layer = bpy.context.view_layer
    for obj in recognise_scene(empty_scene, layer.depsgraph, layer):
        assert obj.shape is not None, obj.reason
        now = resolution_now(obj.shape, obj.detail)
        # The triangles the report gives: those Blender's mesh has (flat kinds: none given).
        mesh = bpy.data.objects[obj.name].data
        blender = sum(len(p.vertices) - 2 for p in mesh.polygons) if now is not None else None
        assert triangles_now(obj.shape, obj.detail) == blender, obj.name
        if now is None:  # flat faces: exact at any resolution, nothing to choose
            assert obj.kind in ("box", "plane") and obj.deviation.surface == 0
            with pytest.raises(NoResolution, match="exact surface"):
                resolution_for(obj.shape, 0.01, None, obj.detail)
            continue
        d = obj.deviation
        if obj.kind == "ellipsoid" and obj.detail["mesh"] == "ico_sphere":  # a bound
            assert now.gap >= d.surface and now.normal_deg >= d.normal_deg
            continue
        assert now.gap == pytest.approx(d.surface, rel=0.01), obj.name
        assert now.normal_deg == pytest.approx(d.normal_deg, rel=0.03, abs=1e-9), obj.name


def icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Blender's own ico sphere (bmesh create_icosphere), unit radius, as triangles."""
    import bmesh  # importable once bpy is

    bm = bmesh.new()
    try:
        bmesh.ops.create_icosphere(bm, subdivisions=subdivisions, radius=1.0)
        verts = np.array([v.co[:] for v in bm.verts])
        tris = np.array([[v.index for v in f.verts] for f in bm.faces])
    finally:
        bm.free()
    return verts, tris


def test_ico_spheres_take_subdivisions():
    shape = Sphere("s", (0, 0, 0), 2.0)
    detail = {"mesh": "ico_sphere", "subdivisions": 2}
    for aim in (3, 5):
        for i, measure in enumerate(("surface", "normal_deg")):
            devs = []
            for k in (aim - 1, aim):
                verts, tris = icosphere(k)
                found = recognise_mesh(verts * 2.0, tris, np.eye(4))
                assert found.detail["mesh"] == "ico_sphere"
                devs.append(getattr(found.deviation, measure))
            target = float(np.sqrt(devs[0] * devs[1]))
            res = resolution_for(shape, *((target, None) if i == 0 else (None, target)), detail)
            assert res.params == {"subdivisions": aim}
            assert res.triangles == 20 * 4 ** (aim - 1) == len(icosphere(aim)[1])
            assert devs[1] <= target < devs[0]


ADD = {
    "Sphere": lambda n, **kw: bpy.ops.mesh.primitive_uv_sphere_add(
        segments=n, ring_count=n // 2, **kw
    ),
    "Cylinder": lambda n, **kw: bpy.ops.mesh.primitive_cylinder_add(vertices=n, **kw),
    "Cone": lambda n, **kw: bpy.ops.mesh.primitive_cone_add(vertices=n, **kw),
    "Icosphere": lambda n, **kw: bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=n, **kw),
}


@pytest.mark.parametrize("name", ADD)
def test_the_reports_trade_rebuilt_in_blender_meets_its_targets(empty_scene, name):
    """Blender's own primitive, under a non-uniform scale: the report's trade names the
    resolution for a target gap and angle; Add > Mesh at that resolution meets both, at the
    next coarser one it misses one of them."""
    scale = (1.0, 1.4, 0.8) if name != "Icosphere" else (1.3, 1.3, 1.3)  # else a bound
    where = {"location": (0.5, -1, 2), "rotation": (0.3, 0.5, 0.1), "scale": scale}
    ADD[name](16 if name != "Icosphere" else 2, **where)
    gap, angle = (0.004, 3.0) if name != "Icosphere" else (0.003, 2.0)

    def analysed():
        bpy.context.view_layer.update()
        a = analyse_scene(empty_scene, _one_ray(), compare_with="none")
        report = build_report(judge(a.objects, a.trace, targets={"gap": gap, "normal_deg": angle}))
        return a.objects[0], report["objects"][0]["trade"]

    obj, trade = analysed()
    assert trade["target"] == {"gap": gap, "normal_deg": angle}
    assert trade["gap"] == obj.deviation.surface and trade["triangles"] == _triangles(name)
    assert trade["gap_share"] == pytest.approx(
        obj.deviation.surface / obj.shape.bounding_sphere()[1]
    )
    needed = trade["needed"]
    level = needed.get("segments") or needed["subdivisions"]
    assert trade["reason"] is None and needed["gap"] <= gap and needed["normal_deg"] <= angle
    step = 2 if name == "Sphere" else 1
    for n, meets_both in ((level, True), (level - step, False)):
        bpy.data.objects.remove(bpy.data.objects[0])
        ADD[name](n, **where)
        d = analysed()[0].deviation
        assert (d.surface <= gap and d.normal_deg <= angle) == meets_both, (n, d)
        if meets_both:
            assert _triangles(name) == needed["triangles"]


def _one_ray():
    from addon.analytic.rays import make_rays

    return make_rays([(0.0, -10.0, 0.0)], (0.0, 1.0, 0.0))


def _triangles(name: str) -> int:
    mesh = bpy.data.objects[0].data
    mesh.calc_loop_triangles()
    return len(mesh.loop_triangles)


def test_kinds_without_a_resolution_say_so_in_the_report_and_the_panel(empty_scene):
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.mesh.primitive_plane_add(location=(3, 0, 0))
    bpy.context.view_layer.update()
    a = analyse_scene(empty_scene, _one_ray(), compare_with="none")
    report = build_report(judge(a.objects, a.trace, targets={"gap": 0.01, "normal_deg": None}))
    for entry, obj in zip(report["objects"], a.objects, strict=True):
        trade = entry["trade"]
        assert trade["needed"] is None and "exact surface at any resolution" in trade["reason"]
        assert trade["gap"] == 0 and trade["triangles"] is None
        lines = panel_lines(obj, 0.01, None)
        assert "exact surface" in lines[-1] and lines[0].startswith("Mesh gap 0 (0%")
    # Without targets the trade says what the mesh is, and that none was given.
    bpy.ops.mesh.primitive_uv_sphere_add(location=(-3, 0, 0))
    a = analyse_scene(empty_scene, _one_ray(), compare_with="none")
    entries = {e["name"]: e for e in build_report(judge(a.objects, a.trace))["objects"]}
    trade = entries["Sphere"]["trade"]
    assert trade["reason"] == "no target given" and trade["needed"] is None
    assert trade["triangles"] == 960
