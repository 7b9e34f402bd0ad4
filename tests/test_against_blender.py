"""The analytic answer against Blender's own ray_cast, on scenes built here."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from helpers.scenes import add_mesh_scene, look_at

from addon.analytic.rays import make_rays
from addon.blender.analyse import analyse_scene
from addon.judge.answer import OtherHits
from addon.judge.compare import AGREE, DISAGREE, OCCLUDED, SILHOUETTE, compare


def random_scene(rng, count=16):
    """Spheres (UV, ico), cylinders (each cap fill), cubes under random transforms."""
    for i in range(count):
        loc = rng.uniform(-8, 8, 3).tolist()
        rot = rng.uniform(-np.pi, np.pi, 3).tolist()
        s = float(rng.uniform(0.4, 2))
        kind = i % 5
        if kind == 0:
            bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, location=loc)
            bpy.context.object.scale = (s, s, s)
        elif kind == 1:
            bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=3, location=loc)
            bpy.context.object.scale = (s, -s, s)  # mirrored
        elif kind in (2, 3):
            fill = ["NGON", "TRIFAN", "NOTHING"][i % 3]
            bpy.ops.mesh.primitive_cylinder_add(vertices=40, end_fill_type=fill, location=loc)
            bpy.context.object.scale = (s, s, float(rng.uniform(0.3, 3)))
        else:
            bpy.ops.mesh.primitive_cube_add(location=loc)
            bpy.context.object.scale = rng.uniform(0.2, 3, 3).tolist()
        bpy.context.object.rotation_euler = rot


def random_rays(rng, n=800):
    o = rng.uniform(-20, 20, (n, 3))
    target = rng.uniform(-8, 8, (n, 3))
    return make_rays(o, (target - o) * rng.uniform(0.05, 20, (n, 1)))  # not unit length


def analyse(rays):
    return analyse_scene(bpy.context.scene, rays)


def test_random_scene_agrees_within_each_meshs_deviation(empty_scene, rng):
    random_scene(rng)
    result = analyse(random_rays(rng))
    cmp = result.comparison
    assert all(o.kind != "unsupported" for o in result.objects)
    assert not np.any(cmp.status == DISAGREE), [r for r in cmp.reason if r][:5]
    assert np.sum(cmp.status == AGREE) > 400
    kinds = {o.name: o.shape.kind for o in result.objects}
    hit_kinds = {kinds[n] for n in cmp.other.name if n}
    assert hit_kinds == {"sphere", "cylinder", "box"}
    # Every Blender hit lies within its mesh's own deviation of the exact surface.
    for j, obj in enumerate(result.objects):
        mine = cmp.other.obj == j
        if mine.any():
            bound = obj.deviation.surface + obj.deviation.outside + cmp.tolerance.slack
            assert np.nanmax(cmp.surface_error[mine]) <= bound
    # Where both hit the same object the distances agree to the deviation along the ray.
    agree = (cmp.status == AGREE) & (cmp.other.obj >= 0)
    t_blender = np.linalg.norm(cmp.other.point - result.trace.rays.origins, axis=1)[agree]
    hit = result.trace.nearest[agree]
    assert np.median(np.abs(t_blender - result.trace.hit_t[hit])) < 0.02


@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_a_finer_mesh_gives_a_proportionally_smaller_deviation(empty_scene, rng, shape):
    devs, errs = [], []
    rays = make_rays(
        rng.uniform(-3, 3, (1500, 3)) * [1, 1, 0] + [0, 0, -10],
        rng.normal(size=(1500, 3)) * 0.05 + [0, 0, 1],
    )
    for segments in (16, 64):
        bpy.ops.object.select_all(action="SELECT")
        bpy.ops.object.delete()
        if shape == "sphere":
            bpy.ops.mesh.primitive_uv_sphere_add(
                segments=segments, ring_count=segments // 2, radius=2
            )
        else:
            bpy.ops.mesh.primitive_cylinder_add(vertices=segments, radius=2, depth=4)
        result = analyse(rays)
        assert not np.any(result.comparison.status == DISAGREE)
        devs.append(result.objects[0].deviation.surface)
        errs.append(np.nanmax(result.comparison.surface_error))
    # The sagitta r (1 - cos(pi / n)) falls as 1 / n^2: 16 times smaller for 4x segments.
    expected = (1 - np.cos(np.pi / 16)) / (1 - np.cos(np.pi / 64))
    assert devs[0] / devs[1] == pytest.approx(expected, rel=0.05)
    assert errs[0] / errs[1] > expected / 2  # Blender's worst measured gap shrinks as much


def test_flipped_faces_are_found_and_counted(empty_scene, rng):
    import bmesh  # importable once bpy is

    bpy.ops.mesh.primitive_uv_sphere_add(radius=2)
    mesh = bpy.context.object.data
    bm = bmesh.new()
    bm.from_mesh(mesh)
    for face in bm.faces:
        face.normal_flip()
    bm.to_mesh(mesh)
    bm.free()
    o = rng.uniform(-1.5, 1.5, (200, 3)) * [1, 1, 0] + [0, 0, -10]
    result = analyse(make_rays(o, (0, 0, 1)))
    cmp = result.comparison
    assert result.objects[0].kind == "sphere"
    assert cmp.flipped.sum() == np.sum(cmp.other.obj == 0) > 150
    assert np.all(cmp.status[cmp.flipped] == DISAGREE)
    assert "flipped" in cmp.reason[int(np.flatnonzero(cmp.flipped)[0])]


def test_unmodelled_objects_in_front_occlude_and_behind_do_not(empty_scene):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1, location=(0, 0, 0))
    bpy.ops.mesh.primitive_monkey_add(location=(0, 0, -4))  # in front of the sphere
    rays = make_rays([(0, 0, -10), (0, 0, 10), (3, 3, -10)], [(0, 0, 1), (0, 0, -1), (0, 0, 1)])
    cmp = analyse(rays).comparison
    assert cmp.status.tolist() == [OCCLUDED, AGREE, AGREE]
    assert cmp.other.name[:2] == ["Suzanne", "Sphere"]


def test_silhouette_rays_through_the_gap_are_expected(empty_scene):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=8, ring_count=4, radius=1)
    # Rays along z at radius 0.99 in the xy plane: inside the ideal circle, mostly
    # outside the coarse octagon-based mesh.
    phi = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    o = np.stack([0.99 * np.cos(phi), 0.99 * np.sin(phi), np.full_like(phi, -5)], axis=1)
    result = analyse(make_rays(o, (0, 0, 1)))
    status = result.comparison.status
    assert np.all(result.trace.nearest >= 0)  # the exact sphere is hit by every ray
    assert np.sum(status == SILHOUETTE) > 10 and not np.any(status == DISAGREE)


def test_a_wrong_answer_is_a_disagreement(empty_scene, rng):
    """The comparison can fail: answers moved off the surface, or missing, are caught."""
    bpy.ops.mesh.primitive_cube_add(size=2)
    rays = make_rays(rng.uniform(-0.9, 0.9, (50, 3)) * [1, 1, 0] + [0, 0, -5], (0, 0, 1))
    result = analyse(rays)
    good = result.comparison
    assert np.all(good.status == AGREE)
    moved = OtherHits(
        good.other.obj.copy(), good.other.name, good.other.point - [0, 0, 0.01], good.other.normal
    )
    bad = compare(result.trace, moved, good.tolerance)
    assert np.all(bad.status == DISAGREE) and "surface" in bad.reason[0]
    none = OtherHits(np.full(50, -1), [None] * 50, good.other.point, good.other.normal)
    bad = compare(result.trace, none, good.tolerance)
    assert np.all(bad.status == DISAGREE) and "in front" in bad.reason[0]
    turned = OtherHits(good.other.obj, good.other.name, good.other.point, good.other.normal * -1)
    assert compare(result.trace, turned, good.tolerance).flipped.all()


@pytest.mark.parametrize("eye", [(0, -3, 6), (1, -2, 6), (0.5, -4, -5)])
def test_an_open_tube_seen_obliquely_agrees(empty_scene, eye):
    """Rays into an open end through the sliver between the ring polygon and the exact
    circle meet the mesh's side from outside: the mesh's deviation, not a disagreement."""
    from addon.blender.camera import camera_rays

    bpy.ops.mesh.primitive_cylinder_add(vertices=8, end_fill_type="NOTHING", depth=2)
    cam = look_at(empty_scene, eye)
    result = analyse_scene(empty_scene, camera_rays(empty_scene, cam, 1))
    cmp = result.comparison
    assert np.sum(cmp.status == DISAGREE) == 0, [r for r in cmp.reason if r][:3]
    # The sliver's rays are there, and counted with the silhouette.
    inside = (cmp.other.obj == 0) & ~np.isin(np.arange(len(cmp.status)), result.trace.hit_ray)
    assert inside.sum() > 50 and np.all(cmp.status[inside] == SILHOUETTE)


def test_a_realistic_scene_of_sixty_primitives_agrees(empty_scene, rng):
    """Sixty primitives as artists make them: every kind and cap fill, coarse and fine,
    touching and overlapping, seen by a perspective camera."""
    from addon.blender.camera import camera_rays

    for i in range(60):
        loc = (*rng.uniform(-6, 6, 2), rng.uniform(0, 3))
        rot = rng.uniform(-np.pi, np.pi, 3).tolist()
        s = float(rng.uniform(0.3, 1.2))
        kind = i % 6
        if kind == 0:
            segments, rings = int(rng.choice([12, 32, 64])), int(rng.choice([6, 16, 32]))
            bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings)
        elif kind == 1:
            bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=int(rng.integers(1, 5)))
        elif kind in (2, 3):
            fill = ["NGON", "TRIFAN", "NOTHING"][i % 3]
            segments = int(rng.choice([6, 8, 16, 64]))
            bpy.ops.mesh.primitive_cylinder_add(vertices=segments, end_fill_type=fill)
        else:
            bpy.ops.mesh.primitive_cube_add()
        obj = bpy.context.object
        obj.location, obj.rotation_euler, obj.scale = loc, rot, (s, s, s)
        if kind >= 4:
            obj.scale = rng.uniform(0.2, 1.2, 3).tolist()
    cam = look_at(empty_scene, (3, -14, 9), (0, 0, 1), size=(192, 128))
    result = analyse_scene(empty_scene, camera_rays(empty_scene, cam, 1))
    cmp = result.comparison
    assert all(o.kind != "unsupported" for o in result.objects)
    assert np.sum(cmp.status == AGREE) > 10_000
    assert np.sum(cmp.status == DISAGREE) == 0, [r for r in cmp.reason if r][:5]


@pytest.mark.parametrize("seed", [1, 2])
def test_the_add_mesh_menu_under_uneven_scales_validates(empty_scene, seed):
    """UV and ico sphere, cylinder, cone, cube, plane, grid, circle with fill, each under a
    random non-uniform scale and rotation: recognised object for object, 0 disagreements
    (Blender 4.2 to 5.0 return normals mapped by the object matrix: mapped back here)."""
    from addon.blender.camera import camera_rays

    expect = add_mesh_scene(np.random.default_rng(seed))
    cam = look_at(empty_scene, (2, -16, 11), size=(240, 160))
    result = analyse_scene(empty_scene, camera_rays(empty_scene, cam, 1))
    assert {o.name: o.kind for o in result.objects} == expect
    cmp = result.comparison
    hit = {cmp.other.name[i] for i in np.flatnonzero(cmp.status == AGREE) if cmp.other.name[i]}
    assert hit == set(expect)  # every object seen, and agreeing
    assert np.sum(cmp.status == DISAGREE) == 0, [r for r in cmp.reason if r][:5]
