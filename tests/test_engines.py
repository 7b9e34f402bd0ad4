"""``--compare bvh`` (Blender's BVH ray casting over every ray at once, by the Geometry Nodes
Raycast node) against Scene.ray_cast itself, the API it stands in for, on scenes built the
way artists build them: primitives and other meshes, modifiers, instanced collections,
hidden objects, baked overlays, and all of it far from the origin."""

from __future__ import annotations

import json
from dataclasses import replace

import bpy
import numpy as np
import pytest
from helpers.cli import run_cli
from helpers.scenes import look_at

from addon.analytic.rays import make_rays
from addon.blender.analyse import analyse_scene, analysis_steps
from addon.blender.bake import bake
from addon.blender.camera import camera_rays
from addon.blender.engines.bvh import NAME
from addon.blender.files import save_copy
from addon.judge.answer import UNMODELLED
from addon.judge.compare import DISAGREE, SILHOUETTE, compare, tolerance
from addon.judge.statistics import summary_counts
from addon.outputs.overlays import CATEGORIES, build_overlay

COUNTS = ("ray_cast_hits", "disagreements", "silhouette", "occluded", "flipped")


def artist_scene(rng, offset=(0.0, 0.0, 0.0), count=14) -> None:
    """Primitives of every Add > Mesh kind, and what a scene has beside them: a Suzanne, a
    subdivided cube, an arrayed cylinder, a text, a collection instanced twice (its source
    hidden), an object hidden by its eye, one disabled in viewports, a collection excluded
    from the view layer, one hidden from renders only; all moved by ``offset``."""
    adds = [
        lambda **k: bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, **k),
        lambda **k: bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2, **k),
        lambda **k: bpy.ops.mesh.primitive_cylinder_add(vertices=32, **k),
        lambda **k: bpy.ops.mesh.primitive_cone_add(vertices=32, **k),
        lambda **k: bpy.ops.mesh.primitive_cube_add(**k),
        lambda **k: bpy.ops.mesh.primitive_circle_add(vertices=32, fill_type="NGON", **k),
    ]
    off = np.asarray(offset, float)
    for i in range(count):
        adds[i % len(adds)](location=(off + rng.uniform(-6, 6, 3)).tolist())
        obj = bpy.context.object
        obj.rotation_euler = rng.uniform(-np.pi, np.pi, 3).tolist()
        obj.scale = rng.uniform(0.5, 1.5, 3).tolist()
        if i == 1:
            obj.scale = (1.0, -1.0, 1.0)  # mirrored
    bpy.ops.mesh.primitive_monkey_add(location=(off + (0, 0, 2)).tolist())
    bpy.ops.mesh.primitive_cube_add(location=(off + (3, -3, 1)).tolist())
    bpy.context.object.modifiers.new("Subdivision", "SUBSURF").levels = 2
    bpy.ops.mesh.primitive_cylinder_add(location=(off + (-3, 3, 0)).tolist(), radius=0.5)
    arr = bpy.context.object.modifiers.new("Array", "ARRAY")
    arr.count = 3
    bpy.ops.object.text_add(location=(off + (0, -5, 1)).tolist())
    bpy.context.object.data.extrude = 0.2
    bpy.context.object.data.body = "Ray"
    # A collection instanced twice: its source objects hidden away in an excluded collection.
    source = bpy.data.collections.new("Source")
    bpy.context.scene.collection.children.link(source)
    for kind, loc in (("sphere", (0, 0, 0)), ("monkey", (2, 0, 0))):
        mesh = bpy.data.meshes.new(kind)
        if kind == "sphere":
            import bmesh

            bm = bmesh.new()
            bmesh.ops.create_uvsphere(bm, u_segments=24, v_segments=12, radius=1.0)
            bm.to_mesh(mesh)
            bm.free()
        else:
            mesh.from_pydata(
                [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)],
                [],
                [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)],
            )
        ob = bpy.data.objects.new(f"src_{kind}", mesh)
        ob.location = loc
        source.objects.link(ob)
    layer = bpy.context.view_layer.layer_collection.children["Source"]
    layer.exclude = True
    for k, loc in enumerate(((5, 5, 0), (-5, -5, 1))):
        inst = bpy.data.objects.new(f"instance{k}", None)
        inst.instance_type, inst.instance_collection = "COLLECTION", source
        inst.location = (off + loc).tolist()
        inst.rotation_euler = (0.3 * k, 0.2, 0.1)
        bpy.context.scene.collection.objects.link(inst)
    # Hidden ones, in front of everything: no caster may see them.
    for how in ("eye", "viewport", "render"):
        bpy.ops.mesh.primitive_cube_add(location=(off + (0, 0, 9)).tolist(), size=30)
        obj = bpy.context.object
        obj.name = f"hidden_{how}"
        if how == "eye":
            obj.hide_set(True)
        elif how == "viewport":
            obj.hide_viewport = True
        else:  # hidden from renders only: the viewport's casters see it, behind the rest
            obj.hide_render = True
            obj.location = (off + (0, 0, -40)).tolist()
    bpy.context.view_layer.update()


def rays_at(rng, centre, n=2500):
    o = centre + rng.uniform(-14, 14, (n, 3)) * [1, 1, 0] + [0, 0, 20]
    target = centre + rng.uniform(-8, 8, (n, 3))
    return make_rays(o, target - o)


def both(scene, rays):
    a = analyse_scene(scene, rays, "tight", "ray_cast")
    b = analyse_scene(scene, rays, "tight", "bvh")
    return a, b


def summary_of(analysis):
    return summary_counts(analysis.trace, analysis.comparison)


def assert_same(a, b, n, same_object=0.999):
    """Per ray the same object (``same_object`` of the rays), the same points to single
    precision, and the summaries' counts within 0.1% of the rays.

    1e5 from the origin Scene.ray_cast's own single precision is off by tenths of a unit:
    a ray in 500 grazing an object then hits another (the analytic hit sides with either)."""
    ca, cb = a.comparison, b.comparison
    same = ca.other.obj == cb.other.obj
    assert same.mean() >= same_object, np.flatnonzero(~same)[:10]
    both_hit = same & (ca.other.obj != -1)
    gap = np.linalg.norm(ca.other.point[both_hit] - cb.other.point[both_hit], axis=1)
    scale = 1 + np.abs(ca.other.point[both_hit]).max()
    assert np.median(gap) < 2.0**-17 * scale
    mine = both_hit & (ca.other.obj >= 0)  # normals of modelled objects: the faces' own
    cos = np.sum(ca.other.normal[mine] * cb.other.normal[mine], axis=1)
    assert np.mean(cos > 0.999) >= same_object
    sa, sb = summary_of(a), summary_of(b)
    for key in COUNTS:
        assert abs(sa[key] - sb[key]) <= max(1, 0.001 * n), (key, sa[key], sb[key])
    assert sa["status"] == sb["status"]
    # The same names, instances too: both engines name an instance as the analysis does
    # ("instance0 / src_sphere #0").
    for i in range(0, n, 7):
        if ca.other.obj[i] == cb.other.obj[i] and ca.other.obj[i] != -1:
            assert ca.other.name[i] == cb.other.name[i], i


@pytest.mark.parametrize("offset", [0.0, 1e4, 1e5])
def test_bvh_agrees_with_scene_ray_cast(empty_scene, rng, offset):
    centre = np.array([offset, -offset / 2, offset / 3])
    artist_scene(rng, centre)
    rays = rays_at(rng, centre)
    a, b = both(empty_scene, rays)
    assert a.compare == "ray_cast" and b.compare == "bvh"
    ca = a.comparison
    # The scene has what it should: hits on primitives, occlusion by the rest, instances
    # (the instanced spheres modelled, the instanced tetrahedra not).
    assert np.sum(ca.other.obj >= 0) > 300 and np.sum(ca.other.obj == UNMODELLED) > 30
    names = {ca.other.name[i] for i in range(len(rays))}
    assert {"Suzanne", "Text", "instance0 / src_sphere #0"} <= names, names
    spheres = [o for o in a.objects if "/ src_sphere #" in o.name]
    assert [o.kind for o in spheres] == ["sphere", "sphere"]
    assert not names & {"hidden_eye", "hidden_viewport"}
    # 1e5 from the origin Scene.ray_cast maps each instance's rays into its space in single
    # precision: a few more of its normals come from a neighbouring face.
    assert_same(a, b, len(rays), 0.999 if offset < 1e5 else 0.99)
    # Nothing of the engine's is left behind.
    for store in (bpy.data.objects, bpy.data.meshes, bpy.data.collections, bpy.data.node_groups):
        assert not [x.name for x in store if x.name.startswith(NAME)]


def test_bvh_agrees_with_baked_overlays_present_and_camera_rays(empty_scene, rng):
    artist_scene(rng)
    look_at(empty_scene, (4, -14, 10), size=(120, 90))
    rays = camera_rays(empty_scene, empty_scene.camera, 1)
    first = analyse_scene(empty_scene, rays, "tight", "bvh")
    bake(empty_scene, build_overlay(first.trace, first.comparison), CATEGORIES)
    a, b = both(empty_scene, rays)
    assert_same(a, b, len(rays))
    # The overlays' tubes are in front of the primitives, and neither caster sees them.
    names = {b.comparison.other.name[i] for i in range(len(rays))}
    assert not names & {"Bounds", "Rays", "Normals", "Disagreements", "Markers"}


def test_the_comparison_worked_while_blender_casts_is_the_one_worked_after(empty_scene, rng):
    """The analytic pass, the tolerances and the shells' depth pass run on a thread of their
    own while Blender's cast runs: the verdicts are those of the comparison worked out
    after it, and of the one that tries every ray's shells object by object (no depth
    pass: the reference the depth pass only shortens)."""
    artist_scene(rng)
    look_at(empty_scene, (4, -14, 10), size=(120, 90))  # 10,800 rays: the depth pass runs
    rays = camera_rays(empty_scene, empty_scene.camera, 1)
    steps = analysis_steps(empty_scene, bpy.context.view_layer, rays, "tight", "bvh")
    fractions = []
    try:
        while True:
            fractions.append(next(steps))
    except StopIteration as stop:
        analysis = stop.value
    assert fractions == sorted(fractions) and fractions[-1] < 1
    deviations = [o.deviation for o in analysis.objects if o.shape is not None]
    got = analysis.comparison
    tol = tolerance(deviations, analysis.trace)
    for shells in (True, None):
        again = compare(analysis.trace, got.other, tol, shells)
        assert np.array_equal(again.status, got.status)
        assert np.array_equal(again.why, got.why)
        assert np.array_equal(again.surface_error, got.surface_error, equal_nan=True)
    assert (got.status == 1).sum() > 0 and (got.other.obj >= 0).sum() > 2000
    # Blender's hits pushed deeper on some rays (as if it missed the mesh in front): the
    # depth pass may skip a ray's shells only where no shell can be in front of its hit.
    deeper = replace(got.other, point=got.other.point.copy())
    pushed = np.flatnonzero(got.other.obj >= 0)[::7]
    deeper.point[pushed] += 0.3 * rays.d_at(pushed).T
    moved = [compare(analysis.trace, deeper, tol, shells) for shells in (True, None)]
    assert np.array_equal(moved[0].why, moved[1].why)
    assert (moved[0].why == 1).sum() > 0.9 * len(pushed)  # MISSED_IN_FRONT
    assert {"recognise", "analytic_total", "bvh", "compare"} <= set(analysis.timings)


def test_a_cast_stopped_midway_leaves_nothing_and_does_not_wait(empty_scene, rng):
    artist_scene(rng, count=6)
    look_at(empty_scene, (4, -14, 10), size=(160, 120))
    rays = camera_rays(empty_scene, empty_scene.camera, 1)
    before = {store: {x.name for x in store} for store in (bpy.data.objects, bpy.data.meshes)}
    for stop_at in (1, 2):  # recognised (the analytic pass under way); Blender's cast done
        steps = analysis_steps(empty_scene, bpy.context.view_layer, rays, "tight", "bvh")
        done = [next(steps) for _ in range(stop_at)]
        assert done[0] == 0.05 and done[-1] < 1
        steps.close()  # Esc
        for store, names in before.items():
            assert {x.name for x in store} == names


def test_a_mirrored_primitives_normals_are_its_faces(empty_scene):
    """Realize Instances keeps a mirrored object's winding, so the node's normals point
    inward there; the engine turns them back, as Blender's own faces face."""
    bpy.ops.mesh.primitive_uv_sphere_add(radius=2)
    bpy.context.object.scale = (1, -1, 1)
    rays = make_rays(np.array([[x, 0.1, -10] for x in np.linspace(-1.5, 1.5, 31)]), (0, 0, 1))
    a, b = both(empty_scene, rays)
    assert np.all(b.comparison.other.normal[:, 2] < -0.3)  # towards the rays, outward
    assert not b.comparison.flipped.any()
    assert_same(a, b, len(rays))


def test_validate_compares_by_bvh_by_default_and_names_the_engine(empty_scene, rng, tmp_path):
    artist_scene(rng, count=6)
    look_at(empty_scene, (4, -14, 10), size=(64, 48))
    path = tmp_path / "scene.blend"
    save_copy(path)
    reports = {}
    for engine in (None, "ray_cast", "none"):
        out = tmp_path / f"{engine}.json"
        args = ["validate", str(path), "--report", str(out), "--quiet"]
        run_cli(*(args + (["--compare", engine] if engine else [])))
        reports[engine] = json.loads(out.read_text())
    assert reports[None]["compare"] == "bvh" and "bvh" in reports[None]["timings_s"]
    assert reports["ray_cast"]["compare"] == "ray_cast"
    assert reports["none"]["compare"] == "none"
    s_bvh, s_rc = reports[None]["summary"], reports["ray_cast"]["summary"]
    rays = s_bvh["rays"]
    for key in COUNTS:
        assert abs(s_bvh[key] - s_rc[key]) <= max(1, 0.001 * rays), key


@pytest.mark.parametrize("compare_with", ["ray_cast", "bvh"])
@pytest.mark.parametrize("size, flip", [(1e-3, False), (1e-3, True), (0.3, True)])
@pytest.mark.parametrize("add", ["cone", "cylinder"])
def test_primitives_far_from_the_origin_are_judged_by_their_faces(
    empty_scene, compare_with, size, flip, add
):
    """A default cone (or cylinder) 1e4 from the origin, seen from 12 of its sizes away.
    Scene.ray_cast returns its points in single precision, rounded to 1e-3 there, and
    maps the rays into the object so too: on a cone of 1.2e-3 some points lie past the
    apex, where the side's normal turns over, and some rays meet a cylinder's cap where
    the exact ray meets its side; its outward normals were called flipped faces. And the
    slack there (0.08) put every part of it near every point, so that flipped faces
    passed. Judged at the exact hits, and by which way the faces face, neither happens."""
    import bmesh

    origin = np.array([1e4, 7e3, 3e3])
    at = origin + size * np.array([0, 2, -2])
    if add == "cone":
        bpy.ops.mesh.primitive_cone_add(radius1=1.2 * size, depth=2.5 * size, location=at.tolist())
    else:  # turned, so that the camera sees a cap and the side
        bpy.ops.mesh.primitive_cylinder_add(
            radius=size, depth=2 * size, location=at.tolist(), rotation=(0.5, 0.3, 0.2)
        )
    obj = bpy.context.object
    if flip:
        bm = bmesh.new()
        bm.from_mesh(obj.data)
        for face in bm.faces:
            face.normal_flip()
        bm.to_mesh(obj.data)
        bm.free()
    look_at(
        empty_scene,
        (origin + size * np.array([0, -12, 0.3])).tolist(),
        (origin + size * np.array([0, 2, -2])).tolist(),
        size=(240, 160),
    )
    empty_scene.camera.data.clip_start = 1e-4
    got = analyse_scene(
        empty_scene, camera_rays(empty_scene, empty_scene.camera, 2), "tight", compare_with
    )
    c = got.comparison
    on = c.other.obj == 0
    assert on.sum() > 300, on.sum()
    coarse = [w for w in got.warnings if "coarser than a tenth of" in w]
    assert len(coarse) == 1 or size > 0.01, got.warnings  # said where it is so
    if flip:  # all the rays judged but those near its rims, where either part may be the face's
        judged = on & (c.status != SILHOUETTE)
        assert judged.sum() > 200 and np.mean(c.flipped[judged]) > 0.8, np.mean(c.flipped[judged])
    else:
        assert not c.flipped.any() and not np.any(c.status == DISAGREE)


def test_instances_an_objects_own_nodes_make_are_modelled_apart_from_its_mesh(empty_scene):
    """A cube whose Geometry Nodes modifier keeps it and adds spheres on its vertices: the
    cube is modelled (its evaluated mesh is the cube), and so is each sphere, an instance
    of the geometry the node tree makes ("Cube / geometry #k"); Blender's hits on them
    come with the instances' matrices, named alike by both engines."""
    bpy.ops.mesh.primitive_cube_add(size=3.0)
    cube = bpy.context.object
    tree = bpy.data.node_groups.new("OnVertices", "GeometryNodeTree")
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes, links = tree.nodes, tree.links
    given, out = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    sphere = nodes.new("GeometryNodeMeshUVSphere")
    sphere.inputs["Radius"].default_value = 0.6
    on_points, join = (
        nodes.new("GeometryNodeInstanceOnPoints"),
        nodes.new("GeometryNodeJoinGeometry"),
    )
    links.new(given.outputs[0], on_points.inputs["Points"])
    links.new(sphere.outputs["Mesh"], on_points.inputs["Instance"])
    links.new(given.outputs[0], join.inputs[0])
    links.new(on_points.outputs[0], join.inputs[0])
    links.new(join.outputs[0], out.inputs[0])
    cube.modifiers.new("GN", "NODES").node_group = tree
    look_at(empty_scene, (0, -12, 3), size=(96, 72))
    rays = camera_rays(empty_scene, empty_scene.camera, 1)
    a, b = both(empty_scene, rays)
    assert [o.kind for o in a.objects] == ["box"] + ["sphere"] * 8
    assert [o.name for o in a.objects][1:3] == ["Cube / geometry #0", "Cube / geometry #1"]
    for got in (a, b):
        c = got.comparison
        assert np.sum(c.other.obj >= 1) > 200 and np.sum(c.other.obj == 0) > 500
        assert not np.any(c.other.obj == UNMODELLED)
        assert not np.any(c.status == DISAGREE), [r for r in c.reason if r][:3]
    assert np.array_equal(a.comparison.other.obj, b.comparison.other.obj)


def test_a_linked_object_named_as_a_local_one_is_an_object_of_its_own(empty_scene, tmp_path):
    """File > Link brings an object "Sphere" (a UV sphere) into a file whose own "Sphere" is
    a cube: two objects, told apart by their full names ("Sphere [lib.blend]"), each
    modelled as what it is; Blender's hits on each are judged against its own model (they
    were keyed by the bare name: 276 false disagreements, a new user's trial)."""
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.5, location=(-3, 0, 0))
    bpy.context.object.name = "Sphere"
    library = tmp_path / "lib.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(library), copy=True)
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(2, 0, 0))
    bpy.context.object.name = "Sphere"
    with bpy.data.libraries.load(str(library), link=True) as (_, linked):
        linked.objects = ["Sphere"]
    empty_scene.collection.objects.link(linked.objects[0])
    look_at(empty_scene, (0, -12, 2), size=(96, 72))
    rays = camera_rays(empty_scene, empty_scene.camera, 1)
    for got in both(empty_scene, rays):
        kinds = {o.name: o.kind for o in got.objects}
        assert kinds == {"Sphere": "box", "Sphere [lib.blend]": "sphere"}, kinds
        c = got.comparison
        hit = {
            name: np.sum(c.other.obj == j)
            for j, name in enumerate(s.name for s in got.trace.shapes)
        }
        assert min(hit.values()) > 300, hit
        assert not np.any(c.status == DISAGREE), [r for r in c.reason if r][:3]
