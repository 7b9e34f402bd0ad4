"""The packaged extension: built and validated with Blender's own tooling, installed into a
fresh user directory by Blender's installer, used, and disabled cleanly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
import zipfile

from helpers.cli import ROOT

INSTALL_AND_USE = r"""
import json, sys
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
out = {"install": list(bpy.ops.extensions.package_install_files(
    filepath=sys.argv[-1], repo="user_default", enable_on_install=True))}
out["enabled"] = [m for m in bpy.context.preferences.addons.keys() if "analytic" in m]
bpy.ops.mesh.primitive_uv_sphere_add()
bpy.ops.mesh.primitive_cube_add(location=(3, 0, 0))
bpy.ops.object.camera_add(location=(1.5, -9, 0), rotation=(1.5708, 0, 0))
scene = bpy.context.scene
scene.camera = bpy.context.object
scene.render.resolution_x, scene.render.resolution_y = 64, 48
out["cast"] = list(bpy.ops.analytic_raycast.cast())
out["summary"] = scene.analytic_raycast.summary
out["bake"] = list(bpy.ops.analytic_raycast.bake())
out["baked"] = sorted(o.name for o in bpy.data.collections["Analytic Raycast Overlays"].objects)
import importlib  # the HTML report's page template ships in the package
page = importlib.import_module(out["enabled"][0] + ".addon.outputs.ci.html")
out["page"] = "application/json" in page.render_page({"totals": {"files": 0, "passed": 0,
                                                                  "failed": 0}})
before = len(bpy.app.handlers.load_pre)
bpy.ops.preferences.addon_disable(module=out["enabled"][0])
out["after_disable"] = {
    "scene_settings": hasattr(bpy.types.Scene, "analytic_raycast"),
    "operator": hasattr(bpy.types, "ANALYTIC_RAYCAST_OT_cast"),
    "load_pre_removed": before - len(bpy.app.handlers.load_pre),
}
print("RESULT" + json.dumps(out))
"""


def test_manifest_declares_file_access_and_blender_validates_it(tmp_path):
    """[permissions] files says why the add-on touches files; Blender's own validate reads
    it (a reason Blender's rules refuse, ending in a full stop, fails there)."""
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    reason = manifest["permissions"]["files"]
    assert all(w in reason for w in ("ray files", "reports", "maps", "copies"))
    tool = [sys.executable, str(ROOT / "tools" / "blender_ext.py"), "validate"]
    for text, ok in ((reason, True), (reason + ".", False)):
        src = tmp_path / ("good" if ok else "bad")
        src.mkdir()
        (src / "__init__.py").write_text("")
        lines = (ROOT / "blender_manifest.toml").read_text().replace(reason, text)
        (src / "blender_manifest.toml").write_text(lines)
        done = subprocess.run([*tool, str(src)], capture_output=True, text=True)
        assert (done.returncode == 0) == ok, done.stdout + done.stderr
        if not ok:
            assert "permissions" in done.stdout + done.stderr


def test_extension_builds_installs_runs_and_disables(tmp_path):
    tool = [sys.executable, str(ROOT / "tools" / "blender_ext.py")]
    dist = tmp_path / "dist"
    dist.mkdir()
    subprocess.run(
        [*tool, "build", "--source-dir", str(ROOT), "--output-dir", str(dist)],
        check=True,
        capture_output=True,
        text=True,
    )
    (zip_path,) = dist.glob("analytic_raycast-*.zip")
    subprocess.run([*tool, "validate", str(zip_path)], check=True, capture_output=True)
    names = zipfile.ZipFile(zip_path).namelist()
    assert {"blender_manifest.toml", "__init__.py", "addon/analytic/kinds/sphere.py"} <= set(names)
    assert not [n for n in names if n.startswith(("tests/", "docs/", ".venv/", ".git"))]

    user = tmp_path / "user"
    user.mkdir()
    script = tmp_path / "install.py"
    script.write_text(INSTALL_AND_USE)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["BLENDER_USER_RESOURCES"] = str(user)
    done = subprocess.run(
        [sys.executable, str(script), str(zip_path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    line = next(x for x in done.stdout.splitlines() if x.startswith("RESULT"))
    out = json.loads(line[len("RESULT") :])
    assert out["install"] == ["FINISHED"]
    assert out["enabled"] == ["bl_ext.user_default.analytic_raycast"]
    installed = user / "extensions" / "user_default" / "analytic_raycast"
    assert (installed / "addon").is_dir()
    manifest = tomllib.loads((installed / "blender_manifest.toml").read_text())
    assert "files" in manifest["permissions"]
    assert out["page"]
    assert out["cast"] == ["FINISHED"] and "0 disagree" in out["summary"]
    assert out["bake"] == ["FINISHED"] and out["baked"] == [
        "Disagreements",
        "Markers",
        "Normals",
        "Rays",
    ]
    assert out["after_disable"] == {
        "scene_settings": False,
        "operator": False,
        "load_pre_removed": 1,
    }
