"""Scatters at the cost of their distinct meshes: instances placed, not fitted (their
prototype's own fit moved by their matrix), and Blender's ray casting on them without
realizing them (a tree per prototype, cast in its own space). Each checked against what
the tool did not compute: each instance's mesh recognised alone, Scene.ray_cast on the
same rays, and the Raycast node over the realized instances."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from helpers.scenes import look_at

import addon.analytic.recognise.meshes as meshes
from addon.analytic.rays import make_rays
from addon.analytic.recognise.meshes import recognise_mesh
from addon.blender.analyse import run_steps
from addon.blender.camera import camera_rays
from addon.blender.convert import evaluated_arrays
from addon.blender.engines.bvh import nodes_ray_cast
from addon.blender.engines.ray_cast import iter_scene_ray_cast
from addon.blender.files import quiet
from addon.blender.instances import scene_instances
from addon.blender.recognise import recognise_scene

ADDS = {
    "Ball": lambda: bpy.ops.mesh.primitive_uv_sphere_add(radius=0.3, segments=24, ring_count=12),
    "Box": lambda: bpy.ops.mesh.primitive_cube_add(size=0.5),
    "Can": lambda: bpy.ops.mesh.primitive_cylinder_add(radius=0.25, depth=0.6, vertices=24),
    "Cone": lambda: bpy.ops.mesh.primitive_cone_add(radius1=0.3, depth=0.6, vertices=24),
    "Disc": lambda: bpy.ops.mesh.primitive_circle_add(radius=0.3, vertices=24, fill_type="NGON"),
}


def scatter(rng, count: int = 40) -> bpy.types.Scene:
    """A collection of five prototypes instanced ``count`` times by empties, each turned at
    random and scaled uniformly (single-precision matrices: similarities to ~1e-7), and
    two more: one mirrored, one stretched (placed neither: fitted alone)."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    group = bpy.data.collections.new("Protos")
    for k, (name, add) in enumerate(ADDS.items()):
        add()
        obj = bpy.context.object
        obj.name = name
        obj.location = (k - 2.0, 0, 0)
        scene.collection.objects.unlink(obj)
        group.objects.link(obj)
    for i in range(count + 2):
        empty = bpy.data.objects.new(f"Set{i:02d}", None)
        empty.instance_type, empty.instance_collection = "COLLECTION", group
        empty.location = (rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-1, 1))
        empty.rotation_euler = rng.uniform(-np.pi, np.pi, 3).tolist()
        empty.scale = [float(rng.uniform(0.4, 1.2))] * 3
        if i == count:
            empty.scale = (-0.8, 0.8, 0.8)
        elif i == count + 1:
            empty.scale = (1.0, 0.6, 1.3)
        scene.collection.objects.link(empty)
    look_at(scene, (0, -3, 14), (0, 0, 0), size=(160, 120))
    bpy.context.view_layer.update()
    return scene


def test_instances_are_placed_as_they_would_be_fitted_alone(empty_scene, rng, monkeypatch):
    scene = scatter(rng)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    fitted = []
    real = meshes._run_job
    monkeypatch.setattr(meshes, "_run_job", lambda *a: fitted.append(a[2]) or real(*a))
    inventory = scene_instances(scene, depsgraph)
    found = {o.name: o for o in recognise_scene(scene, depsgraph, inventory=inventory)}
    # Only the mirrored and the stretched instances are fitted, each on its own.
    assert len(fitted) == 2 * len(ADDS)
    kinds = set()
    for inst in inventory.instances:
        verts, tris = inventory.meshes[inst.key]
        alone = recognise_mesh(verts, tris, inst.matrix)
        placed = found[inst.name]
        assert type(alone.shape) is type(placed.shape), inst.name
        kinds.add(type(alone.shape).__name__)
        singular = np.linalg.svd(inst.matrix[:3, :3], compute_uv=False)
        spread = singular[0] - singular[-1]
        # The same solid: the distances to it from points about it agree (two fits of
        # single-precision vertices: apart by their rounding, ~1e-7 of the size).
        centre, radius = alone.shape.bounding_sphere()
        points = centre + radius * rng.uniform(-1.5, 1.5, (300, 3))
        gap = np.abs(alone.shape.distance(points) - placed.shape.distance(points)).max()
        assert gap <= 2 * spread * radius + 1e-7 * radius, (inst.name, gap)
        # Its deviation bounds how far the instance's mesh lies from it (at the vertices
        # and the faces' centroids), and is the mesh's own alone to rounding.
        world = verts @ inst.matrix[:3, :3].T + inst.matrix[:3, 3]
        on = np.concatenate([world, world[tris].mean(axis=1)])
        far = placed.shape.distance(on).max()
        b = placed.deviation
        assert far <= max(b.surface, b.outside) * (1 + 1e-9) + 1e-12, (inst.name, far, b)
        for key in ("surface", "outside", "normal_deg"):
            mine, bound = getattr(alone.deviation, key), getattr(b, key)
            turn = np.degrees(4 * spread / singular[-1])
            loose = turn if key == "normal_deg" else 4 * spread * radius + 1e-7 * radius
            assert abs(bound - mine) <= 1e-6 * mine + loose + 1e-12, (inst.name, key, mine, bound)
        # The mesh's structure is its own (the instance's names aside); a pole's axis mapped.
        mine = {k: v for k, v in placed.detail.items() if k in alone.detail}
        if "axis" in mine:
            assert np.allclose(mine.pop("axis"), alone.detail["axis"], atol=1e-9), inst.name
        assert mine == {k: v for k, v in alone.detail.items() if k != "axis"}, inst.name
    assert {"Sphere", "Box", "Cylinder", "Cone", "Disc", "Ellipsoid"} <= kinds


def nearest(scene, rays, inventory, names, engine, **how):
    layer = bpy.context.view_layer
    return run_steps(engine(scene, layer, rays, names, inventory, **how))


def assert_same_hits(a, b, rays, within: float = 2e-3) -> None:
    """Two casters' hits per ray: the same object on all but a few rays (a grazing ray,
    rounded apart), the same points and normals to single precision."""
    names_a = np.array([x or "" for x in a.name])
    names_b = np.array([x or "" for x in b.name])
    differ = names_a != names_b
    assert differ.mean() <= within, (differ.sum(), len(differ))
    both = (names_a != "") & ~differ
    assert both.sum() > 0.1 * len(rays)
    gap = np.linalg.norm(a.point[both] - b.point[both], axis=1)
    assert gap.max() < 1e-4, gap.max()
    turn = np.einsum("ki,ki->k", a.normal[both], b.normal[both])
    assert turn.min() > 1 - 1e-4, turn.min()


@pytest.mark.parametrize("rays_of", ["camera", "ray list"])
def test_instances_cast_in_their_own_space_hit_what_realized_ones_do(empty_scene, rng, rays_of):
    """The tree per prototype against the Raycast node over the realized instances and
    Scene.ray_cast itself: the same object hit, the same points and normals (mirrored and
    stretched instances among them), on camera rays and on a list of rays from one
    point (no frame: the pairs come from the analytic pass's own culling)."""
    scene = scatter(rng)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    inventory = scene_instances(scene, depsgraph)
    names = [inst.name for inst in inventory.instances]
    if rays_of == "camera":
        rays = camera_rays(scene, stride=2)
    else:
        target = rng.uniform(-4, 4, (4000, 3)) * [1, 1, 0.3]
        rays = make_rays(np.broadcast_to([0.5, -2.0, 9.0], target.shape), target - [0.5, -2, 9])
    own = nearest(scene, rays, inventory, names, nodes_ray_cast, realize=False)
    realized = nearest(scene, rays, inventory, names, nodes_ray_cast, realize=True)
    assert_same_hits(own, realized, rays)
    sample = np.sort(rng.choice(len(rays), 1500, replace=False))
    picked = make_rays(rays.origins[sample], rays.directions[sample])
    truth = nearest(scene, picked, inventory, names, iter_scene_ray_cast)
    mine = nearest(scene, picked, inventory, names, nodes_ray_cast, realize=False)
    assert_same_hits(mine, truth, picked)
    # The mirrored and the stretched instances are hit too.
    hit = {x for x in own.name if x}
    for odd in ("Set40", "Set41"):
        assert any(n.startswith(odd) for n in hit), odd


def test_a_scatter_under_a_camera_chooses_by_cost_and_keeps_the_verdict(empty_scene, rng):
    """The default (``realize`` None) takes a route by the triangles and pairs it would
    cast; whichever it takes, the hits are the routes' own."""
    scene = scatter(rng, count=12)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    inventory = scene_instances(scene, depsgraph)
    names = [inst.name for inst in inventory.instances]
    rays = camera_rays(scene, stride=4)
    chosen = nearest(scene, rays, inventory, names, nodes_ray_cast)
    own = nearest(scene, rays, inventory, names, nodes_ray_cast, realize=False)
    assert_same_hits(chosen, own, rays, within=1e-3)


def test_a_shared_mesh_that_is_no_primitive_is_refused_once(empty_scene, rng, monkeypatch):
    """Linked duplicates of a torus, turned and scaled uniformly, get the reason it gets
    alone without being recognised again; one stretched is recognised on its own."""
    bpy.ops.mesh.primitive_torus_add()
    first = bpy.context.object
    objects = [first]
    for k in range(60):
        obj = bpy.data.objects.new(f"Torus.{k:02d}", first.data)
        bpy.context.scene.collection.objects.link(obj)
        obj.location = rng.uniform(-9, 9, 3).tolist()
        obj.rotation_euler = rng.uniform(-np.pi, np.pi, 3).tolist()
        obj.scale = [float(rng.uniform(0.3, 2.0))] * 3
        objects.append(obj)
    objects[-1].scale = (1.0, 1.7, 0.6)
    bpy.context.view_layer.update()
    alone_calls = []
    real = meshes.recognise_mesh
    monkeypatch.setattr(meshes, "recognise_mesh", lambda *a: alone_calls.append(1) or real(*a))
    depsgraph = bpy.context.evaluated_depsgraph_get()
    found = {o.name: o for o in recognise_scene(bpy.context.scene, depsgraph)}
    assert len(alone_calls) == 1  # the stretched one
    monkeypatch.undo()
    for obj in objects:
        verts, tris = evaluated_arrays(obj, depsgraph)
        alone = recognise_mesh(verts, tris, np.array(obj.matrix_world))
        assert alone.shape is None and found[obj.name].shape is None
        assert found[obj.name].reason == alone.reason, obj.name


def test_the_balls_stretch_bounds_the_largest_singular_value(rng):
    """The instances' balls grow by a bound on each matrix's largest stretch, worked
    without an SVD each: never below numpy's SVD, equal to it on similarities."""
    from addon.blender.engines.instanced import largest_stretch

    lin = rng.standard_normal((20_000, 3, 3))
    lin[:10] = np.diag([1e-3, 1.0, 1e3])  # far from a similarity
    largest = np.linalg.svd(lin, compute_uv=False)[:, 0]
    bound = largest_stretch(lin)
    assert np.all(bound >= largest)
    assert np.all(bound <= largest * np.sqrt(3))  # q + 2p: at most sqrt(3) times
    turns = (
        np.linalg.qr(rng.standard_normal((2000, 3, 3)))[0]
        * rng.uniform(1e-3, 1e3, 2000)[:, None, None]
    )
    exact = np.linalg.svd(turns, compute_uv=False)[:, 0]
    assert np.allclose(largest_stretch(turns), exact, rtol=1e-11, atol=0)


def test_own_space_rays_and_box_entries_are_the_plain_arithmetics(rng):
    """The own-space route maps each pair's ray by its instance's inverse an entry at a
    time and finds where it enters the mesh's box a coordinate at a time (not through
    (k, 4, 4) and (k, 3) temporaries): the matrix products numpy makes, and the entry a
    ray's slabs give one by one, rays along the box's faces and from inside included."""
    from addon.blender.engines.instanced import _mapped, box_entry

    m = rng.standard_normal((50, 4, 4))
    m[:, 3] = (0, 0, 0, 1)
    i = rng.integers(0, 50, 3000)
    v = rng.standard_normal((3, 3000))
    expect = np.einsum("kij,jk->ki", m[i, :3, :3], v)
    assert np.allclose(_mapped(m, i, v, 0.0), expect, rtol=1e-13, atol=1e-13)
    assert np.allclose(_mapped(m, i, v, 1.0), expect + m[i, :3, 3], rtol=1e-13, atol=1e-13)
    shared = v[:, :1]  # one vector for all: a perspective camera's origin
    assert np.allclose(_mapped(m, i, shared, 1.0)[7], m[i[7], :3, :3] @ v[:, 0] + m[i[7], :3, 3])

    lo, hi = np.array([-1.0, -2.0, -0.5]), np.array([1.0, 2.0, 0.5])
    o = rng.uniform(-4, 4, (4000, 3))
    d = rng.standard_normal((4000, 3))
    d[:400, 0] = 0.0  # along the x slab: all of t or none
    o[400:800] = rng.uniform(-0.4, 0.4, (400, 3))  # from inside
    t_max = rng.uniform(0.5, 20, 4000)
    got = box_entry(o, d, lo, hi, t_max)

    def plain(o, d, t_max):
        near, far = -np.inf, np.inf
        for a in range(3):
            if d[a] == 0:
                if not lo[a] <= o[a] <= hi[a]:
                    return np.inf
                continue
            ta, tb = (lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]
            near, far = max(near, min(ta, tb)), min(far, max(ta, tb))
        return max(near, 0.0) if near <= far and far >= 0 and near <= t_max else np.inf

    expect = np.array([plain(*args) for args in zip(o, d, t_max, strict=True)])
    assert np.array_equal(got, expect)
    assert np.isfinite(got[:400]).any() and np.isinf(got[:400]).any()
    assert (got[400:800] == 0).all()


def geometry_scatter(scales: np.ndarray, ball: bool = False) -> bpy.types.Scene:
    """A Geometry Nodes scatter of geometry (Object Info with As Instance off: its
    instances name the instancer, which has no mesh of its own to ask): a cube (or a UV
    sphere, ``ball``) on a row of points, each scaled by its row of ``scales`` (a mirrored
    or stretched one among them), the prototype out of the render."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    if ball:
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, segments=32, ring_count=16)
    else:
        bpy.ops.mesh.primitive_cube_add(size=1.0)
    proto = bpy.context.object
    proto.name, proto.hide_render = "Proto", True
    proto.hide_set(True)
    n = len(scales)
    points = bpy.data.meshes.new("Points")
    points.vertices.add(n)
    at = np.stack([np.linspace(-0.4, 0.4, n) * (n - 1), np.zeros(n), np.zeros(n)], axis=1)
    points.attributes["position"].data.foreach_set("vector", at.ravel())
    points.attributes.new("scl", "FLOAT_VECTOR", "POINT")
    points.attributes["scl"].data.foreach_set("vector", np.asarray(scales, float).ravel())
    holder = bpy.data.objects.new("Scatter", points)
    scene.collection.objects.link(holder)
    group = bpy.data.node_groups.new("scatter", "GeometryNodeTree")
    group.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes, links = group.nodes, group.links
    given, out = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    info = nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value, info.transform_space = proto, "ORIGINAL"
    scale = nodes.new("GeometryNodeInputNamedAttribute")
    scale.data_type, scale.inputs["Name"].default_value = "FLOAT_VECTOR", "scl"
    place = nodes.new("GeometryNodeInstanceOnPoints")
    links.new(given.outputs[0], place.inputs["Points"])
    links.new(info.outputs["Geometry"], place.inputs["Instance"])
    links.new(scale.outputs["Attribute"], place.inputs["Scale"])
    links.new(place.outputs[0], out.inputs[0])
    holder.modifiers.new("Scatter", "NODES").node_group = group
    away = (0.4 * (n - 1) + 0.5) / 0.36  # the row fills the frame's width (a 50 mm lens)
    look_at(scene, tuple(np.array([0.15, -0.8, 0.6]) * away), (0, 0, 0), size=(160, 120))
    bpy.context.view_layer.update()
    return scene


def test_mirrored_geometry_instances_keep_outward_normals_on_the_realized_route(
    empty_scene, monkeypatch
):
    """A node tree's geometry instanced with mirrored scales: the realized instances'
    normals, turned as this Blender turns mirrored windings (found on a hit of the
    prototype's own mesh, there being no object to ask), are the own-space route's."""
    from addon.blender.engines import bvh

    monkeypatch.setattr(bvh, "KEEPS_WINDING", {})  # found here, not by an earlier test
    s = 0.55
    scales = np.array([[s, s, s], [-s, s, s], [s, -s, -s], [s, s, s], [-s, -s, -s]])
    scene = geometry_scatter(scales)
    inventory = scene_instances(scene, bpy.context.evaluated_depsgraph_get())
    assert {inst.source for inst in inventory.instances} == {"Scatter"}
    names = [inst.name for inst in inventory.instances]
    rays = camera_rays(scene)
    realized = nearest(scene, rays, inventory, names, nodes_ray_cast, realize=True)
    own = nearest(scene, rays, inventory, names, nodes_ray_cast, realize=False)
    assert_same_hits(realized, own, rays)
    # The own-space route's normals point out of the cubes (away from their centres).
    hit = np.array([x is not None for x in own.name])
    centres = np.array(
        [inventory.instances[names.index(x)].matrix[:3, 3] for x in np.array(own.name)[hit]]
    )
    assert np.all(np.einsum("ki,ki->k", own.normal[hit], own.point[hit] - centres) > 0)


def test_stretched_geometry_instances_get_face_normals_from_scene_ray_cast(
    empty_scene, monkeypatch
):
    """Scene.ray_cast's normals on a node tree's geometry under a non-uniform scale are
    mapped back to the faces' (this Blender's convention found on a hit of the
    prototype's own mesh, there being no object to ask): the own-space route's normals."""
    from addon.blender.engines import ray_cast

    monkeypatch.setattr(ray_cast, "CONVENTION", {})
    scales = np.array([[0.5, 0.5, 0.5], [0.3, 0.7, 1.1], [0.6, 0.3, 0.5]])
    scene = geometry_scatter(scales, ball=True)  # a ball's normals show the mapping
    inventory = scene_instances(scene, bpy.context.evaluated_depsgraph_get())
    names = [inst.name for inst in inventory.instances]
    rays = camera_rays(scene, stride=2)
    truth = nearest(scene, rays, inventory, names, iter_scene_ray_cast)
    own = nearest(scene, rays, inventory, names, nodes_ray_cast, realize=False)
    assert_same_hits(truth, own, rays)
