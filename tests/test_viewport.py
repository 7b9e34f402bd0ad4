"""The add-on inside Blender: operators, overlays drawn and baked, undo, snapshot, hygiene."""

from __future__ import annotations

import bpy
import numpy as np
import pytest

import addon
from addon.analytic.cull import code_matrix
from addon.blender.snapshot import camera_matrices, read_png, snapshot
from addon.blender.tags import OVERLAY_COLLECTION, TAG
from addon.blender.ui import registration, state
from addon.outputs.overlays import COLORS, LAYERS


@pytest.fixture(scope="module", autouse=True)
def registered():
    addon.register()
    yield
    addon.unregister()


def build(scene, camera_kind):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1, location=(0, 0, 0), segments=48, ring_count=24)
    bpy.ops.mesh.primitive_cylinder_add(
        vertices=48, radius=0.6, depth=2, location=(2.6, 0, 0.2), rotation=(0.4, 0.2, 0)
    )
    bpy.ops.mesh.primitive_cube_add(size=1.5, location=(-2.6, 0.5, 0), rotation=(0.3, 0.4, 0.5))
    bpy.ops.mesh.primitive_monkey_add(location=(0, 4, 0))  # not a primitive
    data = bpy.data.cameras.new("Camera")
    data.type, data.ortho_scale = camera_kind, 9
    cam = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0.3, -12, 1.5), (np.radians(84), 0, 0)
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = 160, 120
    scene.analytic_raycast.stride = 4
    return cam


def user_state() -> dict:
    bpy.context.view_layer.update()
    out = {}
    for obj in bpy.data.objects:
        if obj.get(TAG) is not None:
            continue
        co = None
        if obj.type == "MESH":
            co = np.empty(len(obj.data.vertices) * 3)
            obj.data.vertices.foreach_get("co", co)
            co = co.tobytes()
        out[obj.name] = (tuple(map(tuple, obj.matrix_world)), co, tuple(obj.modifiers.keys()))
    out["collections"] = sorted(c.name for c in bpy.data.collections if c.get(TAG) is None)
    return out


def current_run():
    return state.get(bpy.context.scene.analytic_raycast.run_id)


@pytest.mark.parametrize("camera_kind", ["ORTHO", "PERSP"])
def test_cast_draws_what_the_analysis_found(empty_scene, camera_kind):
    build(empty_scene, camera_kind)
    before = user_state()
    assert bpy.ops.analytic_raycast.cast() == {"FINISHED"}
    assert user_state() == before
    run = current_run()
    tr, cmp = run.analysis.trace, run.analysis.comparison
    assert len(tr.rays) == 40 * 30 and tr.rays.parallel == (camera_kind == "ORTHO")
    overlay = state.overlay(run, 0.0)
    counts = overlay.counts()
    hits = int(np.sum(tr.nearest >= 0))
    codes = code_matrix(tr.rays, tr.shapes, tr.bounds)  # every pair, no image-space blocks
    culled_everywhere = int(np.sum(np.all(codes != 0, axis=1)))
    assert tr.pairs_culled == int(np.sum(codes != 0))
    assert counts["Rays"] == {
        "hit": hits,
        "missed": len(tr.rays) - hits - culled_everywhere,
        "culled": culled_everywhere,
    }
    assert hits > 100 and culled_everywhere > 100
    assert sum(counts["Normals"].values()) == hits
    assert counts["Normals"]["flipped"] == 0 and counts["Normals"]["agree"] > 0.9 * hits
    per = 4 if camera_kind == "ORTHO" else 48  # a rectangle, or a sphere outline
    assert sum(counts["Bounds"].values()) == 3 * per
    assert "disagree" in empty_scene.analytic_raycast.summary
    assert not np.any(cmp.status == 3)
    # A heat marker at every ray_cast hit on a primitive, none on Suzanne (not modelled).
    on_primitives = int(np.sum(np.isfinite(cmp.surface_error) & (cmp.other.obj >= 0)))
    assert counts["Markers"] == {"analytic hit": 0, "ray_cast hit": 0, "heat": on_primitives}
    assert on_primitives > 0.9 * hits


def test_bake_writes_the_overlays_as_objects_and_replaces_them(empty_scene):
    build(empty_scene, "PERSP")
    empty_scene.analytic_raycast.normal_length = 0.5
    before = user_state()
    assert bpy.ops.analytic_raycast.bake() == {"FINISHED"}  # casts first
    coll = bpy.data.collections[OVERLAY_COLLECTION]
    names = sorted(o.name for o in coll.objects)
    assert names == ["Disagreements", "Markers", "Normals", "Rays"]  # the default categories
    run = current_run()
    tr = run.analysis.trace
    normals = coll.objects["Normals"].data
    co = np.empty(len(normals.vertices) * 3)
    normals.vertices.foreach_get("co", co)
    co = co.reshape(-1, 2, 3)
    first = tr.nearest[tr.nearest >= 0]
    assert len(co) == len(first)
    # Each normal starts on the analytic surface and points along the analytic normal.
    for j, shape in enumerate(tr.shapes):
        sel = tr.hit_obj[first] == j
        assert shape.distance(co[sel, 0]).max() < 1e-5
    direction = (co[:, 1] - co[:, 0]) / 0.5
    np.testing.assert_allclose(direction, tr.hit_normal[first], atol=1e-5)
    np.testing.assert_allclose(co[:, 0], tr.hit_point[first], atol=1e-5)
    # Bake again: the same objects, not more of them.
    snapshot_1 = {o.name: len(o.data.vertices) for o in coll.objects}
    assert bpy.ops.analytic_raycast.bake() == {"FINISHED"}
    assert {o.name: len(o.data.vertices) for o in coll.objects} == snapshot_1
    assert len([m for m in bpy.data.meshes if m.get(TAG)]) == 4
    assert user_state() == before
    # Baked overlays render: the Geometry Nodes tubes have faces.
    rays = coll.objects["Rays"].evaluated_get(bpy.context.evaluated_depsgraph_get())
    assert len(rays.to_mesh().polygons) > 0
    rays.to_mesh_clear()
    # A cast with baked overlays present is not disturbed by them (ray_cast ignores them).
    assert bpy.ops.analytic_raycast.cast() == {"FINISHED"}
    assert current_run().summary["disagreements"] == 0
    assert bpy.ops.analytic_raycast.clear() == {"FINISHED"}
    assert OVERLAY_COLLECTION not in bpy.data.collections
    assert not [
        d for d in (*bpy.data.meshes, *bpy.data.materials, *bpy.data.node_groups) if d.get(TAG)
    ]
    assert current_run() is None
    assert user_state() == before


def test_undo_after_bake_restores_the_scene(empty_scene):
    build(empty_scene, "ORTHO")
    bpy.ops.analytic_raycast.cast()
    before = user_state()
    objects = sorted(o.name for o in bpy.data.objects)
    bpy.ops.ed.undo_push(message="before bake")
    bpy.ops.analytic_raycast.bake()
    bpy.ops.ed.undo_push(message="Bake")
    assert OVERLAY_COLLECTION in bpy.data.collections
    bpy.ops.ed.undo()
    assert OVERLAY_COLLECTION not in bpy.data.collections
    assert sorted(o.name for o in bpy.data.objects) == objects
    assert user_state() == before
    assert current_run() is not None  # the drawn overlay of the cast is still shown


def test_a_stopped_cast_leaves_nothing(empty_scene):
    from addon.blender.ui.operators import start_analysis

    build(empty_scene, "PERSP")
    steps = start_analysis(bpy.context)
    next(steps)
    next(steps)
    steps.close()  # what Esc does in the modal operator
    assert empty_scene.analytic_raycast.run_id == 0 and not empty_scene.analytic_raycast.summary


def test_snapshot_shows_the_overlays_where_they_project(empty_scene, tmp_path):
    cam = build(empty_scene, "PERSP")
    bpy.ops.analytic_raycast.cast()
    overlay = state.overlay(current_run(), 0.0)
    info = snapshot(
        empty_scene, overlay, tmp_path / "snap.png", line_width=3, categories=("bounds",)
    )
    assert info == {"size": [160, 120], "overlays": "gpu", "legend": {}}
    picture = read_png(tmp_path / "snap.png")
    assert picture.shape == (120, 160, 4)
    # Where a bounding outline projects, the picture has the outline's colour.
    view, projection = camera_matrices(empty_scene, cam, (160, 120))
    lines = overlay.bounds
    mid = (lines.start + lines.end) / 2
    clip = np.c_[mid, np.ones(len(mid))] @ (projection @ view).T
    ndc = clip[:, :2] / clip[:, 3:]
    px = np.floor((ndc + 1) / 2 * [160, 120]).astype(int)  # row 0 at the bottom, as stored
    inside = np.all((px >= 1) & (px < [159, 119]), axis=1)
    colours = np.asarray(COLORS["Bounds"])[lines.category[inside], :3]
    found = 0
    for (x, y), want in zip(px[inside], colours, strict=True):
        patch = picture[y - 1 : y + 2, x - 1 : x + 2, :3].reshape(-1, 3)
        found += np.min(np.abs(patch - want).max(axis=1)) < 0.08
    assert found > 0.95 * inside.sum() > 20


def test_register_unregister_register_again():
    assert all(registration.registered().values())
    addon.unregister()
    assert not any(registration.registered().values())
    with pytest.raises((AttributeError, RuntimeError)):
        bpy.ops.analytic_raycast.cast()
    addon.unregister()  # twice is harmless
    addon.register()
    assert all(registration.registered().values())


def test_loading_a_file_clears_cached_overlays(empty_scene, tmp_path):
    from addon.blender.files import open_blend, save_copy

    build(empty_scene, "ORTHO")
    bpy.ops.analytic_raycast.cast()
    assert state.RUNS
    save_copy(tmp_path / "s.blend")
    open_blend(tmp_path / "s.blend")
    assert not state.RUNS and current_run() is None


def test_baked_tubes_have_the_radius_asked_for(empty_scene):
    from addon.analytic.kinds import Sphere
    from addon.analytic.rays import make_rays
    from addon.analytic.tracer import trace
    from addon.blender.bake import bake
    from addon.outputs.overlays import build_overlay

    result = trace(make_rays([(0, 0, -5)], (0, 0, 1)), [Sphere("s", (0, 0, 2.5), 1.5)])
    overlay = build_overlay(result)
    radius = overlay.rays.radius[0]
    assert radius == pytest.approx(0.004 * 1.5)  # sized to the object hit
    for scale in (1.0, 10.0):
        made = bake(empty_scene, overlay, ("hits",), scale=scale)
        assert list(made) == ["Rays"]
        ev = made["Rays"].evaluated_get(bpy.context.evaluated_depsgraph_get())
        co = np.array([v.co[:] for v in ev.to_mesh().vertices])
        ev.to_mesh_clear()
        # The ray runs along z from its origin (0, 0, -5), a ray of a file's, not a camera's,
        # to its hit at z = 1: its tube's vertices lie at the radius.
        np.testing.assert_allclose(np.hypot(co[:, 0], co[:, 1]), radius * scale, rtol=1e-5)
        np.testing.assert_allclose([co[:, 2].min(), co[:, 2].max()], [-5, 1], atol=1e-6)


def test_overlays_are_found_by_our_tag_scene_by_scene(empty_scene):
    """A user's collection of our collection's name is the user's; a full copy of a scene
    has overlays of its own, which the analysis leaves out and Bake and Clear act on."""
    from addon.blender.tags import overlay_objects

    build(empty_scene, "PERSP")
    mine = bpy.data.collections.new(OVERLAY_COLLECTION)  # the user's own, of our name
    empty_scene.collection.children.link(mine)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.4, location=(0, -3, 0))
    sphere = bpy.context.object
    for c in list(sphere.users_collection):
        c.objects.unlink(sphere)
    mine.objects.link(sphere)
    assert bpy.ops.analytic_raycast.bake() == {"FINISHED"}
    found = current_run().objects()
    assert found[sphere.name].kind == "sphere"  # analysed, not taken for an overlay
    assert not any(name in found for name in LAYERS)
    first = empty_scene
    bpy.ops.scene.new(type="FULL_COPY")
    copy = bpy.context.scene
    assert copy != first and len(overlay_objects(copy)) == 4
    assert {o.name for o in overlay_objects(copy)}.isdisjoint(
        o.name for o in overlay_objects(first)
    )
    copy.analytic_raycast.normal_length = 0.3
    assert bpy.ops.analytic_raycast.cast() == {"FINISHED"}
    run = current_run()
    analysed = set(run.objects())
    assert analysed.isdisjoint(o.name for o in overlay_objects(copy))
    hit = {n for n in run.analysis.comparison.other.name if n}
    assert hit and hit <= analysed and run.summary["disagreements"] == 0
    # Bake and Clear in the copy touch the copy's overlays only.
    before = {o.name: len(o.data.vertices) for o in overlay_objects(first)}
    assert bpy.ops.analytic_raycast.bake() == {"FINISHED"}
    assert {o.name: len(o.data.vertices) for o in overlay_objects(first)} == before
    assert bpy.ops.analytic_raycast.clear() == {"FINISHED"}
    assert overlay_objects(copy) == [] and len(overlay_objects(first)) == 4
    assert sphere.name in mine.objects and mine.name in bpy.data.collections


def test_operators_say_why_they_cannot_run(empty_scene):
    """Bake before any Cast in a scene without a camera, Clear with nothing to clear: the
    operators' poll says why (the button is greyed with that tooltip), no script error."""
    bpy.ops.mesh.primitive_uv_sphere_add()
    assert bpy.ops.analytic_raycast.cast.poll() is False
    assert bpy.ops.analytic_raycast.bake.poll() is False
    assert bpy.ops.analytic_raycast.clear.poll() is False
    with pytest.raises(RuntimeError) as err:
        bpy.ops.analytic_raycast.bake()
    assert "Nothing cast yet" in str(err.value) and "no camera" in str(err.value)
    assert "Python script" not in str(err.value) and "Traceback" not in str(err.value)
    with pytest.raises(RuntimeError, match="Nothing to clear"):
        bpy.ops.analytic_raycast.clear()
    settings = empty_scene.analytic_raycast
    settings.ray_source = "FILE"
    with pytest.raises(RuntimeError, match="Choose a ray file"):
        bpy.ops.analytic_raycast.cast()
    settings.ray_source = "EMPTIES"
    with pytest.raises(RuntimeError, match="No Empty is marked"):
        bpy.ops.analytic_raycast.cast()
    # A ray file that cannot be read: Bake's own cast cancels cleanly with the reason.
    settings.ray_source, settings.rays_file = "FILE", "/nonexistent/rays.json"
    with pytest.raises(RuntimeError, match="Nothing baked: rays file not found"):
        bpy.ops.analytic_raycast.bake()
    assert not [o for o in bpy.data.objects if o.get(TAG) is not None]


def test_a_big_bake_keeps_every_flagged_normal_and_a_sample_of_the_rest(empty_scene):
    """Past the limit a layer is sampled evenly; flipped and off normals are all baked."""
    import bmesh

    from addon.analytic.rays import make_rays
    from addon.blender.analyse import analyse_scene
    from addon.blender.bake import bake
    from addon.outputs.overlays import CATEGORIES, CATEGORY_NAMES, build_overlay

    bpy.ops.mesh.primitive_uv_sphere_add(radius=2, location=(-2.5, 0, 0))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=2, location=(2.5, 0, 0))
    bm = bmesh.new()  # the second sphere's faces turned inside out: its normals flipped
    bm.from_mesh(bpy.context.object.data)
    for face in bm.faces:
        face.normal_flip()
    bm.to_mesh(bpy.context.object.data)
    bm.free()
    xy = np.stack(np.meshgrid(np.linspace(-5, 5, 120), np.linspace(-2.5, 2.5, 60)), -1)
    o = np.c_[xy.reshape(-1, 2), np.full(xy.size // 2, -10)]
    result = analyse_scene(empty_scene, make_rays(o, (0, 0, 1)))
    overlay = build_overlay(result.trace, result.comparison)
    normals = overlay.of("Normals")
    code = CATEGORY_NAMES["Normals"].index("flipped")
    flipped = int(np.sum(normals.category == code))
    assert flipped > 1000 and len(normals) > 2 * flipped
    limit = 3000
    made = bake(empty_scene, overlay, CATEGORIES, "agreement", limit=limit)
    baked = made["Normals"].data
    category = np.empty(len(baked.vertices), np.int32)
    baked.attributes["category"].data.foreach_get("value", category)
    assert np.sum(category[::2] == code) == flipped
    assert len(baked.edges) == max(limit, flipped)
    rays = made["Rays"].data
    assert len(rays.edges) <= limit < len(overlay.of("Rays"))
    assert made["Rays"]["segments"] == f"{len(rays.edges):,} of {len(overlay.of('Rays')):,}"
    # The sample is spread over the whole layer, not its first rows.
    ends = np.empty(len(rays.vertices) * 3)
    rays.vertices.foreach_get("co", ends)
    assert np.ptp(ends.reshape(-1, 3)[:, 1]) > 4.5


class Layout:
    """Records what a panel lays out (headless Blender has no UI to draw it in); every
    property it shows must exist on the data it names."""

    def __init__(self, lines):
        self.lines = lines

    def __getattr__(self, name):  # column, row, box, split...: more of the same
        return lambda *args, **kwargs: self

    def label(self, text="", **kwargs):
        self.lines.append(text)

    def prop(self, data, name, **kwargs):
        assert name in data.bl_rna.properties, name
        self.lines.append(f"[{name}]")

    def operator(self, idname, **kwargs):
        self.lines.append(f"<{idname}>")


def test_the_panels_show_toggles_legend_and_the_mesh_trade(empty_scene):
    from types import SimpleNamespace

    from addon.blender.ui.panel import OBJECT_PT_analytic_raycast, VIEW3D_PT_analytic_raycast

    build(empty_scene, "PERSP")
    settings = empty_scene.analytic_raycast
    settings.target_gap, settings.target_normal_deg = 0.002, 2.0
    assert bpy.ops.analytic_raycast.cast() == {"FINISHED"}
    lines = []
    VIEW3D_PT_analytic_raycast.draw(SimpleNamespace(layout=Layout(lines)), bpy.context)
    for name in ("hits", "normals", "disagreements", "heat", "misses", "culled", "bounds"):
        assert f"[show_{name}]" in lines
    legend = current_run().overlays[0.0].legend
    assert f"gap {legend['gap']['min']:.3g} - {legend['gap']['max']:.3g} scene units" in lines
    assert any(line.startswith("normal angle ") and line.endswith(" deg") for line in lines)
    assert any(line.startswith("Markers: ") and "heat" in line for line in lines)
    sphere = bpy.data.objects["Sphere"]
    bpy.context.view_layer.objects.active = sphere
    lines = []
    OBJECT_PT_analytic_raycast.draw(SimpleNamespace(layout=Layout(lines)), bpy.context)
    assert lines[0] == "Recognised: sphere"
    assert any(line.startswith("Mesh gap ") and "% of its size" in line for line in lines)
    assert "Now 2,208 triangles" in lines  # 48 x 24: 2 * 48 * 23
    wanted = next(line for line in lines if line.startswith("For gap <= 0.002 and normals <= 2"))
    assert "segments" in wanted and "rings" in wanted and "triangles" in wanted


def test_bake_colours_the_heat_in_steps_of_the_legend(empty_scene):
    from addon.outputs.legend import HEAT_STEPS
    from addon.outputs.overlays import HEAT

    build(empty_scene, "ORTHO")
    assert bpy.ops.analytic_raycast.bake() == {"FINISHED"}
    overlay = state.overlay(current_run(), 0.0)
    markers = bpy.data.objects["Markers"]
    names = [slot.material.name for slot in markers.material_slots]
    assert names[:2] == [
        "Analytic Raycast Markers analytic hit",
        "Analytic Raycast Markers ray_cast hit",
    ]
    assert len(names) == 2 + HEAT_STEPS
    index = np.empty(len(markers.data.polygons), np.int32)
    markers.data.polygons.foreach_get("material_index", index)
    heat = overlay.markers.category == HEAT
    lo, hi = overlay.legend["gap"]["min"], overlay.legend["gap"]["max"]
    step = np.clip(
        ((overlay.markers.value[heat] - lo) / (hi - lo) * HEAT_STEPS).astype(int), 0, HEAT_STEPS - 1
    )
    np.testing.assert_array_equal(index[::20], 2 + step)  # 20 faces a marker
    # Each marker a closed icosahedron about its hit point, sized as the overlay says.
    mesh = markers.data
    assert not mesh.validate()  # nothing to fix
    assert (len(mesh.vertices), len(mesh.edges)) == (12 * len(heat), 30 * len(heat))
    co = np.empty(3 * len(mesh.vertices), np.float32)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 12, 3).astype(np.float64)
    world = np.array(markers.matrix_world)
    centre = co.mean(axis=1) @ world[:3, :3].T + world[:3, 3]
    np.testing.assert_allclose(centre, overlay.markers.at, atol=1e-5)
    assert step.min() == 0 and step.max() == HEAT_STEPS - 1  # the legend's whole range
