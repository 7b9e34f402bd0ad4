"""Instances, by every route Blender makes them (Geometry Nodes Instance on Points, an
instanced collection, hair particles rendering an object, vertex instancing, geometry a
node tree makes), modelled under their own matrices: checked against Blender's own
Workbench render of the same camera, with both engines, and the coverage each verdict
states against the share of rendered pixels that lie on primitives."""

from __future__ import annotations

import json

import bpy
import numpy as np
import pytest
from helpers.cli import run_cli
from helpers.scenes import look_at
from helpers.workbench import mismatch, render_colours, render_mask

from addon.blender.files import open_blend, quiet, save_copy
from addon.blender.snapshot import read_png

SIZE = (120, 90)
GREEN, RED = (0.0, 1.0, 0.0, 1.0), (1.0, 0.0, 0.0, 1.0)  # primitives, the rest


def paint(obj: bpy.types.Object, colour: tuple) -> None:
    """A material of this viewport colour on the object's mesh (its instances show it)."""
    material = bpy.data.materials.new(f"{obj.name} colour")
    material.diffuse_color = colour
    obj.data.materials.append(material)


def fresh() -> bpy.types.Scene:
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def node_group(name: str) -> bpy.types.NodeTree:
    group = bpy.data.node_groups.new(name, "GeometryNodeTree")
    group.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    return group


def away(obj: bpy.types.Object) -> bpy.types.Object:
    """A prototype out of the render and of the viewport: only its instances show."""
    obj.hide_render = True
    obj.hide_set(True)
    return obj


def scatter_scene(flipped_at: int | None) -> None:
    """A Geometry Nodes scatter: the 81 points of a grid each instance a UV sphere of a
    collection of prototypes, Ball, or BallFlipped (every face turned inward) at point
    ``flipped_at``."""
    scene = fresh()
    protos = bpy.data.collections.new("Protos")
    for name in ("Ball", "BallFlipped"):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.25, segments=32, ring_count=16)
        ball = away(bpy.context.object)
        ball.name = name
        if name == "BallFlipped":
            ball.data.flip_normals()
        scene.collection.objects.unlink(ball)
        protos.objects.link(ball)
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=8, y_subdivisions=8, size=5)
    grid = bpy.context.object
    nodes, links, place = picking_scatter(grid, protos)
    pick = nodes.new("FunctionNodeCompare")
    pick.data_type, pick.operation = "INT", "EQUAL"
    pick.inputs["B"].default_value = -1 if flipped_at is None else flipped_at
    links.new(nodes.new("GeometryNodeInputIndex").outputs[0], pick.inputs["A"])
    links.new(pick.outputs[0], place.inputs["Instance Index"])
    look_at(scene, (0, -1.5, 9), (0, 0, 0), size=SIZE)


def picking_scatter(grid: bpy.types.Object, protos: bpy.types.Collection) -> tuple:
    """``grid`` named Scatter, a Geometry Nodes Instance on Points of the children of
    ``protos``, each point picking one by the Instance Index the caller links into the
    node it returns: (nodes, links, the Instance on Points node)."""
    grid.name = "Scatter"
    group = node_group("scatter")
    nodes, links = group.nodes, group.links
    given, out = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    info = nodes.new("GeometryNodeCollectionInfo")
    info.inputs["Collection"].default_value = protos
    info.inputs["Separate Children"].default_value = True
    info.inputs["Reset Children"].default_value = True
    place = nodes.new("GeometryNodeInstanceOnPoints")
    place.inputs["Pick Instance"].default_value = True
    links.new(given.outputs[0], place.inputs["Points"])
    links.new(info.outputs[0], place.inputs["Instance"])
    links.new(place.outputs[0], out.inputs[0])
    grid.modifiers.new("Scatter", "NODES").node_group = group
    return nodes, links, place


def collection_scene() -> None:
    """A collection of a UV sphere (a primitive) and Suzanne (none), instanced twice, once
    scaled unevenly; a cube beside them."""
    scene = fresh()
    group = bpy.data.collections.new("Group")
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.7, location=(-0.8, 0, 0))
    sphere = bpy.context.object
    bpy.ops.mesh.primitive_monkey_add(size=1.2, location=(0.9, 0, 0))
    monkey = bpy.context.object
    for obj, colour in ((sphere, GREEN), (monkey, RED)):
        paint(obj, colour)
        scene.collection.objects.unlink(obj)
        group.objects.link(obj)
    for i, (loc, scale) in enumerate((((0, 0, 1.2), (1, 1, 1)), ((0, 0, -1.2), (1.3, 0.8, 1)))):
        empty = bpy.data.objects.new(f"Set{i}", None)
        empty.instance_type, empty.instance_collection = "COLLECTION", group
        empty.location, empty.scale, empty.rotation_euler = loc, scale, (0.2, 0.1 * i, 0.3)
        scene.collection.objects.link(empty)
    bpy.ops.mesh.primitive_cube_add(size=1, location=(2.6, 0.5, 0))
    paint(bpy.context.object, GREEN)
    look_at(scene, (1, -8, 2), (0.3, 0, 0), size=SIZE)


def particles_scene() -> None:
    """Hair particles rendering an ico sphere over an emitter whose Show Emitter is off
    for renders, and a box behind it that the render shows through it."""
    scene = fresh()
    bpy.ops.mesh.primitive_ico_sphere_add(radius=0.2, subdivisions=3, location=(0, 0, -30))
    pebble = away(bpy.context.object)
    pebble.name = "Pebble"
    bpy.ops.mesh.primitive_plane_add(size=3)
    emitter = bpy.context.object
    emitter.name = "Lawn"
    system = emitter.modifiers.new("Hair", "PARTICLE_SYSTEM").particle_system
    settings = system.settings
    settings.type, settings.count, settings.hair_length = "HAIR", 40, 0.5
    settings.render_type, settings.instance_object = "OBJECT", pebble
    settings.particle_size = 1.0
    emitter.show_instancer_for_render = False
    bpy.ops.mesh.primitive_cube_add(size=4, location=(0, 0, -3))
    look_at(scene, (1, -3, 6), (0, 0, 0), size=SIZE)


def vertices_scene() -> None:
    """A cube instanced on the vertices of a cage that is not rendered itself."""
    scene = fresh()
    bpy.ops.mesh.primitive_ico_sphere_add(radius=1.5, subdivisions=1)
    cage = bpy.context.object
    cage.name = "Cage"
    cage.instance_type, cage.show_instancer_for_render = "VERTS", False
    cage.show_instancer_for_viewport = False
    bpy.ops.mesh.primitive_cube_add(size=0.4)
    cube = bpy.context.object
    cube.name = "Knob"
    cube.parent = cage
    look_at(scene, (2, -6, 3), (0, 0, 0), size=SIZE)


def tree_on_grid(name: str, cuts: int, size: float) -> tuple:
    """A fresh scene's grid ``name`` (``cuts`` subdivisions a side) with a node tree of
    its own as a Nodes modifier: (scene, nodes, links, group input, group output)."""
    scene = fresh()
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=cuts, y_subdivisions=cuts, size=size)
    grid = bpy.context.object
    grid.name = name
    group = node_group(name.lower())
    grid.modifiers.new(name, "NODES").node_group = group
    nodes = group.nodes
    return scene, nodes, group.links, nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")


def node_made_scene() -> None:
    """A node tree making cones and ico spheres of its own (no object instanced)."""
    scene, nodes, links, given, out = tree_on_grid("Maker", 3, 3)
    join = nodes.new("GeometryNodeJoinGeometry")
    for k, kind in enumerate(("GeometryNodeMeshCone", "GeometryNodeMeshIcoSphere")):
        shape = nodes.new(kind)
        if kind.endswith("Cone"):
            shape.inputs["Vertices"].default_value = 32
            shape.inputs["Radius Bottom"].default_value = 0.4
            shape.inputs["Depth"].default_value = 0.8
        else:
            shape.inputs["Radius"].default_value = 0.3
            shape.inputs["Subdivisions"].default_value = 3
        move = nodes.new("GeometryNodeTranslateInstances")
        place = nodes.new("GeometryNodeInstanceOnPoints")
        links.new(given.outputs[0], place.inputs["Points"])
        links.new(shape.outputs["Mesh"], place.inputs["Instance"])
        links.new(place.outputs[0], move.inputs["Instances"])
        move.inputs["Translation"].default_value = (0, 0, 0.6 * k)
        links.new(move.outputs[0], join.inputs[0])
    links.new(join.outputs[0], out.inputs[0])
    look_at(scene, (2, -6, 5), (0, 0, 0.3), size=SIZE)


SCENES = {
    "scatter": lambda: scatter_scene(None),
    "collection": collection_scene,
    "particles": particles_scene,
    "vertices": vertices_scene,
    "node-made": node_made_scene,
}


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    """Each scene built, saved, rendered by Workbench, and validated by both engines:
    name -> (render mask, colour render, {engine: report})."""
    tmp = tmp_path_factory.mktemp("instances")
    out = {}
    for name, build in SCENES.items():
        build()
        path = tmp / f"{name}.blend"
        save_copy(path)
        scene = bpy.context.scene
        mask, colours = render_mask(scene), render_colours(scene)
        reports = {}
        for engine in ("bvh", "ray_cast"):
            report = tmp / f"{name}-{engine}.json"
            done = run_cli("validate", path, "--report", report, "--compare", engine,
                           "--images", tmp / f"{name}-{engine}", "--quiet")  # fmt: skip
            assert done.returncode == 0, (name, engine, done.stderr)
            reports[engine] = json.loads(report.read_text())
            reports[engine]["_dir"] = str(tmp)
        out[name] = (mask, colours, reports)
    return out


@pytest.mark.parametrize("name", list(SCENES))
def test_instances_are_checked_as_the_render_shows_them_by_both_engines(validated, name):
    mask, colours, reports = validated[name]
    a, b = reports["bvh"]["summary"], reports["ray_cast"]["summary"]
    n = a["rays"]
    for key in ("ray_cast_hits", "disagreements", "silhouette", "occluded", "flipped"):
        assert abs(a[key] - b[key]) <= 0.001 * n, (key, a[key], b[key])
    assert a["passed"] and b["passed"], (a["failures"], b["failures"])
    rendered = int(mask.sum())
    assert rendered > 300, rendered  # the instances are in the picture
    # The render's primitives (green) and the rest (red): the objects' own colours.
    green = (colours[..., 1] > 0.5) & (colours[..., 0] < 0.5) & (colours[..., 3] > 0.5)
    red = (colours[..., 0] > 0.5) & (colours[..., 1] < 0.5) & (colours[..., 3] > 0.5)
    if not red.any():  # everything white: every surface is a primitive
        green = mask
    for report in reports.values():
        folder = f"{report['_dir']}/{name}-{report['compare']}"
        ours = read_png(f"{folder}/{name}/hit_mask.png")[::-1, :, 0] > 0.5
        # Where the render shows a primitive the analytic rays hit it, and nowhere else
        # but behind what is not one.
        differ, away_from_edges = mismatch(ours & ~red, green)
        assert away_from_edges <= 0.005 * rendered, (name, differ, away_from_edges)
        # The coverage: the share of the rays Blender stops on that lie on primitives.
        cov = report["summary"]["coverage"]
        truth = green.sum() / max(int((green | red).sum()), 1)
        assert abs(cov["share"] - truth) <= 0.01, (name, cov, truth)


def test_a_scatter_names_its_instances_and_groups_them_by_prototype(validated):
    report = validated["scatter"][2]["bvh"]
    groups = {g["prototype"]: g for g in report["instances"]}
    assert set(groups) == {"Scatter / Ball"} and groups["Scatter / Ball"]["count"] == 81
    assert groups["Scatter / Ball"]["kinds"] == {"sphere": 81}  # a 9 x 9 grid's points
    assert report["summary"]["coverage"]["share"] >= 0.99
    assert not [o for o in report["objects"] if o["name"].startswith("Scatter")]  # no own mesh
    named = {r["ray_cast"]["object"] for r in report["rays"] if r["ray_cast"]}
    assert all(name.startswith("Scatter / Ball #") for name in named), named


def test_a_collection_instances_non_primitives_count_against_its_coverage(validated):
    report = validated["collection"][2]["bvh"]
    cov = report["summary"]["coverage"]
    assert 0.3 < cov["share"] < 0.9
    causes = {c["object"]: c for c in cov["causes"]}
    assert set(causes) == {"Set0 / Suzanne #0", "Set1 / Suzanne #0"}, causes
    assert all("not a sphere" in c["reason"] for c in causes.values())
    kinds = {g["prototype"]: g["kinds"] for g in report["instances"]}
    assert kinds["Set1 / Sphere"] == {"ellipsoid": 1}  # scaled unevenly by its instance


def test_the_emitter_the_render_hides_is_not_checked_and_rays_pass_it(validated):
    report = validated["particles"][2]["ray_cast"]
    lawn = next(o for o in report["objects"] if o["name"] == "Lawn")
    assert lawn["params"] is None and "Show Emitter" in lawn["reason"]
    cube = next(o for o in report["objects"] if o["name"] == "Cube")
    assert cube["ray_cast_hits"] > 100  # seen through the emitter, as the render sees it
    assert report["instances"][0]["count"] == 40


@pytest.mark.parametrize("flipped_at", [17])
def test_one_flipped_instance_of_a_scatter_fails_naming_it(tmp_path, flipped_at):
    scatter_scene(flipped_at)
    path = tmp_path / "scatter.blend"
    save_copy(path)
    for engine in ("bvh", "ray_cast"):
        done = run_cli("validate", path, "--report", tmp_path / f"{engine}.json",
                       "--compare", engine)  # fmt: skip
        assert done.returncode == 1, done.stderr
        report = json.loads((tmp_path / f"{engine}.json").read_text())
        groups = {g["prototype"]: g for g in report["instances"]}
        bad = groups["Scatter / BallFlipped"]
        assert bad["count"] == 1 and bad["flipped"] > 0
        assert [e["name"] for e in bad["named"]] == ["Scatter / BallFlipped #0"]
        assert groups["Scatter / Ball"]["disagreements"] == 0
        flipped = {r["ray_cast"]["object"] for r in report["rays"] if r["status"] == "disagree"}
        assert flipped == {"Scatter / BallFlipped #0"}


def test_instances_leave_the_file_as_it_was(validated, tmp_path):
    """The temporary prototypes and instance points the bvh engine makes are gone."""
    collection_scene()
    path = tmp_path / "c.blend"
    save_copy(path)
    done = run_cli(
        "validate", path, "--report", tmp_path / "r.json", "--save", tmp_path / "s.blend"
    )
    assert done.returncode == 0, done.stderr
    open_blend(tmp_path / "s.blend")
    assert not [o for o in bpy.data.objects if "Analytic Raycast (temporary)" in o.name]
    assert not [m for m in bpy.data.meshes if "Analytic Raycast (temporary)" in m.name]
    assert np.isfinite(len(bpy.data.objects))


def test_instances_at_one_place_keep_their_own_names_across_frames():
    """Two collection instances at one place (the same mesh under the same matrix: one
    recognition for both) and a third elsewhere: each instance's primitive carries its
    own name, the coinciding two are two primitives, and recognising the scene again
    with the same memo (a later frame) renames none of the earlier frame's."""
    from addon.blender.recognise import recognise_scene

    scene = fresh()
    balls = bpy.data.collections.new("Balls")
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, segments=32, ring_count=16)
    ball = bpy.context.object
    scene.collection.objects.unlink(ball)
    balls.objects.link(ball)
    for name, at in (("A", (0, 0, 0)), ("B", (0, 0, 0)), ("C", (2, 0, 0))):
        empty = bpy.data.objects.new(name, None)
        empty.instance_type, empty.instance_collection = "COLLECTION", balls
        empty.location = at
        scene.collection.objects.link(empty)
    bpy.context.view_layer.update()
    memo: dict = {}
    frames = []
    for _ in range(2):
        depsgraph = bpy.context.evaluated_depsgraph_get()
        found = [o for o in recognise_scene(scene, depsgraph, memo=memo) if o.shape is not None]
        frames.append(found)
        assert len(found) == 3
        assert all(o.shape.name == o.name for o in found)
        assert len({id(o.shape) for o in found}) == 3
        centres = sorted(tuple(np.round(o.shape.center, 6)) for o in found)
        assert centres == [(0, 0, 0), (0, 0, 0), (2, 0, 0)]
    assert all(o.shape.name == o.name for o in frames[0])  # the first frame's as they were


def linked_pair(scene: bpy.types.Scene) -> tuple:
    """A collection Protos (not the scene's) of two objects sharing one UV sphere's mesh,
    First and Second, out of the render and the viewport: (protos, first, second)."""
    protos = bpy.data.collections.new("Protos")
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.2, segments=12, ring_count=6)
    first = away(bpy.context.object)
    first.name = "First"
    second = first.copy()  # the same mesh
    second.name = "Second"
    scene.collection.objects.unlink(first)
    for obj in (first, second):
        protos.objects.link(obj)
    return protos, first, second


def test_the_inventory_reads_each_instance_as_the_depsgraph_yields_it():
    """Linked duplicates (two objects, one mesh) instanced by Geometry Nodes, which yields
    every instance through one temporary object, and by an instanced collection, scaled
    and turned: each instance's source, prototype and matrix (bit for bit) are the ones a
    plain read of each of the depsgraph's instances gives, in the order of their ids."""
    from addon.blender.instances import scene_instances

    scene = fresh()
    protos, first, second = linked_pair(scene)
    second.scale = (1.5, 1.5, 1.5)
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=4, y_subdivisions=3, size=4)
    grid = bpy.context.object
    grid.rotation_euler = (0.3, 0.2, 0.1)
    nodes, links, place = picking_scatter(grid, protos)  # First, Second, First...
    links.new(nodes.new("GeometryNodeInputIndex").outputs[0], place.inputs["Instance Index"])
    empty = bpy.data.objects.new("Set", None)
    empty.instance_type, empty.instance_collection = "COLLECTION", protos
    empty.location, empty.rotation_euler = (0, 0, 3), (0.4, 0, 0.7)
    scene.collection.objects.link(empty)
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()

    plain: dict = {}  # (instancer, source) -> [(persistent id, matrix)]
    for inst in depsgraph.object_instances:
        if inst.is_instance and inst.parent is not None and inst.show_self:
            at = (inst.parent.original.name_full, inst.object.original.name_full)
            matrix = np.array([list(row) for row in inst.matrix_world], dtype=np.float64)
            plain.setdefault(at, []).append((tuple(inst.persistent_id), matrix))
    inventory = scene_instances(scene, depsgraph)
    read: dict = {}
    for inst in inventory.instances:
        read.setdefault((inst.instancer, inst.source), []).append(inst)
    assert sorted(read) == sorted(plain)
    assert {k: len(v) for k, v in plain.items()} == {
        ("Scatter", "First"): 10,
        ("Scatter", "Second"): 10,
        ("Set", "First"): 1,
        ("Set", "Second"): 1,
    }
    for at, members in plain.items():
        members.sort(key=lambda m: m[0])
        got = read[at]
        assert [i.name for i in got] == [f"{at[0]} / {at[1]} #{k}" for k in range(len(got))]
        assert all(i.prototype == f"{at[0]} / {at[1]}" for i in got)
        assert len({i.key for i in got}) == 1
        assert np.array_equal(np.array([i.matrix for i in got]), np.array([m for _, m in members]))
    # the two sources share one mesh, and so one prototype's mesh read once
    assert read[("Scatter", "First")][0].key == read[("Set", "Second")][0].key
    assert len(inventory.meshes) == 1


def test_matrix_values_are_each_matrix_s_values_bit_for_bit():
    """The matrices read at once (a Matrix's storage where Blender lends it, else row by
    row) are each Matrix's float32 values as doubles, row by row, whatever the route."""
    from mathutils import Matrix

    from addon.blender.instances import matrix_values

    rng = np.random.default_rng(3)
    matrices = [Matrix(rng.standard_normal((4, 4)).tolist()) for _ in range(50)]
    matrices.append(Matrix.Translation((1e-30, -0.0, 3e30)) @ Matrix.Rotation(0.3, 4, "X"))
    got = matrix_values(matrices)
    assert got.dtype == np.float64 and got.shape == (51, 4, 4)
    assert np.array_equal(got, np.array([[list(row) for row in m] for m in matrices]))
    assert matrix_values([]).shape == (0, 4, 4)


def made_meshes_scatter() -> bpy.types.Object:
    """A turned, scaled and moved grid named Scatter whose node tree instances, on each
    point, turned and scaled a point's own way, one of two meshes it makes (a cube, a UV
    sphere: a Geometry to Instance picked by the point's index)."""
    fresh()
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=9, y_subdivisions=7, size=6)
    grid = bpy.context.object
    grid.name = "Scatter"
    grid.location, grid.rotation_euler, grid.scale = (
        (0.3, -1.1, 0.7),
        (0.3, 0.2, 0.9),
        (1.3, 0.8, 1.1),
    )
    group = node_group("made")
    nodes, links = group.nodes, group.links
    given, out = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    both = nodes.new("GeometryNodeGeometryToInstance")
    links.new(nodes.new("GeometryNodeMeshCube").outputs[0], both.inputs[0])
    links.new(nodes.new("GeometryNodeMeshUVSphere").outputs[0], both.inputs[0])
    place = nodes.new("GeometryNodeInstanceOnPoints")
    place.inputs["Pick Instance"].default_value = True
    turn = nodes.new("FunctionNodeRandomValue")
    turn.data_type = "FLOAT_VECTOR"
    links.new(given.outputs[0], place.inputs["Points"])
    links.new(both.outputs[0], place.inputs["Instance"])
    links.new(nodes.new("GeometryNodeInputIndex").outputs[0], place.inputs["Instance Index"])
    links.new(turn.outputs[0], place.inputs["Rotation"])
    place.inputs["Scale"].default_value = (0.2, 0.3, 0.25)
    links.new(place.outputs[0], out.inputs[0])
    grid.modifiers.new("Scatter", "NODES").node_group = group
    bpy.context.view_layer.update()
    return grid


def same_inventories(a, b) -> None:
    """Two inventories name, place and mesh every instance alike (keys aside)."""
    assert len(a.instances) == len(b.instances)
    for x, y in zip(a.instances, b.instances, strict=True):
        assert (x.name, x.prototype, x.instancer, x.source) == (
            y.name,
            y.prototype,
            y.instancer,
            y.source,
        )
        assert x.matrix.tobytes() == y.matrix.tobytes()
        for p, q in zip(a.meshes[x.key], b.meshes[y.key], strict=True):
            assert p.tobytes() == q.tobytes()
    assert a.unreadable == b.unreadable == {}


def test_a_node_trees_meshes_read_as_arrays_are_the_depsgraphs_instances():
    """A scatter of two meshes its node tree makes, each instance turned its own way under
    a turned, scaled grid: read as arrays (Blender 5.0 on), the inventory is the one read
    one depsgraph instance at a time, matrices bit for bit (the float64 product rounded
    once differs), names and meshes alike."""
    from addon.blender import node_instances as nodes_read
    from addon.blender.instances import scene_instances

    made_meshes_scatter()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    read = nodes_read.node_instances(bpy.context.scene, depsgraph)
    if bpy.app.version < nodes_read.FROM:
        assert read is None
        return
    assert [len(r.matrices) for r in read] == [40, 40]  # sphere, cube, sphere ...
    assert [len(r.mesh[0]) for r in read] == [482, 8]
    arrays = scene_instances(bpy.context.scene, depsgraph)
    one_by_one = scene_instances(bpy.context.scene, depsgraph, arrays=False)
    same_inventories(arrays, one_by_one)
    assert arrays.instances[0].name == "Scatter / geometry 1 #0"
    assert arrays.instances[-1].name == "Scatter / geometry 2 #39"


def test_instances_the_arrays_do_not_tell_are_read_from_the_depsgraph(monkeypatch):
    """The arrays are read only where they are the whole story: beside an instanced
    collection, and where an object the node tree instances has instances of its own, the
    depsgraph is read; a product that rounds otherwise than Blender's is caught by the
    check. An object instanced as such is read as arrays, as the depsgraph has it."""
    from addon.blender import node_instances as nodes_read
    from addon.blender.instances import scene_instances

    if bpy.app.version < nodes_read.FROM:
        pytest.skip("the arrays are read from Blender 5.0 on")
    grid = made_meshes_scatter()
    scene = bpy.context.scene

    def read():
        return nodes_read.node_instances(scene, bpy.context.evaluated_depsgraph_get())

    assert read() is not None

    def rounded_once(a, t):
        return (np.asarray(a, np.float64) @ np.asarray(t, np.float64)).astype(np.float32)

    with monkeypatch.context() as patch:
        patch.setattr(nodes_read, "product", rounded_once)
        assert read() is None
    empty = bpy.data.objects.new("Set", None)
    group = bpy.data.collections.new("Group")
    bpy.ops.mesh.primitive_cube_add(size=0.5)
    cube = bpy.context.object
    scene.collection.objects.unlink(cube)
    group.objects.link(cube)
    empty.instance_type, empty.instance_collection = "COLLECTION", group
    scene.collection.objects.link(empty)
    bpy.context.view_layer.update()
    assert read() is None
    bpy.data.objects.remove(empty)
    bpy.context.view_layer.update()
    assert read() is not None
    tree = grid.modifiers["Scatter"].node_group
    info = tree.nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = cube
    info.inputs["As Instance"].default_value = True
    tree.links.new(info.outputs["Geometry"], tree.nodes["Instance on Points"].inputs["Instance"])
    bpy.context.view_layer.update()
    assert [r.source.name for r in read()] == ["Cube"]
    depsgraph = bpy.context.evaluated_depsgraph_get()
    arrays = scene_instances(scene, depsgraph)
    same_inventories(arrays, scene_instances(scene, depsgraph, arrays=False))
    assert arrays.instances[-1].name == "Scatter / Cube #79"
    inner = node_group("inner")  # the cube's own instances: nested in the scatter's
    place = inner.nodes.new("GeometryNodeInstanceOnPoints")
    inner.links.new(inner.nodes.new("NodeGroupInput").outputs[0], place.inputs["Points"])
    inner.links.new(inner.nodes.new("GeometryNodeMeshCube").outputs[0], place.inputs["Instance"])
    inner.links.new(place.outputs[0], inner.nodes.new("NodeGroupOutput").inputs[0])
    cube.modifiers.new("Inner", "NODES").node_group = inner
    bpy.context.view_layer.update()
    assert read() is None


def test_a_node_trees_objects_read_as_arrays_are_the_depsgraphs_instances():
    """A scatter of the children of a collection (two objects sharing one mesh, one of
    them scaled, and a sphere with a modifier), picked point by point under a turned
    grid: read as arrays, the inventory is the depsgraph's, matrices bit for bit, each
    instance named for its object and the shared mesh read once."""
    from addon.blender import node_instances as nodes_read
    from addon.blender.instances import scene_instances

    if bpy.app.version < nodes_read.FROM:
        pytest.skip("the arrays are read from Blender 5.0 on")
    scene = fresh()
    protos, first, second = linked_pair(scene)
    second.scale = (1.5, 1.5, 1.5)
    bpy.ops.mesh.primitive_ico_sphere_add(radius=0.3, subdivisions=1)
    third = away(bpy.context.object)
    third.name = "Third"
    third.modifiers.new("Smooth", "SUBSURF").levels = 1
    scene.collection.objects.unlink(third)
    protos.objects.link(third)
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=5, y_subdivisions=4, size=4)
    grid = bpy.context.object
    grid.rotation_euler, grid.location = (0.3, 0.2, 0.1), (0.5, 0, 1)
    nodes, links, place = picking_scatter(grid, protos)  # First, Second, Third, First ...
    links.new(nodes.new("GeometryNodeInputIndex").outputs[0], place.inputs["Instance Index"])
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    read = nodes_read.node_instances(scene, depsgraph)
    assert [(r.source.name, len(r.matrices), len(r.mesh[0])) for r in read] == [
        ("First", 10, 62),
        ("Second", 10, 62),
        ("Third", 10, 62),  # an icosahedron subdivided once: 12 + 30 + 20
    ]
    arrays = scene_instances(scene, depsgraph)
    same_inventories(arrays, scene_instances(scene, depsgraph, arrays=False))
    assert arrays.instances[0].name == "Scatter / First #0"
    assert len(arrays.meshes) == 2


@pytest.mark.parametrize("hidden", ["hide_viewport", "hide_set", "excluded", "collection eye"])
def test_a_scatter_the_viewport_leaves_out_has_no_instances(hidden):
    """A scatter disabled or hidden in the viewport, or in an excluded collection, is not
    evaluated; in a collection hidden in the view layer (its eye) it is, and the depsgraph
    yields its instances, but Scene.ray_cast does not see them: no instances, by either
    reading."""
    from addon.blender.instances import scene_instances

    grid = made_meshes_scatter()
    if hidden == "hide_viewport":
        grid.hide_viewport = True
    elif hidden == "hide_set":
        grid.hide_set(True)
    else:
        box = bpy.data.collections.new("Box")
        bpy.context.scene.collection.children.link(box)
        bpy.context.scene.collection.objects.unlink(grid)
        box.objects.link(grid)
        layer = bpy.context.view_layer.layer_collection.children["Box"]
        if hidden == "excluded":
            layer.exclude = True
        else:
            layer.hide_viewport = True
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    for arrays in (True, False):
        assert scene_instances(bpy.context.scene, depsgraph, arrays).instances == []


def test_distributed_objects_read_as_arrays_are_the_depsgraphs_instances():
    """Points distributed on faces (their "id" attribute: the depsgraph's persistent ids,
    so its order and names) each instancing an object as Object Info's "As Instance"
    gives it (a GeometrySet of one instance of it), under a mirrored, turned host: read
    as arrays, the inventory is the depsgraph's. A curve joined into the tree's output
    (the depsgraph yields it as an instance of its own) leaves the reading to the
    depsgraph."""
    from addon.blender import node_instances as nodes_read
    from addon.blender.instances import scene_instances

    if bpy.app.version < nodes_read.FROM:
        pytest.skip("the arrays are read from Blender 5.0 on")
    scene = fresh()
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.2, segments=16, ring_count=8)
    ball = away(bpy.context.object)
    ball.name = "Ball"
    bpy.ops.mesh.primitive_plane_add(size=4)
    ground = bpy.context.object
    ground.name = "Ground"
    ground.scale, ground.rotation_euler = (-1.0, 1.2, 0.8), (0.2, 0.1, 0.4)
    group = node_group("strewn")
    nodes, links = group.nodes, group.links
    given, out = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    strew = nodes.new("GeometryNodeDistributePointsOnFaces")
    strew.inputs["Density"].default_value = 12.0
    info = nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = ball
    info.inputs["As Instance"].default_value = True
    place = nodes.new("GeometryNodeInstanceOnPoints")
    links.new(given.outputs[0], strew.inputs["Mesh"])
    links.new(strew.outputs["Points"], place.inputs["Points"])
    links.new(strew.outputs["Rotation"], place.inputs["Rotation"])
    links.new(info.outputs["Geometry"], place.inputs["Instance"])
    links.new(place.outputs[0], out.inputs[0])
    ground.modifiers.new("Strewn", "NODES").node_group = group
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    read = nodes_read.node_instances(scene, depsgraph)
    assert read is not None and [r.source.name for r in read] == ["Ball"]
    assert len(read[0].matrices) > 100
    arrays = scene_instances(scene, depsgraph)
    same_inventories(arrays, scene_instances(scene, depsgraph, arrays=False))
    join = nodes.new("GeometryNodeJoinGeometry")
    links.new(place.outputs[0], join.inputs[0])
    links.new(nodes.new("GeometryNodeCurvePrimitiveCircle").outputs[0], join.inputs[0])
    links.new(join.outputs[0], out.inputs[0])
    bpy.context.view_layer.update()
    assert nodes_read.node_instances(scene, bpy.context.evaluated_depsgraph_get()) is None


def both_engines(tmp_path, name: str) -> tuple[dict, dict]:
    """The scene as built, saved and validated by the command line with each engine: both
    run to the end and agree (summary counts within 0.1 % of the rays); their summaries."""
    path = tmp_path / f"{name}.blend"
    save_copy(path)
    summaries = []
    for engine in ("bvh", "ray_cast"):
        report = tmp_path / f"{name}-{engine}.json"
        done = run_cli("validate", path, "--report", report, "--compare", engine, "--quiet")
        assert done.returncode in (0, 1), done.stderr
        assert "Traceback" not in done.stderr and "RuntimeWarning" not in done.stderr
        summaries.append(json.loads(report.read_text())["summary"])
    a, b = summaries
    for key in ("ray_cast_hits", "disagreements"):
        assert abs(a[key] - b[key]) <= 0.001 * a["rays"], (key, a[key], b[key])
    return a, b


def test_instances_scaled_to_nothing_are_checked_by_both_engines(tmp_path):
    """Every fifth instance of a scatter scaled to 0 (a common way to hide one): no
    surface, no inverse. Both engines run to the end and agree; the rest are checked."""
    from addon.blender.engines.instanced import inverses

    grid = made_meshes_scatter()
    nodes, links = (
        grid.modifiers["Scatter"].node_group.nodes,
        grid.modifiers["Scatter"].node_group.links,
    )
    every, at_most, size = (nodes.new("ShaderNodeMath") for _ in range(3))
    every.operation, at_most.operation, size.operation = "MODULO", "MINIMUM", "MULTIPLY"
    every.inputs[1].default_value, at_most.inputs[1].default_value = 5.0, 1.0
    size.inputs[1].default_value = 0.25
    links.new(nodes.new("GeometryNodeInputIndex").outputs[0], every.inputs[0])
    links.new(every.outputs[0], at_most.inputs[0])
    links.new(at_most.outputs[0], size.inputs[0])
    links.new(size.outputs[0], nodes["Instance on Points"].inputs["Scale"])
    look_at(bpy.context.scene, (0.3, -9, 7), (0.3, -1.1, 0.7), size=SIZE)
    for summary in both_engines(tmp_path, "hidden"):
        assert summary["passed"] and summary["ray_cast_hits"] > 1000, summary
    matrices = np.stack([np.eye(4), np.diag([0.0, 0.0, 0.0, 1.0]), np.diag([2.0, 3.0, 4.0, 1.0])])
    inv, flat = inverses(matrices)
    assert flat.tolist() == [False, True, False] and not inv[1].any()
    assert np.array_equal(inv[2], np.linalg.inv(matrices[2]))


def test_an_instance_at_its_instancers_own_matrix_is_told_from_the_instancer(tmp_path):
    """A ground grid kept beside the cubes its node tree puts on its points, one on the
    point at its origin: that instance's matrix is the grid's own. Scene.ray_cast names
    the grid for both; a hit on that cube is the cube's (its own mesh cast alone says
    which), so both engines pass and agree."""
    scene, nodes, links, given, out = tree_on_grid("Ground", 4, 6)
    cube = nodes.new("GeometryNodeMeshCube")
    cube.inputs["Size"].default_value = (0.6, 0.6, 0.6)
    place = nodes.new("GeometryNodeInstanceOnPoints")
    join = nodes.new("GeometryNodeJoinGeometry")
    links.new(given.outputs[0], place.inputs["Points"])
    links.new(cube.outputs[0], place.inputs["Instance"])
    links.new(given.outputs[0], join.inputs[0])
    links.new(place.outputs[0], join.inputs[0])
    links.new(join.outputs[0], out.inputs[0])
    look_at(scene, (5, -6, 5), (0, 0, 0), size=SIZE)
    for summary in both_engines(tmp_path, "ground"):
        assert summary["passed"] and summary["disagreements"] == 0, summary
        assert summary["coverage"]["share"] == 1.0 and summary["ray_cast_hits"] > 1000


def test_an_instanced_collection_holding_a_scatter_is_checked_by_both_engines(tmp_path):
    """A collection holding a scatter object (its own mesh empty: all instances), placed
    by an instancing empty: the scatter's empty mesh is a prototype with nothing to hit.
    Both engines run to the end, pass and agree."""
    grid = made_meshes_scatter()
    scene = bpy.context.scene
    field = bpy.data.collections.new("Field")
    scene.collection.objects.unlink(grid)
    field.objects.link(grid)
    empty = bpy.data.objects.new("Place", None)
    empty.instance_type, empty.instance_collection = "COLLECTION", field
    empty.location = (0.5, 0.2, -0.3)
    scene.collection.objects.link(empty)
    look_at(scene, (0.3, -9, 7), (0.3, -1.1, 0.7), size=SIZE)
    for summary in both_engines(tmp_path, "field"):
        assert summary["passed"] and summary["ray_cast_hits"] > 1000, summary


def test_instances_of_an_object_whose_tree_adds_a_curve_are_checked(tmp_path):
    """A ball whose own node tree joins a curve to it, scattered as an instance: each
    instance is a mesh and a curve of one source at one matrix. Scene.ray_cast hits the
    mesh; both engines check every hit (coverage 1) and agree."""
    scene = fresh()
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.3, segments=16, ring_count=8)
    ball = away(bpy.context.object)
    ball.name = "Ball"
    ring = node_group("ring")
    join = ring.nodes.new("GeometryNodeJoinGeometry")
    ring.links.new(ring.nodes.new("NodeGroupInput").outputs[0], join.inputs[0])
    ring.links.new(ring.nodes.new("GeometryNodeCurvePrimitiveCircle").outputs[0], join.inputs[0])
    ring.links.new(join.outputs[0], ring.nodes.new("NodeGroupOutput").inputs[0])
    ball.modifiers.new("Ring", "NODES").node_group = ring
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=4, y_subdivisions=4, size=4)
    grid = bpy.context.object
    group = node_group("balls")
    info = group.nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = ball
    info.inputs["As Instance"].default_value = True
    place = group.nodes.new("GeometryNodeInstanceOnPoints")
    group.links.new(group.nodes.new("NodeGroupInput").outputs[0], place.inputs["Points"])
    group.links.new(info.outputs["Geometry"], place.inputs["Instance"])
    group.links.new(place.outputs[0], group.nodes.new("NodeGroupOutput").inputs[0])
    grid.modifiers.new("Balls", "NODES").node_group = group
    look_at(scene, (3, -5, 5), (0, 0, 0), size=SIZE)
    for summary in both_engines(tmp_path, "rings"):
        assert summary["passed"] and summary["coverage"]["share"] == 1.0, summary["coverage"]
        assert summary["ray_cast_hits"] > 1000
