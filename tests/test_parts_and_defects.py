"""Meshes of several parts recognised part by part, what never renders left out, and the
defects of a primitive's mesh found without a ray: a hole, faces turned inward, on every
kind, facing the camera and facing away, each failing the file in its own right."""

from __future__ import annotations

import json

import bpy
import numpy as np
import pytest
from helpers.cli import run_cli
from helpers.scenes import look_at
from helpers.workbench import mismatch, render_mask
from mathutils import Vector

from addon.blender.files import quiet, save_copy
from addon.blender.snapshot import read_png

SIZE = (160, 90)
EYE = Vector((0, -24, 8))


def fresh() -> bpy.types.Scene:
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def parts_scene() -> dict:
    """Three cubes joined into one mesh, an Array of cubes that does not merge, a Mirror
    of a cylinder, a cube with loose vertices and a wire edge, and a
    cube joined with Suzanne: what each object should be read as."""
    scene = fresh()
    for x in (-6.0, -4.5, -3.0):
        bpy.ops.mesh.primitive_cube_add(size=1, location=(x, 0, 2.5))
    cubes = [o for o in scene.objects if o.type == "MESH"]
    with bpy.context.temp_override(active_object=cubes[0], selected_editable_objects=cubes):
        bpy.ops.object.join()
    cubes[0].name = "Joined"  # the active object, which the others joined
    bpy.ops.mesh.primitive_cube_add(size=1, location=(0, 0, 2.5))
    bpy.context.object.name = "Apart"
    array = bpy.context.object.modifiers.new("Array", "ARRAY")
    array.count, array.relative_offset_displace = 3, (1.6, 0, 0)
    bpy.ops.mesh.primitive_cylinder_add(radius=0.5, depth=1.5, location=(5, 0, 2.5))
    bpy.context.object.name = "Mirrored"
    mirror = bpy.context.object.modifiers.new("Mirror", "MIRROR")
    mirror.use_clip, mirror.use_mirror_merge = False, False
    mirror.mirror_object = None
    bpy.context.object.location.x = 4.8  # mirrored about its own origin: offset the mesh
    bpy.context.object.data.transform(np.diag([1, 1, 1, 1.0]).tolist())
    for v in bpy.context.object.data.vertices:
        v.co.x += 1.2
    import bmesh  # Blender's, once bpy is loaded

    bpy.ops.mesh.primitive_cube_add(size=1, location=(-4.5, 0, 0.5))
    loose = bpy.context.object
    loose.name = "Loose"
    bm = bmesh.new()
    bm.from_mesh(loose.data)
    a, b = bm.verts.new((2, 0, 0)), bm.verts.new((2, 0, 1))
    bm.edges.new((a, b))
    bm.verts.new((0, 2, 0))
    bm.to_mesh(loose.data)
    bm.free()
    bpy.ops.mesh.primitive_cube_add(size=1, location=(4, 0, 0.5))
    cube = bpy.context.object
    bpy.ops.mesh.primitive_monkey_add(size=1, location=(5.5, 0, 0.5))
    monkey = bpy.context.object
    with bpy.context.temp_override(active_object=cube, selected_editable_objects=[cube, monkey]):
        bpy.ops.object.join()
    cube.name = "Mixed"
    look_at(scene, EYE, (0, 0, 1.2), size=SIZE)
    return {
        "Joined [part 1]": "box",
        "Joined [part 2]": "box",
        "Joined [part 3]": "box",
        "Apart [part 1]": "box",
        "Apart [part 2]": "box",
        "Apart [part 3]": "box",
        "Mirrored [part 1]": "cylinder",
        "Mirrored [part 2]": "cylinder",
        "Loose": "box",
    }


def test_parts_are_recognised_one_by_one_and_loose_elements_ignored(tmp_path):
    expect = parts_scene()
    path = tmp_path / "parts.blend"
    save_copy(path)
    truth = render_mask(bpy.context.scene)
    for engine in ("bvh", "ray_cast"):
        out = tmp_path / f"{engine}.json"
        done = run_cli("validate", path, "--report", out, "--compare", engine,
                       "--images", tmp_path / engine)  # fmt: skip
        assert done.returncode == 0, done.stderr
        report = json.loads(out.read_text())
        kinds = {o["name"]: o["kind"] for o in report["objects"]}
        mixed = {kinds.pop(f"Mixed [part {k}]") for k in (1, 2)}
        assert kinds == expect and mixed == {"box", "unsupported"}, kinds
        by_name = {o["name"]: o for o in report["objects"]}
        assert by_name["Loose"]["mesh"]["loose_vertices"] == 3
        monkey = next(
            o for o in report["objects"] if o["name"].startswith("Mixed") and not o["params"]
        )
        assert "of 2 separate parts: not a sphere" in monkey["reason"]
        for name, kind in expect.items():
            if kind != "unsupported":  # each part seen, and its hits given to it
                assert by_name[name]["ray_cast_hits"] > 20, (engine, name)
        s = report["summary"]
        assert s["disagreements"] == 0 and s["passed"]
        causes = {c["object"] for c in s["coverage"]["causes"]}
        assert causes == {"Mixed"}, causes  # Blender names the object, not the part
        ours = read_png(tmp_path / engine / "parts" / "hit_mask.png")[::-1, :, 0] > 0.5
        monkey_hit = report["summary"]["coverage"]["not_checked"]
        _, away = mismatch(ours, truth)
        assert away <= monkey_hit + 0.005 * truth.sum()  # but where Suzanne is


KINDS = {
    "sphere": lambda: bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8),
    "ellipsoid": lambda: bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8, scale=(1, 0.7, 0.8)),
    "cylinder": lambda: bpy.ops.mesh.primitive_cylinder_add(radius=0.6, depth=1.5),
    "cone": lambda: bpy.ops.mesh.primitive_cone_add(radius1=0.7, depth=1.5),
    "box": lambda: bpy.ops.mesh.primitive_cube_add(size=1.2),
    "plane": lambda: bpy.ops.mesh.primitive_grid_add(x_subdivisions=5, y_subdivisions=5, size=1.6),
    "disc": lambda: bpy.ops.mesh.primitive_circle_add(radius=0.8, fill_type="TRIFAN"),
}


def defect_scene(defect: str, facing: bool) -> list[str]:
    """Every kind side by side, each with one face deleted ("hole") or flipped ("flip"), the
    face chosen facing the camera or facing away from it; the objects' names."""
    import bmesh  # Blender's, once bpy is loaded

    scene = fresh()
    names = []
    for i, (kind, add) in enumerate(KINDS.items()):
        if defect == "hole" and kind == "disc":
            continue  # a disc's every face touches its rim: a missing one is a notch
        add()
        obj = bpy.context.object
        obj.name = kind
        obj.location = (-7.5 + 2.5 * i, 0, 0)
        obj.rotation_euler = (0.9, 0, 0.3) if kind in ("plane", "disc") else (0.2, 0.1, 0.3)
        bpy.context.view_layer.update()
        m = obj.matrix_world
        bm = bmesh.new()
        bm.from_mesh(obj.data)
        bm.faces.ensure_lookup_table()

        def towards(face, m=m):  # how squarely the face looks at the camera (away: < 0)
            centre = m @ face.calc_center_median()
            normal = (m.to_3x3().inverted().transposed() @ face.normal).normalized()
            return normal.dot((EYE - centre).normalized())

        # A hole in a face inside the rim (one at the rim only changes an open mesh's outline).
        inner = [f for f in bm.faces if all(not e.is_boundary for e in f.edges)]
        faces = inner if defect == "hole" else list(bm.faces)
        face = max(faces, key=towards) if facing else min(faces, key=towards)
        assert (towards(face) > 0.3) == facing or kind in ("plane", "disc"), (kind, facing)
        if defect == "hole":
            bmesh.ops.delete(bm, geom=[face], context="FACES_ONLY")
        else:
            face.normal_flip()
        bm.to_mesh(obj.data)
        bm.free()
        names.append(kind)
    look_at(scene, EYE, (0, 0, 0), size=SIZE)
    return names


@pytest.mark.parametrize("facing", [True, False], ids=["facing", "away"])
@pytest.mark.parametrize("defect", ["hole", "flip"])
def test_a_defective_mesh_fails_whether_a_ray_meets_the_defect_or_not(tmp_path, defect, facing):
    names = defect_scene(defect, facing)
    path = tmp_path / "defects.blend"
    save_copy(path)
    out = tmp_path / "r.json"
    done = run_cli("validate", path, "--report", out)
    assert done.returncode == 1, done.stderr
    report = json.loads(out.read_text())
    objects = {o["name"]: o for o in report["objects"]}
    words = "a hole" if defect == "hole" else "point inward"
    for name in names:
        obj = objects[name]
        assert obj["kind"] != "unsupported", (name, obj["reason"])
        assert any(words in d for d in obj.get("defects", [])), (name, obj)
    failures = report["summary"]["failures"]
    assert sorted(f.split(":")[0] for f in failures) == sorted(names), failures
    assert report["summary"]["status"] == "failed"
    if defect == "flip" and not facing:  # no ray meets it: the verdict is the mesh's own
        assert report["summary"]["flipped"] == 0
