"""Bad input in Blender and at the command line: a clear message, the rest goes on."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import bpy
import numpy as np
import pytest
from helpers.cli import ROOT, run_cli, write_json

import addon
from addon.analytic.rays import make_rays
from addon.blender.analyse import analyse_scene
from addon.blender.files import quiet, save_copy


@pytest.fixture(scope="module", autouse=True)
def registered():
    addon.register()
    yield
    addon.unregister()


def by_name(analysis) -> dict:
    return {o.name: o for o in analysis.objects}


def rays_down(n=50, z=-10.0):
    rng = np.random.default_rng(0)
    return make_rays(np.c_[rng.uniform(-3, 3, (n, 2)), np.full(n, z)], (0, 0, 1))


def test_unusable_objects_are_named_and_skipped_and_the_rest_goes_on(empty_scene):
    bpy.ops.mesh.primitive_uv_sphere_add(location=(0, 0, 0))
    bpy.ops.mesh.primitive_cube_add(location=(2, 0, 0))
    bpy.context.object.name, bpy.context.object.scale = "Flat", (1, 0, 1)
    bpy.ops.mesh.primitive_cube_add(location=(-2, 0, 0))
    bpy.context.object.name = "Broken"
    bpy.context.object.location = (float("nan"), 0, 0)
    for count in (0, 1, 2):
        mesh = bpy.data.meshes.new(f"verts{count}")
        mesh.from_pydata([(i, 0, 0) for i in range(count)], [], [])
        empty_scene.collection.objects.link(bpy.data.objects.new(f"Points{count}", mesh))
    bpy.ops.mesh.primitive_cube_add(location=(0, 3, 0))
    bpy.context.object.name = "Hidden"
    bpy.context.object.hide_set(True)
    excluded = bpy.data.collections.new("Excluded")
    empty_scene.collection.children.link(excluded)
    bpy.ops.mesh.primitive_cube_add(location=(0, -3, 0))
    bpy.context.object.name = "Elsewhere"
    bpy.context.scene.collection.objects.unlink(bpy.context.object)
    excluded.objects.link(bpy.data.objects["Elsewhere"])
    bpy.context.view_layer.layer_collection.children["Excluded"].exclude = True
    before = {o.name: tuple(map(tuple, o.matrix_world)) for o in bpy.data.objects}
    result = analyse_scene(empty_scene, rays_down())
    found = by_name(result)
    assert found["Sphere"].kind == "sphere"  # the rest goes on
    assert "singular" in found["Flat"].reason
    assert "not finite" in found["Broken"].reason
    for count in (0, 1, 2):
        assert "too few vertices" in found[f"Points{count}"].reason
    assert "hidden" in found["Hidden"].reason
    assert "excluded" in found["Elsewhere"].reason
    assert not np.any(result.comparison.status == 3)  # no disagreement caused by them
    after = {o.name: tuple(map(tuple, o.matrix_world)) for o in bpy.data.objects}
    assert str(after) == str(before)  # NaN != NaN: compare as text


def test_an_empty_scene_and_a_scene_without_camera(empty_scene):
    result = analyse_scene(empty_scene, rays_down())
    assert result.objects == [] and np.all(result.trace.nearest == -1)
    assert result.comparison is None  # nothing to compare: no ray_cast either
    assert result.warnings == ["nothing to check: scene 'Scene' has no objects with a surface"]
    with pytest.raises(RuntimeError, match="has no camera"):  # an operator's ERROR report
        bpy.ops.analytic_raycast.cast()


def test_a_camera_inside_an_object_is_said(empty_scene):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=5, segments=64, ring_count=32)
    bpy.ops.object.camera_add(location=(0, 0, 0))
    empty_scene.camera = bpy.context.object
    empty_scene.render.resolution_x = empty_scene.render.resolution_y = 40
    from addon.blender.camera import camera_rays

    result = analyse_scene(empty_scene, camera_rays(empty_scene, stride=1))
    assert result.warnings == ["the rays start inside Sphere: each hits its inside surface first"]
    assert np.all(result.trace.nearest >= 0)
    assert not np.any(result.comparison.status == 3)  # Blender hits the inside faces too


def test_instanced_collections_and_linked_objects(empty_scene, tmp_path):
    # A library file with a sphere, linked into a new file, and a collection instanced.
    bpy.ops.mesh.primitive_uv_sphere_add(location=(0, 0, 0))
    library = tmp_path / "library.blend"
    save_copy(library)
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    with bpy.data.libraries.load(str(library), link=True) as (src, dst):
        dst.objects = ["Sphere"]
    scene.collection.objects.link(dst.objects[0])
    group = bpy.data.collections.new("Group")
    bpy.ops.mesh.primitive_cube_add(location=(0, 0, 0))
    cube = bpy.context.object
    scene.collection.objects.unlink(cube)
    group.objects.link(cube)
    bpy.ops.object.collection_instance_add(collection="Group", location=(4, 0, 0))
    rays = make_rays([(0, 0, -5), (4, 0, -5)], (0, 0, 1))
    result = analyse_scene(scene, rays)
    found = by_name(result)
    linked = found["Sphere [library.blend]"]  # its full name: a local one may be "Sphere"
    assert linked.kind == "sphere" and "library" in linked.detail
    # The instance of the collection is modelled under its own matrix, and named for its
    # instancer; Blender's ray_cast hits it there.
    instance = next(o for o in result.objects if o.name.startswith("Group"))
    assert instance.name == "Group / Cube #0" and instance.kind == "box"
    assert result.comparison.status.tolist() == [0, 0]  # both agree


def test_huge_frames_are_refused_before_they_start(empty_scene):
    from addon.analytic.inputs import InputError
    from addon.blender.camera import camera_rays

    bpy.ops.object.camera_add()
    empty_scene.camera = bpy.context.object
    with pytest.raises(InputError, match=r"50,000 x 50,000 pixels .* use a stride of \d+"):
        camera_rays(empty_scene, size=(50_000, 50_000))


def test_a_ray_file_with_one_bad_entry_among_100000(tmp_path):
    rays = [{"origin": [i * 1e-3, 0, -5], "direction": [0, 0, 1]} for i in range(100_000)]
    rays[73_512]["direction"] = [0, float("nan"), 1]
    path = tmp_path / "rays.json"
    path.write_text(json.dumps({"rays": rays}))  # writes NaN, which Python's json reads back
    prims = write_json(
        tmp_path / "p.json",
        {"objects": [{"name": "S", "kind": "sphere", "center": [0, 0, 0], "radius": 1}]},
    )
    done = run_cli("cast", prims, "--rays", path, "--report", tmp_path / "out.json")
    assert done.returncode == 2
    assert done.stderr.strip() == (
        f"analytic-raycast: {path}: ray 73512 direction is not finite: [0, nan, 1]"
    )
    assert not (tmp_path / "out.json").exists()


def run_bounded(*args, timeout: float = 60) -> subprocess.CompletedProcess:
    """``python -m addon ARGS`` with at most 4 GB of address space: a read without end
    fails there in seconds (MemoryError) instead of taking the machine's memory."""

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-m", "addon", *map(str, args)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=limit,
    )


def refused(done: subprocess.CompletedProcess, words: str) -> None:
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("analytic-raycast: "), done.stderr
    assert words in lines[0], done.stderr


def test_only_regular_files_are_read(tmp_path):
    """A pipe waited for a writer for ever; /dev/zero was read until memory ran out."""
    prims = write_json(
        tmp_path / "p.json",
        {"objects": [{"name": "S", "kind": "sphere", "center": [0, 0, 0], "radius": 1}]},
    )
    rays = write_json(
        tmp_path / "r.json", {"rays": [{"origin": [0, 0, -5], "direction": [0, 0, 1]}]}
    )
    pipe = tmp_path / "pipe.json"
    os.mkfifo(pipe)
    out = tmp_path / "out.json"
    cases = [
        ([pipe, "--rays", rays], "is a pipe, not a regular file"),
        ([prims, "--rays", pipe], "is a pipe, not a regular file"),
        ([tmp_path, "--rays", rays], "is a folder"),
        ([prims, "--rays", tmp_path], "is a folder"),
    ]
    if Path("/dev/zero").exists():
        device = "/dev/zero is a device, not a regular file"
        cases += [(["/dev/zero", "--rays", rays], device), ([prims, "--rays", "/dev/zero"], device)]
    for args, words in cases:
        refused(run_bounded("cast", *args, "--report", out), words)
        assert not out.exists()
    blend = tmp_path / "scene.blend"
    blend.write_bytes(b"BLENDER-v500")
    done = run_cli("validate", blend, "--rays", pipe, "--report", out)
    refused(done, "is a pipe, not a regular file")


def test_files_beyond_their_size_bound_are_refused_unread(tmp_path):
    """A ray file larger than the memory available (a sparse one: nothing on disk), a
    primitives file beyond 64 MB: refused by their size, with the bound, before a byte is
    read (the ray file was read whole: MemoryError)."""
    meminfo = Path("/proc/meminfo")
    if not meminfo.exists():
        pytest.skip("no /proc/meminfo: no MemAvailable to bound a ray file by")
    free = next(
        int(line.split()[1]) * 1024
        for line in meminfo.read_text().splitlines()
        if line.startswith("MemAvailable:")
    )
    prims = write_json(tmp_path / "p.json", {"objects": []})
    rays = write_json(
        tmp_path / "r.json", {"rays": [{"origin": [0, 0, -5], "direction": [0, 0, 1]}]}
    )
    huge = tmp_path / "huge.json"
    with open(huge, "wb") as f:
        f.truncate(free + 2**30)
    done = run_bounded("cast", prims, "--rays", huge, "--report", tmp_path / "out.json")
    refused(done, "a rays file may be (the memory available)")
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(65_000_000)
    done = run_bounded("cast", big, "--rays", rays, "--report", tmp_path / "out.json")
    refused(done, f"{big} is 65 MB: larger than the 64 MB a primitives file may be")
    assert not (tmp_path / "out.json").exists()
