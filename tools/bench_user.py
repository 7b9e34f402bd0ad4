"""make bench (its headline): what a user waits for. Whole commands, each in a fresh
process as a user runs it, on .blend files of the bench's scenes (tools/bench_files.py),
Full HD, 100 and 1,000 mixed primitives of every kind (and 10,000 for a stride-64 run).

Each command runs REPEATS times, each time in a new process (cold: bpy imported, the file
opened, every array allocated anew); the median is the figure, the spread is shown. A
run "beyond a stride-64 run" subtracts the median of the same file's stride-64 run: what
the frame itself adds to the fixed cost of starting Blender and reading the file.

    python tools/bench_user.py [--out docs] [--quick]

Writes docs/bench/user.json; tools/bench_report.py puts it at the top of BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
REPEATS = 3

# The goals, seconds (None: no goal at that size).
GOALS = {
    "none_beyond": {100: 0.5, 1000: 0.8},
    "bvh_beyond": {100: 3.0, 1000: 5.0},
    "cast_bvh": {100: 4.0, 1000: 6.0},
    "distinct_1000_over_100": 1.0,
    "stride64_10000_over_100": 10.0,
    "report_mb": {"frame": 5.0, "stride64": 2.0, "stride64_10000": 3.0},
    "bake_s": 2.0,
}


# The summary counts the BVH engine must give as Scene.ray_cast does (within 0.1% of the
# rays), with the same verdict.
ENGINE_COUNTS = ("ray_cast_hits", "disagreements", "silhouette", "occluded")
AGREEMENT = 0.001


def env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT))


def timed(args: list[str], repeats: int = REPEATS) -> dict:
    """Wall times of a command, each run a fresh process; fails loudly if one fails."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        done = subprocess.run(args, cwd=ROOT, env=env(), capture_output=True, text=True)
        times.append(time.perf_counter() - start)
        if done.returncode not in (0, 1):
            raise SystemExit(f"bench_user: {' '.join(args)} failed: {done.stderr.strip()[-400:]}")
    return {"median_s": statistics.median(times), "runs_s": times}


def scene_file(folder: Path, count: int, linked: bool = False) -> Path:
    path = folder / f"p{count}{'_linked' if linked else ''}.blend"
    if not path.exists():
        cmd = [PY, str(ROOT / "tools" / "bench_files.py"), str(path), str(count)]
        subprocess.run(
            cmd + (["--linked"] if linked else []), check=True, env=env(), capture_output=True
        )
    return path


def validate(path: Path, report: Path, *extra: str, repeats: int = REPEATS) -> dict:
    args = [PY, "-m", "addon", "validate", str(path), "--report", str(report), "--quiet"]
    out = timed(args + list(extra), repeats)
    data = json.loads(report.read_text())
    out["report_mb"] = report.stat().st_size / 1e6
    out["timings_s"] = data["timings_s"]
    out["summary"] = {k: data["summary"].get(k) for k in ENGINE_COUNTS + ("rays", "hits", "status")}
    return out


CAST_SCRIPT = """
import json, sys, time
sys.path.insert(0, {root!r})
t0 = time.perf_counter()
import bpy
import addon
from addon.blender.files import open_blend
open_blend({path!r})
addon.register()
s = bpy.context.scene.analytic_raycast
s.stride, s.compare_with = 1, "bvh"
t1 = time.perf_counter()
bpy.ops.analytic_raycast.cast()
t2 = time.perf_counter()
bpy.ops.analytic_raycast.bake()
t3 = time.perf_counter()
bpy.ops.wm.save_as_mainfile(filepath={saved!r}, copy=True, compress=False)
t4 = time.perf_counter()
print(json.dumps({{"start_and_open_s": t1 - t0, "cast_s": t2 - t1, "bake_s": t3 - t2,
                   "save_s": t4 - t3}}))
"""

OPEN_SCRIPT = """
import sys, time
sys.path.insert(0, {root!r})
import bpy
from addon.blender.files import open_blend
t0 = time.perf_counter()
open_blend({path!r})
bpy.context.view_layer.update()  # the tubes' modifiers evaluated, as a viewport would
print(time.perf_counter() - t0)
"""


COLD_SCRIPT = """
import json, sys, time
sys.path.insert(0, {root!r}); sys.path.insert(0, {tools!r})
from addon.analytic.memory import own_process
own_process()  # as the command line does
from bench_scenes import ALL_KINDS, camera, primitives
from addon.analytic.rays import grid_rays
from addon.analytic.tracer import trace
shapes = primitives({count}, 1.5, kinds=ALL_KINDS)
grid = camera(1920, 1080, False)
out = []
for _ in range(5):
    t0 = time.perf_counter()
    result = trace(grid_rays(grid), shapes, complete=False)
    out.append(time.perf_counter() - t0)
    del result
print(json.dumps(out))
"""


def cold_frame(count: int) -> dict:
    """The analytic pass's first frame in a fresh process against the next four."""
    runs = []
    for _ in range(REPEATS):
        code = COLD_SCRIPT.format(root=str(ROOT), tools=str(ROOT / "tools"), count=count)
        done = subprocess.run([PY, "-c", code], env=env(), capture_output=True, text=True)
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    first = statistics.median(r[0] for r in runs)
    warm = statistics.median(min(r[1:]) for r in runs)
    return {"first_s": first, "warm_s": warm, "ratio": first / warm, "runs_s": runs}


def cast_in_blender(path: Path, folder: Path) -> dict:
    """Cast (compare BVH, stride 1) and Bake as the panel runs them, then the saved file
    opened again: each step's wall time, in one fresh process (medians of REPEATS)."""
    saved = folder / f"{path.stem}_baked.blend"
    runs = []
    for _ in range(REPEATS):
        code = CAST_SCRIPT.format(root=str(ROOT), path=str(path), saved=str(saved))
        done = subprocess.run([PY, "-c", code], env=env(), capture_output=True, text=True, cwd=ROOT)
        if done.returncode:
            raise SystemExit(f"bench_user: Cast in Blender failed: {done.stderr.strip()[-400:]}")
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    out = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    out["saved_mb"] = saved.stat().st_size / 1e6
    opens = []
    for _ in range(REPEATS):
        code = OPEN_SCRIPT.format(root=str(ROOT), path=str(saved))
        done = subprocess.run([PY, "-c", code], env=env(), capture_output=True, text=True)
        opens.append(float(done.stdout.strip().splitlines()[-1]))
    out["open_saved_s"] = statistics.median(opens)
    return out


def run(folder: Path, counts=(100, 1000), big: int = 10_000) -> dict:
    out: dict = {"repeats": REPEATS, "goals": GOALS, "sizes": {}}
    for n in counts:
        path = scene_file(folder, n)
        r = folder / f"r{n}.json"
        row = {
            "stride64": validate(path, r, "--stride", "64", "--compare", "none"),
            "none": validate(path, r, "--compare", "none"),
            "bvh": validate(path, r, "--compare", "bvh"),
            # Scene.ray_cast on a stride-16 sample (8,160 rays), its frame from its rate.
            "ray_cast_16": validate(path, r, "--stride", "16", "--compare", "ray_cast", repeats=1),
            # The same rays by the BVH engine: its counts against Scene.ray_cast's.
            "bvh_16": validate(path, r, "--stride", "16", "--compare", "bvh", repeats=1),
            "cast": cast_in_blender(path, folder),
            "cold_frame": cold_frame(n),
        }
        rc = row["ray_cast_16"]
        row["ray_cast_frame_s"] = rc["timings_s"]["ray_cast"] / rc["summary"]["rays"] * 1920 * 1080
        fast = row["bvh_16"]["summary"]
        row["engine_gap"] = {
            k: abs(fast[k] - rc["summary"][k]) / rc["summary"]["rays"] for k in ENGINE_COUNTS
        }
        row["engine_same_verdict"] = fast["status"] == rc["summary"]["status"]
        base = row["stride64"]["median_s"]
        row["none_beyond_s"] = row["none"]["median_s"] - base
        row["bvh_beyond_s"] = row["bvh"]["median_s"] - base
        out["sizes"][str(n)] = row
    linked = scene_file(folder, 1000, linked=True)
    out["linked_1000_stride64"] = validate(
        linked, folder / "rl.json", "--stride", "64", "--compare", "none"
    )
    if big:
        path = scene_file(folder, big)
        out["big"] = {
            "objects": big,
            "stride64": validate(
                path, folder / "rb.json", "--stride", "64", "--compare", "none", repeats=1
            ),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "docs"))
    parser.add_argument("--scenes", help="folder to keep the .blend files in (default: temp)")
    parser.add_argument("--quick", action="store_true", help="100 primitives only, no 10,000")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.scenes or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        result = run(folder, (100,) if args.quick else (100, 1000), 0 if args.quick else 10_000)
    path = Path(args.out) / "bench" / "user.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))
    print(f"bench_user: wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
