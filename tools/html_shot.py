"""The README's picture of the HTML report: a small batch validated as a user would, the
page shown by headless Chromium.

    .venv/bin/python tools/html_shot.py docs/html_report.png     (make html-shot)

The batch: two scenes that pass (an orthographic and a perspective camera), one with a
sphere whose faces are flipped (it fails), one with nothing to check (Suzanne) and one
that is not a .blend file. tests/test_html_report.py checks the same page in the browser.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from helpers.chromium import screenshot  # noqa: E402

from addon.blender.files import quiet, save_copy  # noqa: E402

SIZE = (160, 100)  # each scene's render resolution
WINDOW = (1280, 1180)  # the screenshot


def _scene(
    path: Path, camera: str | None, seed: int, flipped: bool = False, suzanne: bool = False
) -> Path:
    rng = np.random.default_rng(seed)
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    adders = (
        bpy.ops.mesh.primitive_uv_sphere_add,
        bpy.ops.mesh.primitive_cube_add,
        bpy.ops.mesh.primitive_cylinder_add,
    )
    for i in range(0 if suzanne else 6):
        adders[i % 3](
            location=rng.uniform(-3, 3, 3).tolist(), rotation=rng.uniform(-1, 1, 3).tolist()
        )
    if suzanne:
        bpy.ops.mesh.primitive_monkey_add(size=4)
    if flipped:  # a sphere whose faces point inward
        import bmesh

        bpy.ops.mesh.primitive_uv_sphere_add(location=(0, -4, 0), radius=0.8)
        bm = bmesh.new()
        bm.from_mesh(bpy.context.object.data)
        for face in bm.faces:
            face.normal_flip()
        bm.to_mesh(bpy.context.object.data)
    if camera:
        data = bpy.data.cameras.new("Cam")
        data.type, data.ortho_scale = camera, 10
        cam = bpy.data.objects.new("Cam", data)
        bpy.context.scene.collection.objects.link(cam)
        cam.location, cam.rotation_euler = (0, -15, 0), (np.pi / 2, 0, 0)
        bpy.context.scene.camera = cam
    r = bpy.context.scene.render
    r.resolution_x, r.resolution_y = SIZE
    path.parent.mkdir(parents=True, exist_ok=True)
    save_copy(path)
    return path


def sample_scenes(folder: Path) -> list[Path]:
    """The batch's files under ``folder``, in the order given to validate."""
    folder = Path(folder)
    files = [
        _scene(folder / "shots/ortho.blend", "ORTHO", 1),
        _scene(folder / "shots/persp.blend", "PERSP", 2),
        _scene(folder / "props/flipped.blend", "PERSP", 3, flipped=True),
        _scene(folder / "props/suzanne.blend", "PERSP", 4, suzanne=True),
    ]
    broken = folder / "broken.blend"
    broken.write_bytes(b"BLENDER-v500" + b"\x01junk" * 64)
    return files + [broken]


def validate(files: list[Path], out: Path, *extra: str) -> subprocess.CompletedProcess:
    """``python -m addon validate FILES --report OUT/reports/ --html OUT/html --junit
    OUT/junit.xml EXTRA``, in a fresh interpreter."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    args = [
        sys.executable,
        "-m",
        "addon",
        "validate",
        *map(str, files),
        "--report",
        f"{out}/reports/",
        "--html",
        str(out / "html"),
        "--junit",
        str(out / "junit.xml"),
        "--quiet",
        *extra,
    ]
    return subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


def main(target: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        done = validate(sample_scenes(tmp / "scenes"), tmp / "out")
        if done.returncode not in (1, 2):  # the batch has a failure and an unreadable file
            sys.exit(f"validate exited {done.returncode}: {done.stderr}")
        shot = screenshot(tmp / "out/html/index.html", tmp / "shot.png", WINDOW)
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        Path(target).write_bytes(shot.read_bytes())
    print(f"wrote {target}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/html_report.png")
