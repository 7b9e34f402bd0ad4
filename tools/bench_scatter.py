"""make bench, the scatter table: whole commands on Geometry Nodes scatters, as a user runs
them (each a fresh process, cold), and the analytic pass alone on the same instances.

A scene is a grid of N points (N = 10^3, 10^4, 10^5; 10^6 for the ``--large``
prototypes, spheres by default), each an Instance on Points of one
prototype (a 32 x 16 UV sphere, a cube or a 32-vertex cylinder, the prototype out of the
render), under a Full-HD perspective camera that frames the grid (about two thirds of
the pixels on an instance). Per scene: ``validate --compare none`` and ``--compare bvh``
at stride 64 and at Full HD (the median of REPEATS runs; one from 10^5 on), peak memory, the
report's size, and the verdict's counts (the engine must agree with Scene.ray_cast as
the other benches hold it: tests/test_scatter_scale.py does on sampled rays).

    python tools/bench_scatter.py [--out docs] [--sizes 1000,10000,100000] [--kinds sphere]
        [--large sphere]

Writes docs/bench/scatter.json and docs/SCATTER.md, and redraws docs/benchmarks.png (its
scatter panel) from docs/bench/results.json and the new scatter.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
from machine import machine  # noqa: E402

PY = sys.executable
BENCH_PY = ROOT / ".venv-bench" / "bin" / "python"
REPEATS = 3
LARGE = 1_000_000  # the ``--large`` prototypes' extra size
# The goals beyond a stride-64 run of the same file, seconds.
GOALS = {
    "none_beyond": {10_000: 0.8, 100_000: 1.5, 1_000_000: 5.0},
    "bvh_beyond": {10_000: 5.0, 100_000: 10.0, 1_000_000: 60.0},
}

BUILD = r"""
import math, sys
import bpy
from mathutils import Vector
n, kind, out = int(sys.argv[-3]), sys.argv[-2], sys.argv[-1]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
side = math.isqrt(n)
add = {
    "sphere": lambda: bpy.ops.mesh.primitive_uv_sphere_add(radius=0.45, segments=32, ring_count=16),
    "cube": lambda: bpy.ops.mesh.primitive_cube_add(size=0.7),
    "cylinder": lambda: bpy.ops.mesh.primitive_cylinder_add(radius=0.4, depth=0.8, vertices=32),
}[kind]
add()
proto = bpy.context.object
proto.name = "Proto"
protos = bpy.data.collections.new("Protos")
scene.collection.children.link(protos)
scene.collection.objects.unlink(proto)
protos.objects.link(proto)
protos.hide_render = True
bpy.context.view_layer.layer_collection.children["Protos"].exclude = True
bpy.ops.mesh.primitive_grid_add(x_subdivisions=side, y_subdivisions=side, size=side)
grid = bpy.context.object
grid.name = "Scatter"
g = bpy.data.node_groups.new("scatter", "GeometryNodeTree")
g.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
g.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
nodes, links = g.nodes, g.links
gi, go = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
info = nodes.new("GeometryNodeObjectInfo")
info.inputs["Object"].default_value = proto
info.transform_space = "ORIGINAL"
place = nodes.new("GeometryNodeInstanceOnPoints")
links.new(gi.outputs[0], place.inputs["Points"])
links.new(info.outputs["Geometry"], place.inputs["Instance"])
links.new(place.outputs[0], go.inputs[0])
grid.modifiers.new("Scatter", "NODES").node_group = g
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
h = side * 0.75
eye, target = Vector((0, -0.3 * h, h)), Vector((0, 0, 0))
cam.location = eye
cam.rotation_euler = (target - eye).to_track_quat("-Z", "Y").to_euler()
scene.camera = cam
scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
bpy.ops.wm.save_as_mainfile(filepath=out)
"""


def env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT))


def scene_file(folder: Path, count: int, kind: str) -> Path:
    path = folder / f"scatter_{kind}_{count}.blend"
    if not path.exists():
        script = folder / "build_scatter.py"
        script.write_text(BUILD)
        cmd = [PY, str(script), str(count), kind, str(path)]
        subprocess.run(cmd, check=True, env=env(), capture_output=True)
    return path


def timed(args: list[str], repeats: int) -> dict:
    """Wall times and peak memory (GNU time's) of a command, each run a fresh process."""
    times, peaks = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        done = subprocess.run(
            ["/usr/bin/time", "-f", "%M", *args],
            cwd=ROOT,
            env=env(),
            capture_output=True,
            text=True,
        )
        times.append(time.perf_counter() - start)
        if done.returncode not in (0, 1):
            raise SystemExit(f"bench_scatter: {' '.join(args)} failed: {done.stderr[-400:]}")
        peaks.append(int(done.stderr.strip().splitlines()[-1]) / 2**20)
    return {"median_s": statistics.median(times), "runs_s": times, "peak_gb": max(peaks)}


def validate(path: Path, report: Path, repeats: int, *extra: str) -> dict:
    args = [PY, "-m", "addon", "validate", str(path), "--report", str(report), "--quiet"]
    out = timed(args + list(extra), repeats)
    data = json.loads(report.read_text())
    out["report_mb"] = report.stat().st_size / 1e6
    out["timings_s"] = data["timings_s"]
    summary = data["summary"]
    out["summary"] = {
        k: summary.get(k) for k in ("rays", "hits", "ray_cast_hits", "disagreements", "status")
    }
    coverage = summary.get("coverage") or {}
    out["summary"]["coverage"] = coverage.get("share")
    return out


def run(folder: Path, sizes: list[int], kinds: list[str], large: list[str]) -> dict:
    rows = []
    for kind in kinds:
        for count in sizes + ([LARGE] if kind in large and LARGE not in sizes else []):
            path = scene_file(folder, count, kind)
            repeats = REPEATS if count <= 10_000 else 1
            report = folder / f"r_{kind}_{count}.json"
            row = {"kind": kind, "asked": count, "instances": math.isqrt(count) ** 2}
            row["repeats"] = repeats
            for engine in ("none", "bvh"):
                coarse = validate(path, report, repeats, "--compare", engine, "--stride", "64")
                full = validate(path, report, repeats, "--compare", engine)
                row[engine] = {
                    "stride64": coarse,
                    "full": full,
                    "beyond_s": full["median_s"] - coarse["median_s"],
                }
            rows.append(row)
            print(json.dumps({k: row[k] for k in ("kind", "instances")}), flush=True)
    return {"machine": machine(), "versions": versions(), "rows": rows}


def versions() -> dict:
    done = subprocess.run(
        [PY, "-c", "import bpy, numpy; print(bpy.app.version_string, numpy.__version__)"],
        env=env(),
        capture_output=True,
        text=True,
    )
    bpy_version, numpy_version = done.stdout.split()[-2:]
    return {"bpy": bpy_version, "numpy": numpy_version}


def goal(name: str, asked: int, value: float) -> str:
    """A figure, with the issue's goal for that many instances when it has one."""
    want = GOALS[name].get(asked)
    if want is None:
        return f"{value:.2f}"
    if value < 0:  # the stride-64 run took longer: no floor to measure from (see above)
        return f"{value:.2f} (not measured)"
    return f"{value:.2f} ({'met' if value <= want else 'not met'}: ≤ {want:g})"


def markdown(results: dict) -> str:
    m, v = results["machine"], results["versions"]
    lines = [
        "# Scatters",
        "",
        f"Written by `make bench` (tools/bench_scatter.py) on {m['date']}: {m['cpu']}, "
        f"{m['cores']} cores, {m['memory_gb']} GB; Python {m['python']}, bpy {v['bpy']}, "
        f"numpy {v['numpy']}.",
        "",
        "Geometry Nodes scatters (Instance on Points of one prototype on a grid, under a "
        "Full-HD perspective camera); whole `validate` commands, each a fresh process "
        '(the median of 3 runs, 1 from 10^5 on), and the same at stride 64. "Beyond" is the '
        "Full-HD run less the stride-64 one: what the frame adds to starting Blender, "
        "reading the file and the per-instance work. The goals are the scatter issue's.",
        "",
        "From 10^5 instances on, a stride-64 run is not the floor it is meant to be: its "
        "report lists all of its 510 rays, each traced again against every object it may "
        "meet (`judge/listing.py`), while a Full-HD report lists a sample of 100; and the "
        "per-instance work, recognition above all, differs from run to run by more than "
        'the frame costs. At 10^6 "beyond" is within that noise and can come out '
        "negative; the Full-HD columns are the time a user waits.",
        "",
        "| prototype | instances | `--compare none` stride 64 / Full HD, s | beyond, s "
        "| `--compare bvh` stride 64 / Full HD, s | beyond, s | peak memory (bvh, Full HD) "
        "| report | disagree | coverage |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in results["rows"]:
        n, asked, none, bvh = row["instances"], row["asked"], row["none"], row["bvh"]
        summary = bvh["full"]["summary"]
        lines.append(
            f"| {row['kind']} | {n:,} "
            f"| {none['stride64']['median_s']:.2f} / {none['full']['median_s']:.2f} "
            f"| {goal('none_beyond', asked, none['beyond_s'])} "
            f"| {bvh['stride64']['median_s']:.2f} / {bvh['full']['median_s']:.2f} "
            f"| {goal('bvh_beyond', asked, bvh['beyond_s'])} "
            f"| {bvh['full']['peak_gb']:.2f} GB | {bvh['full']['report_mb']:.2f} MB "
            f"| {summary['disagreements']} | {summary['coverage']:.1%} |"
        )
    lines += [
        "",
        "Where the time goes at Full HD (the bvh run's own timings, seconds; Blender's "
        "cast runs beside the analytic pass and part of the comparison, on a thread of "
        "its own, so the columns overlap):",
        "",
        "| prototype | instances | recognise | analytic pass | Blender's BVH | compare | total |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in results["rows"]:
        t = row["bvh"]["full"]["timings_s"]
        lines.append(
            f"| {row['kind']} | {row['instances']:,} | {t.get('recognise', 0):.2f} "
            f"| {t.get('analytic_total', 0):.2f} | {t.get('bvh', 0):.2f} "
            f"| {t.get('compare', 0):.2f} | {t.get('total', 0):.2f} |"
        )
    lines += [
        "",
        "The analytic pass beside Mitsuba 3 on frames of as many spheres: "
        "[SCATTER_PEER.md](SCATTER_PEER.md) (`make bench-peer`).",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    parser.add_argument("--sizes", default="1000,10000,100000")
    parser.add_argument("--kinds", default="sphere,cube,cylinder")
    parser.add_argument("--large", default="sphere", help="prototypes also run at 10^6")
    args = parser.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    kinds = args.kinds.split(",")
    large = [k for k in args.large.split(",") if k]
    with tempfile.TemporaryDirectory(prefix="bench-scatter-") as folder:
        results = run(Path(folder), sizes, kinds, large)
    (args.out / "bench").mkdir(parents=True, exist_ok=True)
    (args.out / "bench" / "scatter.json").write_text(json.dumps(results, indent=1))
    (args.out / "SCATTER.md").write_text(markdown(results))
    main_results = args.out / "bench" / "results.json"
    if BENCH_PY.exists() and main_results.exists():  # the curve in docs/benchmarks.png
        plot = [str(BENCH_PY), str(ROOT / "tools" / "bench_plot.py"), str(main_results)]
        subprocess.run([*plot, str(args.out / "benchmarks.png")], check=True)


if __name__ == "__main__":
    main()
