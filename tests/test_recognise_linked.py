"""Linked duplicates (objects sharing one mesh, Alt+D) are recognised once, and each gets
the verdict it would get on its own; recognition costs little more an object in a scene
of 1000 than in one of 100, with distinct or with shared meshes."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import bpy
import numpy as np
import pytest
from helpers.recognition import read
from helpers.scenes import ADD_MESH

import addon.analytic.recognise.meshes as analytic
from addon.analytic.kinds import Cone, Ellipsoid, EllipticCylinder
from addon.analytic.recognise import RECOGNISERS, place
from addon.analytic.recognise.deviation import affine_deviation
from addon.analytic.recognise.mesh import Mesh, affine, weld
from addon.blender import recognise as blender_recognise
from addon.blender.convert import evaluated_arrays
from addon.blender.recognise import recognise_scene

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))

# Per primitive, the duplicates' transforms: non-uniform scales, turns, a uniform one
# (a sphere stays a sphere), a mirrored one, one sheared under a rotated parent.
SCALES = [(1.3, 0.7, 1.1), (0.8, 0.8, 0.8), (-1.2, 0.9, 1.4), (1.0, 2.2, 0.6), (1.0, 1.0, 1.0)]


def read_alone(objects) -> dict:
    """Each object recognised on its own (recognise_mesh), whatever other meshes are."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return {o.name: blender_recognise.recognise_object(o, depsgraph) for o in objects}


def linked_scene(rng) -> list[bpy.types.Object]:
    """Every Add > Mesh primitive with linked duplicates under the SCALES and turns."""
    objects = []
    for i, (name, (add, _)) in enumerate(ADD_MESH.items()):
        add()
        first = bpy.context.object
        first.name = name
        bpy.ops.object.empty_add(location=(0, 0, -20))
        parent = bpy.context.object
        parent.scale, parent.rotation_euler = (1.0, 2.5, 0.6), (0.4, -0.2, 0.9)
        for j, scale in enumerate(SCALES):
            obj = first if j == 0 else bpy.data.objects.new(f"{name}.{j}", first.data)
            if j:
                bpy.context.scene.collection.objects.link(obj)
            obj.location = (i * 4.0, j * 4.0, rng.uniform(-2, 2))
            obj.rotation_euler = rng.uniform(-np.pi, np.pi, 3).tolist()
            obj.scale = scale
            objects.append(obj)
        sheared = bpy.data.objects.new(f"{name}.sheared", first.data)
        bpy.context.scene.collection.objects.link(sheared)
        sheared.parent = parent  # a turned child of an unevenly scaled parent: sheared
        sheared.rotation_euler = (0.3, 0.7, -0.5)
        objects.append(sheared)
    bpy.context.view_layer.update()
    return objects


def recorded_copies(monkeypatch) -> list[int]:
    """Each time a mesh is recognised in its own space for its copies, how many objects
    it is recognised for then."""
    shared: list[int] = []
    real = analytic._plan_copies

    def record(meshes, copies, *rest):
        shared.append(sum(len(meshes[i][2]) for i, _ in copies))
        return real(meshes, copies, *rest)

    monkeypatch.setattr(analytic, "_plan_copies", record)
    return shared


def assert_as_alone(alone, found, obj, rtol: float = 1e-9, applied=None) -> None:
    """``found`` (the shared path's) gives the object the kind, detail and parameters it
    gets alone, and a deviation that bounds its own, not loosely (``applied``: the map
    in its vertices, from the mesh it is a copy of)."""
    a, b = alone, found
    assert a.kind == b.kind != "unsupported", (obj.name, a.reason, b.reason)
    # The poles' axis is worked in the world alone and mapped from its own mesh when
    # linked: equal up to rounding.
    da, db = dict(a.detail), dict(b.detail)
    assert da.keys() == db.keys(), obj.name
    if "axis" in da:
        assert np.allclose(da.pop("axis"), db.pop("axis"), rtol=0, atol=1e-12 + rtol), obj.name
    assert da == db, obj.name
    to_world = np.array(obj.matrix_world) @ (np.eye(4) if applied is None else applied)
    singular = np.linalg.svd(to_world[:3, :3], compute_uv=False)
    # A linked duplicate whose matrix is a similarity to single precision is its own
    # mesh's fit moved by the nearest similarity (``place``): apart from the fit alone by
    # at most (s1 - s3) times its reach.
    spread = singular[0] - singular[-1]
    placed = applied is None and spread <= place.SIMILAR * singular[0]
    slack = 2 * spread * a.shape.bounding_sphere()[1] if placed else 0.0
    pa, pb = a.shape.params(), b.shape.params()
    assert pa.keys() == pb.keys(), obj.name
    if placed:  # the same solid, maybe its ends or axes named the other way round
        assert_same_solid(a.shape, b.shape, slack + 1e-9 * a.shape.bounding_sphere()[1], obj)
        pa = {}
    for key, value in pa.items():
        value = np.asarray(value, float)
        scale = max(np.abs(value).max(), 1.0)
        np.testing.assert_allclose(
            pb[key], value, rtol=rtol, atol=rtol * scale + slack, err_msg=f"{obj.name} {key}"
        )
    # The shared deviation is its own mesh's mapped: a bound of the object's own, and
    # not a loose one (the map stretches one way at most kappa times more than another).
    # A copy's fit is of its own vertices by way of the first's (the side's generator
    # mapped), apart from the fit alone by rounding: so are their deviations, and it is
    # held to the deviation of its own mesh from its own fit, worked in full.
    exact = {}
    if applied is not None and isinstance(b.shape, (Ellipsoid, EllipticCylinder, Cone)):
        verts, tris = weld(*evaluated_arrays(obj, bpy.context.evaluated_depsgraph_get()))
        mesh = Mesh(affine(np.array(obj.matrix_world), verts), tris)
        exact = affine_deviation(mesh, b.shape, RECOGNISERS[type(b.shape)]).as_dict()
        del exact["altitude"]  # not its to give: the recogniser sets it from the mesh
    for key, value in a.deviation.as_dict().items():
        bound = b.deviation.as_dict()[key]
        if key == "altitude":  # a measure of the mesh, not a bound: the same, scaled
            assert abs(bound - value) <= (1e-9 + 2 * spread / singular[0]) * value, obj.name
            continue
        assert value <= bound * (1 + max(rtol * 10, 1e-12)) + 1e-15, (obj.name, key, value, bound)
        if key in exact:
            assert exact[key] <= bound * (1 + 1e-12) + 1e-15, (obj.name, key, exact[key], bound)
    surface = a.deviation.surface, b.deviation.surface
    assert surface[1] <= 1.2 * singular[0] / singular[-1] * surface[0], (obj.name, surface)
    # 90 degrees bounds nothing: where the map gives no bound (a pointed cone's apex) the
    # normals are measured, as alone.
    if a.deviation.normal_deg < 45:
        assert b.deviation.normal_deg < 90, (obj.name, a.deviation, b.deviation)


def assert_same_solid(a, b, within: float, obj) -> None:
    """``a`` and ``b`` are one solid to ``within``: the same distance to its surface from
    points about it (on, inside and outside), and the same inside."""
    centre, radius = a.bounding_sphere()
    rng = np.random.default_rng(7)
    points = centre + radius * rng.uniform(-1.5, 1.5, (400, 3))
    near = centre + (a.corners() - centre) * rng.uniform(0.3, 1.2, (64, 1, 1))  # (64, 8, 3)
    points = np.concatenate([points, near.reshape(-1, 3)])
    gap = np.abs(a.distance(points) - b.distance(points)).max()
    assert gap <= within, (obj.name, gap, within)
    assert np.array_equal(a.contains(points), b.contains(points)), obj.name


def test_linked_duplicates_get_the_verdicts_they_would_get_alone(empty_scene, rng, monkeypatch):
    objects = linked_scene(rng)
    shared = recorded_copies(monkeypatch)
    linked = read(empty_scene)
    assert sorted(shared) == [len(SCALES) + 1] * len(ADD_MESH)  # each mesh recognised once
    alone = read_alone(objects)
    kinds = set()
    for obj in objects:
        assert_as_alone(alone[obj.name], linked[obj.name], obj)
        kinds.add(type(alone[obj.name].shape).__name__)
    # Non-uniform scales and shears turn spheres and cylinders into their affine kinds.
    assert {
        "Sphere",
        "Ellipsoid",
        "Cylinder",
        "EllipticCylinder",
        "Cone",
        "Box",
        "Plane",
        "Disc",
    } <= kinds


def affine_map(rng, flat: bool) -> np.ndarray:
    """A random 4x4 map: turned, unevenly scaled, sheared, moved (not mirrored: applying a
    mirror rewinds the faces, and other triangles are no copy)."""
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    shear = np.eye(3) + np.triu(rng.uniform(-0.4, 0.4, (3, 3)), 1)
    lin = q @ np.diag(rng.uniform(0.4, 2.5, 3)) @ shear
    if flat:  # a flat primitive stays flat only under a map that keeps its plane a plane
        lin = q @ np.diag([*rng.uniform(0.4, 2.5, 2), 1.0])
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = lin, rng.uniform(-3, 3, 3)
    return out


def test_affine_copies_get_the_verdicts_they_would_get_alone(empty_scene, rng, monkeypatch):
    """The same Add > Mesh primitive added again with its transform applied (Ctrl+A: its
    vertices moved, turned, scaled, sheared, each a mesh of its own) is recognised as a
    copy of the first: once in the first's space, each copy fitted on its own vertices,
    and each gets what it gets alone, its deviation a bound of its own."""
    objects, applied = [], {}
    for i, (name, (add, _)) in enumerate(ADD_MESH.items()):
        for j in range(4):
            add()
            obj = bpy.context.object
            obj.name = f"{name}.{j}"
            flat = name in ("plane", "grid", "circle", "fan_circle")
            applied[obj.name] = affine_map(rng, flat) if j else np.eye(4)
            obj.data.transform(applied[obj.name])  # its transform applied: in its vertices
            obj.location = (i * 5.0, j * 5.0, 0.0)
            obj.rotation_euler = rng.uniform(-np.pi, np.pi, 3).tolist()
            obj.scale = rng.uniform(0.6, 1.5, 3).tolist()
            objects.append(obj)
    bpy.context.view_layer.update()
    shared = recorded_copies(monkeypatch)
    found = read(empty_scene)
    # Each primitive's meshes are recognised in one own space (open and closed cones of
    # other proportions are no copies of one another), but for those whose quads Blender
    # splits along the other diagonal (other triangles: not a copy; which diagonal a
    # square quad gets varies from run to run here).
    assert len(shared) <= len(ADD_MESH) + 2 and min(shared) >= 2, shared
    assert sum(shared) >= len(objects) - 4, shared
    alone = read_alone(objects)
    for obj in objects:
        # Fitted on its own vertices, but told its structure by the first's: apart by the
        # rounding of separately built single-precision vertices.
        assert_as_alone(alone[obj.name], found[obj.name], obj, 1e-6, applied[obj.name])
        # Blender built every vertex on the exact surface: the fit passes through them.
        m = np.array(obj.matrix_world)
        world = np.array([v.co for v in obj.data.vertices]) @ m[:3, :3].T + m[:3, 3]
        gap = found[obj.name].shape.surface_parts(world)[0].min(axis=1)
        size = np.ptp(world, axis=0).max()
        assert gap.max() <= 1e-5 * size, (obj.name, gap.max(), size)


def test_a_duplicate_the_shared_path_cannot_settle_is_recognised_alone(empty_scene):
    """A mesh no primitive in its own space, a map far from a similarity, modifiers: each
    object as recognise_mesh has it."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8)
    squashed = bpy.context.object  # its own mesh is flat: no primitive there
    squashed.data.transform(np.diag([1.0, 1.0, 1e-6, 1.0]))
    squashed.scale = (1, 1, 1e6)
    back = bpy.data.objects.new("Back", squashed.data)
    bpy.context.scene.collection.objects.link(back)
    back.scale = (2, 2, 2e6)
    bpy.ops.mesh.primitive_cylinder_add(vertices=24)
    cyl = bpy.context.object
    thin = bpy.data.objects.new("Thin", cyl.data)  # condition 1e5: on its own
    bpy.context.scene.collection.objects.link(thin)
    thin.scale = (1, 1e-5, 1)
    bent = bpy.data.objects.new("Bent", cyl.data)  # a modifier: its own evaluated mesh
    bpy.context.scene.collection.objects.link(bent)
    bent.modifiers.new("Bend", "SIMPLE_DEFORM").deform_method = "BEND"
    bpy.context.view_layer.update()
    found = read(empty_scene)
    assert found[squashed.name].kind == found["Back"].kind == "sphere"
    assert found[cyl.name].kind == "cylinder"
    assert found["Thin"].kind in ("cylinder", "unsupported")
    assert found["Bent"].kind == "unsupported" and "Bend" in found["Bent"].reason
    alone = read_alone((squashed, back, thin))
    for name in (squashed.name, "Back", "Thin"):
        a, b = alone[name], found[name]
        assert (a.kind, a.reason, a.detail) == (b.kind, b.reason, b.detail), name
        if a.shape is not None:
            for key, value in a.shape.params().items():
                np.testing.assert_allclose(b.shape.params()[key], value, rtol=1e-9, atol=1e-9)


def recognition_seconds(count: int, linked: bool) -> float:
    """The best of two recognitions of the benchmark's scene of ``count`` objects (all
    kinds, 32 segments), distinct meshes or linked duplicates."""
    from bench_files import build

    build(count, linked=linked)
    scene = bpy.context.scene
    depsgraph = bpy.context.evaluated_depsgraph_get()
    best = np.inf
    for _ in range(2):
        start = time.perf_counter()
        objects = recognise_scene(scene, depsgraph)
        best = min(best, time.perf_counter() - start)
    assert sum(o.shape is not None for o in objects) == count
    return best


@pytest.mark.parametrize("linked", [False, True], ids=["distinct", "linked"])
def test_recognition_costs_little_more_an_object_in_a_large_scene(linked):
    """1000 objects against 100 in one run: each of the extra 900 costs a fraction of the
    18 ms it did, linked (one mesh read and recognised in its own space, each object fitted
    only as its kind's images, its deviation mapped: ~0.7 ms here, under load) or distinct
    (each fitted on its own: ~5 ms), and 1000 cost no more than ten times 100 (no cost
    grows with the scene but linearly)."""
    small = recognition_seconds(100, linked)
    large = recognition_seconds(1000, linked)
    per_object = (large - small) / 900
    assert per_object < (2.5e-3 if linked else 9e-3), (small, large)
    assert large < 10 * small + (0.5 if linked else 3.0), (small, large)


def test_recognition_forked_onto_two_cores_gives_what_one_process_gives(monkeypatch):
    """The command line recognises a large scene in forked processes (``farm.pool``): each
    object gets from them what it gets in one process."""
    from bench_files import build

    from addon.farm import pool

    build(300)
    scene, depsgraph = bpy.context.scene, bpy.context.evaluated_depsgraph_get()
    alone = recognise_scene(scene, depsgraph)
    starts = []
    real = pool.multiprocessing.get_context
    monkeypatch.setattr(
        pool.multiprocessing,
        "get_context",
        lambda method: starts.append(method) or real(method),
    )
    monkeypatch.setattr(pool, "PARALLEL_MIN", 4)
    forked = recognise_scene(scene, depsgraph, share=pool.forked(2))
    assert starts == ["fork"]
    assert [o.name for o in forked] == [o.name for o in alone]
    assert sum(o.shape is not None for o in forked) == 300
    for a, b in zip(alone, forked, strict=True):
        assert (a.kind, a.reason, a.detail) == (b.kind, b.reason, b.detail), a.name
        for key, value in a.shape.params().items():
            np.testing.assert_allclose(b.shape.params()[key], value, rtol=1e-12, atol=1e-12)
        for key, value in a.deviation.as_dict().items():
            assert b.deviation.as_dict()[key] == pytest.approx(value, rel=1e-12, abs=1e-15)
