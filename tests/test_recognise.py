"""The recogniser on Blender's own primitives under any transform, and on what is not one."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from mathutils import Euler, Matrix

from addon.blender.recognise import recognise_scene

RNG = np.random.default_rng(7)


def world(obj) -> np.ndarray:
    bpy.context.view_layer.update()
    return np.array(obj.matrix_world)


def placed(obj, scale):
    obj.location = RNG.uniform(-50, 50, 3).tolist()
    obj.rotation_euler = Euler(RNG.uniform(-np.pi, np.pi, 3).tolist())
    obj.scale = scale
    return obj


def read(scene):
    return {o.name: o for o in recognise_scene(scene, bpy.context.evaluated_depsgraph_get())}


def snapshot() -> dict:
    """Everything of the user's that recognition must leave alone."""
    state = {}
    for obj in bpy.data.objects:
        state[obj.name] = (tuple(map(tuple, obj.matrix_world)), obj.data.name if obj.data else None)
    for mesh in bpy.data.meshes:
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        state["mesh:" + mesh.name] = co.tobytes()
    state["counts"] = (len(bpy.data.meshes), len(bpy.data.objects), len(bpy.data.collections))
    return state


@pytest.mark.parametrize("fill", ["NGON", "TRIFAN", "NOTHING"])
@pytest.mark.parametrize("segments", [3, 5, 12, 64, 257])
def test_cylinders_of_every_cap_fill_and_vertex_count(empty_scene, fill, segments):
    radius, depth = RNG.uniform(0.2, 3), RNG.uniform(0.5, 6)
    bpy.ops.mesh.primitive_cylinder_add(
        vertices=segments, radius=radius, depth=depth, end_fill_type=fill
    )
    s, sz = RNG.uniform(0.3, 3) * RNG.choice([-1, 1]), RNG.uniform(0.2, 4)
    obj = placed(bpy.context.object, (s, s, sz))
    m = world(obj)
    before = snapshot()
    found = read(empty_scene)[obj.name]
    assert snapshot() == before
    if segments == 4 and fill == "NGON":
        pytest.skip("a square prism is a box")
    assert found.kind == "cylinder", found.reason
    cyl = found.shape
    assert cyl.capped == (fill != "NOTHING")
    assert found.detail == {"mesh": "cylinder", "segments": segments, "fill": fill}
    ends = [m[:3, :3] @ [0, 0, z] + m[:3, 3] for z in (-depth / 2, depth / 2)]
    got = sorted([cyl.c1.tolist(), cyl.c2.tolist()])
    np.testing.assert_allclose(got, sorted(e.tolist() for e in ends), rtol=0, atol=1e-5 * 60)
    assert cyl.radius == pytest.approx(radius * abs(s), rel=2e-6)
    # The deviation is the sagitta of the ring polygon.
    assert found.deviation.surface == pytest.approx(
        radius * abs(s) * (1 - np.cos(np.pi / segments)), rel=1e-4, abs=1e-6
    )
    assert found.deviation.normal_deg == pytest.approx(180 / segments, abs=1e-3)


@pytest.mark.parametrize(
    "kind, res",
    [
        ("uv", (3, 3)),
        ("uv", (8, 5)),
        ("uv", (64, 32)),
        ("uv", (200, 100)),
        ("uv", (512, 256)),  # its first rings lie within the weld tolerance of the poles
        # Fewer segments than six: its poles are the least fanned vertices, not the most.
        ("uv", (3, 12)),
        ("uv", (4, 9)),
        ("uv", (5, 10)),
        ("ico", 1),
        ("ico", 3),
        ("ico", 6),
    ],
)
def test_uv_and_ico_spheres_of_any_resolution(empty_scene, kind, res):
    radius = RNG.uniform(0.2, 5)
    if kind == "uv":
        bpy.ops.mesh.primitive_uv_sphere_add(segments=res[0], ring_count=res[1], radius=radius)
    else:
        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=res, radius=radius)
    s = RNG.uniform(0.2, 4) * RNG.choice([-1, 1])
    obj = placed(bpy.context.object, (s, s, s))  # mirrored sometimes: still a sphere
    m = world(obj)
    found = read(empty_scene)[obj.name]
    assert found.kind == "sphere", found.reason
    np.testing.assert_allclose(found.shape.center, m[:3, 3], atol=1e-5 * 50)
    # Blender's vertices are off the ideal sphere by up to ~1e-5 for a 1-subdivision ico.
    assert found.shape.radius == pytest.approx(radius * abs(s), rel=2e-5)
    assert 0 < found.deviation.surface < found.shape.radius
    if kind == "uv":
        assert (found.detail["segments"], found.detail["rings"]) == res


def test_cubes_under_rotation_nonuniform_scale_and_shear(empty_scene):
    bpy.ops.mesh.primitive_cube_add(size=2)
    plain = placed(bpy.context.object, tuple(RNG.uniform(0.1, 5, 3) * [1, -1, 1]))
    # A child turned under a non-uniformly scaled parent is sheared: still a parallelepiped.
    bpy.ops.object.empty_add()
    parent = bpy.context.object
    parent.scale = (1, 3, 0.5)
    bpy.ops.mesh.primitive_cube_add(size=2)
    sheared = bpy.context.object
    sheared.parent = parent
    sheared.rotation_euler = (0.3, 0.2, 0.7)
    found = read(empty_scene)
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    for obj in (plain, sheared):
        m = world(obj)
        expected = corners @ m[:3, :3].T + m[:3, 3]
        box = found[obj.name].shape
        assert found[obj.name].kind == "box", found[obj.name].reason
        got = box.vertices()
        # Same 8 corners (in some order).
        d = np.linalg.norm(got[:, None] - expected[None], axis=2)
        assert d.min(axis=1).max() < 1e-5 * 100
        assert sorted(d.argmin(axis=1)) == list(range(8))
    assert found["Empty"].kind == "unsupported"


def test_what_is_not_a_primitive_is_named_with_a_reason(empty_scene):
    bpy.ops.mesh.primitive_monkey_add()
    bpy.ops.mesh.primitive_torus_add()
    bpy.ops.mesh.primitive_cube_add()
    bpy.context.object.name = "Subdivided"
    bpy.context.object.modifiers.new("Smooth", "SUBSURF")
    bpy.ops.mesh.primitive_uv_sphere_add()
    bpy.context.object.name = "Ellipsoid"
    bpy.context.object.scale = (1, 1, 1.01)
    bpy.ops.mesh.primitive_cylinder_add()
    bpy.context.object.name = "Elliptic"
    bpy.context.object.scale = (1, 1.5, 1)
    bpy.ops.object.empty_add()
    parent = bpy.context.object
    parent.scale = (1, 3, 1)
    bpy.ops.mesh.primitive_cylinder_add(rotation=(0.5, 0, 0))
    bpy.context.object.name = "Oblique"
    bpy.context.object.parent = parent
    bpy.ops.curve.primitive_bezier_curve_add()
    bpy.context.object.name = "Curve"
    found = read(empty_scene)
    reasons = {name: o.reason for name, o in found.items() if o.kind == "unsupported"}
    assert set(reasons) == {"Suzanne", "Torus", "Subdivided", "Empty", "Curve"}
    assert "not a sphere, ellipsoid, cylinder, cone, box, plane or disc" in reasons["Suzanne"]
    assert "Smooth" in reasons["Subdivided"]
    assert "only mesh objects" in reasons["Curve"]
    assert "empty" in reasons["Empty"]
    # Uneven scales and shears make ellipsoids and elliptic or oblique cylinders.
    assert found["Ellipsoid"].kind == "ellipsoid"
    assert found["Elliptic"].kind == found["Oblique"].kind == "cylinder"
    assert "section" in found["Elliptic"].shape.params()


def test_a_square_prism_is_a_box_and_hidden_objects_are_skipped(empty_scene):
    bpy.ops.mesh.primitive_cylinder_add(vertices=4, end_fill_type="NGON")
    prism = bpy.context.object.name
    bpy.ops.mesh.primitive_cube_add(location=(5, 0, 0))
    bpy.context.object.hide_set(True)
    found = read(empty_scene)
    assert found[prism].kind == "box"
    hidden = next(o for name, o in found.items() if name != prism)
    assert hidden.kind == "unsupported" and "hidden" in hidden.reason


def test_applied_rotation_and_a_mesh_not_centred_on_its_origin(empty_scene):
    bpy.ops.mesh.primitive_cylinder_add(vertices=40, radius=2, depth=3)
    obj = bpy.context.object
    turn = Matrix.Translation((3, -1, 2)) @ Euler((0.4, 1.1, -0.3)).to_matrix().to_4x4()
    obj.data.transform(turn)  # as if the user applied rotation and moved the mesh
    found = read(empty_scene)[obj.name]
    assert found.kind == "cylinder"
    m = np.array(turn)
    ends = sorted((m[:3, :3] @ [0, 0, z] + m[:3, 3]).tolist() for z in (-1.5, 1.5))
    np.testing.assert_allclose(
        sorted([found.shape.c1.tolist(), found.shape.c2.tolist()]), ends, atol=1e-5
    )
    assert found.shape.radius == pytest.approx(2, rel=1e-6)


def gn_primitive(node_type: str, **inputs) -> bpy.types.Object:
    """An object whose evaluated mesh is a Geometry Nodes mesh primitive."""
    mesh = bpy.data.meshes.new(node_type)
    obj = bpy.data.objects.new(node_type, mesh)
    bpy.context.scene.collection.objects.link(obj)
    group = bpy.data.node_groups.new(node_type, "GeometryNodeTree")
    group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    node = group.nodes.new(node_type)
    for key, value in inputs.items():
        if key in node.inputs:
            node.inputs[key].default_value = value
        else:
            setattr(node, key, value)
    out = group.nodes.new("NodeGroupOutput")
    group.links.new(node.outputs["Mesh"], out.inputs[0])
    obj.modifiers.new("Primitive", "NODES").node_group = group
    return obj


def test_solids_on_one_sphere_are_not_spheres(empty_scene):
    """A bevelled cube's 24 vertices lie on one sphere, and so do a cone's base ring and
    apex: neither was built as a sphere."""
    bpy.ops.mesh.primitive_cube_add()
    bpy.context.object.name = "Bevelled"
    bevel = bpy.context.object.modifiers.new("Bevel", "BEVEL")
    bpy.ops.mesh.primitive_cone_add(vertices=32, radius1=1, depth=2, location=(4, 0, 0))
    bpy.context.object.name = "Cone"
    bpy.context.view_layer.update()
    found = read(empty_scene)
    assert bevel.segments == 1  # the default bevel
    assert found["Bevelled"].kind == "unsupported", found["Bevelled"].shape
    assert "neither a UV sphere" in found["Bevelled"].reason
    assert found["Cone"].kind == "cone"  # what it was built as


@pytest.mark.parametrize("fill", ["NGON", "TRIFAN", "NOTHING"])
def test_a_square_prism_is_a_box_whatever_its_cap_fill(empty_scene, fill):
    bpy.ops.mesh.primitive_cylinder_add(vertices=4, end_fill_type=fill, radius=1.5, depth=3)
    obj = placed(bpy.context.object, (1.3, 1.3, 0.7))
    found = read(empty_scene)[obj.name]
    if fill == "NOTHING":  # an open square tube
        assert found.kind == "cylinder", found.reason
        assert not found.shape.capped and found.detail["segments"] == 4
        assert found.deviation.surface == pytest.approx(1.3 * 1.5 * (1 - np.cos(np.pi / 4)))
        return
    assert found.kind == "box", found.reason
    m = world(obj)
    corners = [
        (1.5 * np.cos(a), 1.5 * np.sin(a), z) for a in np.arange(4) * np.pi / 2 for z in (-1.5, 1.5)
    ]
    expected = np.array(corners) @ m[:3, :3].T + m[:3, 3]
    d = np.linalg.norm(found.shape.vertices()[:, None] - expected[None], axis=2)
    assert d.min(axis=1).max() < 1e-4 and sorted(d.argmin(axis=1)) == list(range(8))


@pytest.mark.parametrize("segments", [3, 4, 5, 8])
def test_open_tubes_of_few_sides_are_all_cylinders(empty_scene, segments):
    bpy.ops.mesh.primitive_cylinder_add(vertices=segments, end_fill_type="NOTHING")
    obj = placed(bpy.context.object, (2, 2, 1))
    found = read(empty_scene)[obj.name]
    assert found.kind == "cylinder" and not found.shape.capped, found.reason
    assert found.shape.radius == pytest.approx(2, rel=1e-6)


def test_a_squashed_mesh_stretched_back_is_a_sphere(empty_scene):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.5, segments=32, ring_count=16)
    obj = bpy.context.object
    obj.data.transform(Matrix.Diagonal((1, 1, 0.5, 1)))  # the mesh squashed 2x in z
    obj.scale = (1, 1, 2)  # the object stretched 2x in z: a true sphere in the world
    obj.rotation_euler = (0.3, 0.5, 0.1)
    found = read(empty_scene)[obj.name]
    assert found.kind == "sphere", found.reason
    assert found.shape.radius == pytest.approx(1.5, rel=1e-6)
    assert found.detail["mesh"] == "uv_sphere" and found.detail["segments"] == 32


@pytest.mark.parametrize("modifier", ["EDGE_SPLIT", "TRIANGULATE", "WELD"])
def test_modifiers_that_move_nothing_keep_the_primitive(empty_scene, modifier):
    bpy.ops.mesh.primitive_cylinder_add(vertices=24, radius=0.8, depth=2)
    cyl = placed(bpy.context.object, (1, 1, 1))
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, location=(5, 0, 0))
    sph = bpy.context.object
    bpy.ops.mesh.primitive_cube_add(location=(-5, 0, 0))
    cube = bpy.context.object
    plain = read(empty_scene)
    for obj in (cyl, sph, cube):
        m = obj.modifiers.new("Nothing moves", modifier)
        if modifier == "EDGE_SPLIT":
            m.split_angle = 0.01  # every edge split: the vertices are duplicated
    split = read(empty_scene)
    for obj in (cyl, sph, cube):
        assert split[obj.name].kind == plain[obj.name].kind != "unsupported", split[obj.name].reason
        a, b = plain[obj.name].shape.params(), split[obj.name].shape.params()
        for key in a:
            np.testing.assert_allclose(a[key], b[key], atol=1e-6)


@pytest.mark.parametrize(
    "node, inputs, kind",
    [
        ("GeometryNodeMeshUVSphere", {"Segments": 24, "Rings": 12, "Radius": 1.2}, "sphere"),
        ("GeometryNodeMeshIcoSphere", {"Subdivisions": 3, "Radius": 0.9}, "sphere"),
        (
            "GeometryNodeMeshCylinder",
            {"Vertices": 20, "Side Segments": 3, "Fill Segments": 2, "Radius": 0.7, "Depth": 2.5},
            "cylinder",
        ),
        ("GeometryNodeMeshCylinder", {"Vertices": 16, "fill_type": "TRIANGLE_FAN"}, "cylinder"),
        ("GeometryNodeMeshCylinder", {"Vertices": 12, "fill_type": "NONE"}, "cylinder"),
        ("GeometryNodeMeshCube", {"Vertices X": 3, "Vertices Y": 4, "Vertices Z": 2}, "box"),
    ],
)
def test_geometry_nodes_primitives(empty_scene, node, inputs, kind):
    obj = placed(gn_primitive(node, **inputs), (1.5, 1.5, 1.5))
    found = read(empty_scene)[obj.name]
    assert found.kind == kind, found.reason
    if kind == "cylinder":
        assert found.shape.capped == (inputs.get("fill_type") != "NONE")
        assert found.shape.radius == pytest.approx(1.5 * inputs.get("Radius", 1), rel=1e-5)
        assert found.shape.height == pytest.approx(1.5 * inputs.get("Depth", 2), rel=1e-5)
    if kind == "sphere":
        assert found.shape.radius == pytest.approx(1.5 * inputs["Radius"], rel=1e-4)


def test_default_cones_turned_and_scaled_by_mesh_transform(empty_scene):
    """Blender's default cone (32 sides, an NGON base) turned, scaled evenly and moved by
    Mesh.transform, as a new user's scene had it: one fan triangle's single-precision
    normal is up to 0.01 deg off the cap's plane, which at a third of the size is the fit's
    tolerance; the cap's plane is fitted through all its vertices. The first map is that
    scene's cone to the digits it was reported with (refused there: "has vertices beyond
    its ends"); before, some of these were read with an axis 1e-5 of their size off.
    Truth: the map's images of Blender's base centre and apex, a round base of the map's
    scale square to the axis, and every vertex on the fitted surface."""
    rng = np.random.default_rng(11)
    maps = {"cone.00": (0.3223, (-17.017, 3.683, -2.584), (4.2838, 1.2716, 1.4661))}
    for i in range(1, 40):
        maps[f"cone.{i:02d}"] = (
            rng.uniform(0.2, 1.5),
            rng.uniform(-20, 20, 3).tolist(),
            rng.uniform(0, 2 * np.pi, 3).tolist(),
        )
    for name, (size, where, turn) in maps.items():
        bpy.ops.mesh.primitive_cone_add()
        obj = bpy.context.object
        obj.name = name
        m = Matrix.Translation(where) @ Euler(turn).to_matrix().to_4x4() @ Matrix.Scale(size, 4)
        obj.data.transform(m)
        maps[name] = np.array(m)
    bpy.context.view_layer.update()
    found = {o.name: o for o in recognise_scene(empty_scene, bpy.context.evaluated_depsgraph_get())}
    for name, m in maps.items():
        o = found[name]
        assert o.kind == "cone", (name, o.reason)
        p = o.shape.params()
        want = [m[:3, :3] @ (0, 0, z) + m[:3, 3] for z in (-1.0, 1.0)]  # base centre, apex
        np.testing.assert_allclose([p["c1"], p["c2"]], want, atol=1e-5, err_msg=name)
        size = np.linalg.norm(m[:3, 0])  # the base's radius (Blender's is 1)
        a, b = o.shape.axes[:, :2].T
        axis = m[:3, 2] / size
        np.testing.assert_allclose([np.linalg.norm(a), np.linalg.norm(b)], size, rtol=1e-5)
        assert max(abs(a @ b) / size**2, abs(a @ axis) / size, abs(b @ axis) / size) <= 1e-5
        # Round to single precision: reported as the right circular cone it is.
        np.testing.assert_allclose(p["radius1"], size, rtol=1e-5)
        assert p["radius2"] == 0 and p["capped"], (name, p)
        verts = np.array([v.co for v in bpy.data.objects[name].data.vertices])
        gap = o.shape.surface_parts(verts)[0].min(axis=1)
        assert gap.max() <= 1e-5, (name, gap.max())


def test_small_sheared_cylinders_and_cones_with_their_transform_applied(empty_scene):
    """Small cylinders, pointed and truncated cones of 20 sides, turned, unevenly scaled to
    a fifth and sheared, the map applied to their vertices (as a grid of them is built):
    each is its elliptic or oblique kind on its own. Their thin faces' normals round apart
    by 1e-5 in single precision: a side generator from two of them, or a cap plane by the
    most common normal to 6 decimals, missed them before. Truth: the ends' centres are the
    map's images of Blender's, and every vertex lies on the fitted surface."""
    rng = np.random.default_rng(7)
    adds = {
        "cylinder": lambda: bpy.ops.mesh.primitive_cylinder_add(vertices=20, depth=2),
        "cone": lambda: bpy.ops.mesh.primitive_cone_add(vertices=20, depth=2),
        "frustum": lambda: bpy.ops.mesh.primitive_cone_add(vertices=20, radius2=0.5, depth=2),
    }
    maps = {}
    for i in range(36):
        name = list(adds)[i % 3]
        adds[name]()
        obj = bpy.context.object
        obj.name = f"{name}.{i:02d}"
        shear = Matrix.Identity(4)
        shear[0][1] = rng.uniform(-0.3, 0.3)
        scale = Matrix.Diagonal([*rng.uniform(0.2, 0.45, 3), 1.0])
        turn = Euler(rng.uniform(0, 2 * np.pi, 3).tolist()).to_matrix().to_4x4()
        where = Matrix.Translation(((i % 6 - 2.5) * 4.0, (i // 6 - 2.5) * 4.0, 0))  # to 10 out
        maps[obj.name] = where @ turn @ shear @ scale
        obj.data.transform(maps[obj.name])
    bpy.context.view_layer.update()
    found = {o.name: o for o in recognise_scene(empty_scene, bpy.context.evaluated_depsgraph_get())}
    for name, m in maps.items():
        o = found[name]
        assert o.kind == ("cylinder" if name.startswith("cylinder") else "cone"), (name, o.reason)
        m = np.array(m)
        ends = [m[:3, :3] @ (0, 0, z) + m[:3, 3] for z in (-1.0, 1.0)]
        p = o.shape.params()
        got = sorted([np.asarray(p["c1"]), np.asarray(p["c2"])], key=lambda c: tuple(c))
        want = sorted(ends, key=lambda c: tuple(c))
        if name.startswith("cone"):  # pointed: c2 is the apex, the end at z = 1
            got, want = [np.asarray(p["c1"]), np.asarray(p["c2"])], ends
        np.testing.assert_allclose(got, want, atol=1e-4, err_msg=name)  # 1e-4 of its size
        verts = np.array([v.co for v in bpy.data.objects[name].data.vertices])  # mapped
        gap = o.shape.surface_parts(verts)[0].min(axis=1)
        assert gap.max() <= 1e-4, (name, gap.max())  # a wrong frame: 1e-1


def test_a_box_with_one_edge_bevelled_is_no_cylinder(empty_scene):
    """A cube with one edge bevelled by hand (one segment) is a pentagonal prism, whose
    five rim corners lie on some ellipse (any five points do) but are no affine image of a
    regular pentagon: not an elliptic cylinder of 5 segments, which passed with a
    deviation of 0.44 where the render lacked 7,590 of its pixels (a new user's trial)."""
    import bmesh

    bpy.ops.mesh.primitive_cube_add(size=2.0)
    obj = bpy.context.object
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    edge = next(e for e in bm.edges if all(v.co.x < 0 and v.co.z < 0 for v in e.verts))
    bmesh.ops.bevel(bm, geom=[edge], offset=0.2, segments=1, affect="EDGES", profile=0.5)
    bm.to_mesh(obj.data)
    bm.free()
    found = read(empty_scene)[obj.name]
    assert found.kind == "unsupported", (found.kind, found.detail)


@pytest.mark.parametrize("move", [3e-5, 1e-4])
def test_a_box_with_a_vertex_moved_deviates_by_the_move(empty_scene, tmp_path, move):
    """A cube of size 2 with one corner moved by 1e-4 along x: its box's deviation is the
    move (it was 0, and 1,312 of Blender's hits on the mesh it is failed, a new user's
    trial), and Blender's ray casting agrees with it."""
    from helpers.cli import run_cli
    from helpers.scenes import look_at

    from addon.blender.files import save_copy

    bpy.ops.mesh.primitive_cube_add(size=2.0)
    obj = bpy.context.object
    corner = next(v for v in obj.data.vertices if tuple(v.co) == (-1.0, -1.0, -1.0))
    corner.co.x += move
    found = read(empty_scene)[obj.name]
    assert found.kind == "box", found.reason
    assert found.deviation.surface == pytest.approx(move, rel=0.02), found.deviation
    look_at(empty_scene, (-5, -6, -3), size=(120, 120))
    path = tmp_path / "moved.blend"
    save_copy(path)
    done = run_cli("validate", path, "--report", tmp_path / "r.json", "--quiet")
    assert done.returncode == 0, done.stderr
