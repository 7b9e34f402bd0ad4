"""More files than one machine, without the machines: many small scenes to validate, the
Flamenco job type compiled by node against a stand-in of the Manager's job compiler and
its tasks run here in dependency order (as one worker would), a Dask LocalCluster on
loopback, and loopback ports that are no Dask scheduler's. Used by tests/test_farm.py,
tests/test_farm_hostile.py and tools/bench_farm.py."""

from __future__ import annotations

import contextlib
import json
import os
import shlex
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
JOB_TYPE = ROOT / "farm" / "flamenco" / "analytic-raycast-validate.js"
STANDIN = Path(__file__).with_name("flamenco_standin.js")
CRASH_PRELOAD = Path(__file__).with_name("dask_crash.py")
CLUSTER = Path(__file__).with_name("dask_cluster.py")


def build_scenes(folder: Path, count: int, seed: int = 0) -> list[Path]:
    """``count`` files in nested folders (a/, b/c/, the top): small scenes of spheres,
    cubes and cylinders under an orthographic or perspective camera of 48 x 32 pixels,
    every seventh with a sphere whose faces are flipped (it fails), and the last a corrupt
    file. In path order."""
    import bpy

    from addon.blender.files import quiet, save_copy

    files = []
    for i in range(count):
        sub = folder / ("a", "b/c", "")[i % 3]
        sub.mkdir(parents=True, exist_ok=True)
        path = sub / f"scene-{i:03d}.blend"
        files.append(path)
        if i == count - 1:
            path.write_bytes(b"BLENDER-v500" + b"\x01junk" * 64)
            continue
        rng = np.random.default_rng(seed + i)
        with quiet():
            bpy.ops.wm.read_factory_settings(use_empty=True)
        adders = (
            bpy.ops.mesh.primitive_uv_sphere_add,
            bpy.ops.mesh.primitive_cube_add,
            bpy.ops.mesh.primitive_cylinder_add,
        )
        for k in range(3 + i % 4):
            adders[k % 3](
                location=rng.uniform(-3, 3, 3).tolist(), rotation=rng.uniform(-1, 1, 3).tolist()
            )
        if i % 7 == 3:
            import bmesh  # after bpy

            bpy.ops.mesh.primitive_uv_sphere_add(location=(0, -4, 0), radius=0.8)
            bm = bmesh.new()
            bm.from_mesh(bpy.context.object.data)
            for face in bm.faces:
                face.normal_flip()
            bm.to_mesh(bpy.context.object.data)
        data = bpy.data.cameras.new("Cam")
        data.type, data.ortho_scale = ("ORTHO", "PERSP")[i % 2], 10
        cam = bpy.data.objects.new("Cam", data)
        bpy.context.scene.collection.objects.link(cam)
        cam.location, cam.rotation_euler = (0, -15, 0), (np.pi / 2, 0, 0)
        bpy.context.scene.camera = cam
        bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 48, 32
        save_copy(path)
    return sorted(files)


def cli_env() -> dict:
    """The environment a task runs in: the add-on importable, as installed on a worker."""
    return dict(os.environ, PYTHONPATH=str(ROOT))


class CompileError(Exception):
    """The job type refused the job (the Manager answers 400 with this message)."""


def compile_job(settings: dict, name: str = "validate scenes") -> dict:
    """The job the job type authors for ``settings``, compiled by node."""
    submitted = {
        "name": name,
        "type": JOB_TYPE.stem,
        "priority": 50,
        "submitter_platform": "linux",
        "settings": settings,
    }
    with tempfile.TemporaryDirectory() as tmp:
        job = Path(tmp) / "job.json"
        job.write_text(json.dumps(submitted))
        done = subprocess.run(
            [node(), str(STANDIN), str(JOB_TYPE), str(job)],
            capture_output=True,
            text=True,
            timeout=60,
        )
    if done.returncode != 0:
        raise CompileError(done.stderr.strip())
    return json.loads(done.stdout)


def node() -> str:
    found = shutil.which("node")
    if found is None:
        raise RuntimeError("node is not on PATH (Debian: apt-get install nodejs)")
    return found


def task_order(job: dict) -> list[dict]:
    """The tasks in an order their dependencies allow, the job's own order otherwise."""
    done, order, tasks = set(), [], list(job["tasks"])
    while tasks:
        ready = next((t for t in tasks if set(t["dependencies"]) <= done), None)
        if ready is None:
            raise ValueError("the job's dependencies form a cycle")
        tasks.remove(ready)
        order.append(ready)
        done.add(ready["uuid"])
    return order


def run_job(job: dict, cwd: Path) -> list[tuple[str, subprocess.CompletedProcess]]:
    """Run every task's exec commands in order, in ``cwd`` (a worker's own folder), until
    one fails (the Manager would not start the tasks that depend on it)."""
    ran = []
    for task in task_order(job):
        for command in task["commands"]:
            assert command["name"] == "exec", command
            p = command["parameters"]
            done = subprocess.run(
                [p["exe"], *p["args"]],
                cwd=cwd,
                env=cli_env(),
                capture_output=True,
                text=True,
                timeout=900,
            )
            ran.append((task["name"], done))
            if done.returncode != 0:
                return ran
    return ran


@contextlib.contextmanager
def local_cluster(workers: int = 2, threads: int = 1, preload: Path | None = None, env=None):
    """A Dask LocalCluster on loopback, ``workers`` processes of ``threads`` threads, run
    by dask_cluster.py; yields its scheduler's address. ``env``: more environment for it
    (DASK_* settings)."""
    args = [sys.executable, str(CLUSTER), str(workers), str(threads)]
    cluster = subprocess.Popen(
        args + ([str(preload)] if preload else []),
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=dict(cli_env(), **(env or {})),
    )
    try:
        address = cluster.stdout.readline().strip()
        if not address.startswith("tcp://"):
            raise RuntimeError(f"the LocalCluster did not start (exit {cluster.wait(30)})")
        yield address
    finally:
        cluster.stdin.close()
        try:
            cluster.wait(60)
        except subprocess.TimeoutExpired:
            cluster.kill()
            cluster.wait()


def python_cli() -> str:
    """The ``command`` setting that runs this repository's command line."""
    return shlex.join([sys.executable, "-m", "addon"])


@contextlib.contextmanager
def not_a_scheduler(kind: str):
    """A loopback port that is no Dask scheduler's; yields its address (host:port).
    ``silent``: accepts and never answers; ``garbage``: answers bytes that are no Dask
    message, then holds the connection; ``http``: ``python -m http.server``."""
    if kind == "http":
        with tempfile.TemporaryDirectory() as empty:
            server = subprocess.Popen(
                [
                    sys.executable,
                    "-u",
                    "-m",
                    "http.server",
                    "0",
                    "--bind",
                    "127.0.0.1",
                    "--directory",
                    empty,
                ],
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )
            try:  # "Serving HTTP on 127.0.0.1 port 41234 (http://127.0.0.1:41234/) ..."
                yield f"127.0.0.1:{server.stdout.readline().split(' port ')[1].split()[0]}"
            finally:
                server.kill()
                server.wait()
        return
    answer = {"silent": b"", "garbage": b"\xff" * 64 + b"no Dask here\r\n"}[kind]
    listener = socket.create_server(("127.0.0.1", 0))
    listener.settimeout(0.1)
    held, stop = [], threading.Event()

    def serve():
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            held.append(conn)  # kept open: the client sees no end, only no answer
            conn.sendall(answer)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"127.0.0.1:{listener.getsockname()[1]}"
    finally:
        stop.set()
        thread.join()
        for conn in held:
            conn.close()
        listener.close()
