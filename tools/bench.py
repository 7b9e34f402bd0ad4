"""make bench: speed and the speed-accuracy trade, measured on this machine.

Writes docs/bench/results.json, docs/benchmarks.png (drawn in .venv-bench) and
docs/BENCHMARKS.md. Every figure there comes from one run of this script.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402
from bench_scenes import camera, primitives  # noqa: E402
from machine import machine as machine_basics  # noqa: E402
from mathutils import Vector  # noqa: E402
from mathutils.bvhtree import BVHTree  # noqa: E402

from addon.analytic import workers  # noqa: E402
from addon.analytic.kinds import (  # noqa: E402
    Cone,
    Cylinder,
    Disc,
    Ellipsoid,
    EllipticCylinder,
    Sphere,  # noqa: E402
)
from addon.analytic.packed import Packed, intersect  # noqa: E402
from addon.analytic.rays import grid_rays, make_rays  # noqa: E402
from addon.analytic.tracer import trace  # noqa: E402
from addon.blender.analyse import analyse_scene  # noqa: E402
from addon.blender.build import add_object  # noqa: E402
from addon.blender.convert import mesh_arrays  # noqa: E402
from addon.blender.files import quiet  # noqa: E402
from addon.judge.compare import SILHOUETTE  # noqa: E402

BENCH_PY = ROOT / ".venv-bench" / "bin" / "python"
REPEATS = 7  # warm runs of the frame pass; the machine's timing moves by 5-20 %


# -- scenes and cameras ------------------------------------------------------------------


def blender_scene(shapes: list, segments: int = 32) -> None:
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    for s in shapes:
        add_object(s, segments=segments)
    bpy.context.view_layer.update()


def world_triangles() -> tuple[np.ndarray, np.ndarray]:
    """Every mesh of the Blender scene as world-space vertices and triangles."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    verts, tris, offset = [], [], 0
    for obj in bpy.context.scene.objects:
        if obj.type != "MESH":
            continue
        ev = obj.evaluated_get(depsgraph)
        v, t = mesh_arrays(ev.data)
        m = np.array(ev.matrix_world)
        verts.append(v @ m[:3, :3].T + m[:3, 3])
        tris.append(t + offset)
        offset += len(v)
    return np.concatenate(verts), np.concatenate(tris)


def sample(rays, count: int) -> np.ndarray:
    return np.unique(np.linspace(0, len(rays) - 1, min(count, len(rays))).astype(int))


# -- timers ------------------------------------------------------------------------------


def best_of(fn, repeats: int = REPEATS) -> tuple[float, float, object, dict]:
    """(first run, best of the warm runs, the last result, the best run's timings): the
    first pays for fresh memory pages. A run's result is dropped before the next starts,
    as a pipeline that consumes one frame before the next would."""
    start = time.perf_counter()
    result = fn()
    first = time.perf_counter() - start
    best, timings = float("inf"), {}
    for _ in range(repeats):
        result = None
        start = time.perf_counter()
        result = fn()
        took = time.perf_counter() - start
        if took < best:
            best, timings = took, dict(getattr(result, "timings", {}))
    return first, best, result, timings


def scene_ray_cast_per_ray(rays, idx) -> float:
    """Scene.ray_cast's time per ray on a second pass over the rays: the first builds each
    object's BVH tree (Embree's build is not timed either)."""
    scene, depsgraph = bpy.context.scene, bpy.context.evaluated_depsgraph_get()
    o, d = rays.origins[idx].tolist(), rays.directions[idx].tolist()
    for _ in range(2):  # the first pass warms, the second is timed
        start = time.perf_counter()
        for a, b in zip(o, d, strict=True):
            scene.ray_cast(depsgraph, Vector(a), Vector(b))
    return (time.perf_counter() - start) / len(idx)


def bvhtree_per_ray(rays, idx, verts, tris) -> float:
    tree = BVHTree.FromPolygons(verts.tolist(), tris.tolist(), all_triangles=True)
    o, d = rays.origins[idx].tolist(), rays.directions[idx].tolist()
    start = time.perf_counter()
    for a, b in zip(o, d, strict=True):
        tree.ray_cast(Vector(a), Vector(b))
    return (time.perf_counter() - start) / len(idx)


def embree(rays, verts, tris) -> dict | None:
    if not BENCH_PY.exists():
        return None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.npz"
        r = np.concatenate([rays.origins, rays.directions], axis=1).astype(np.float32)
        np.savez(path, vertices=verts, triangles=tris, rays=r)
        out = subprocess.run(
            [str(BENCH_PY), str(ROOT / "tools" / "bench_embree.py"), str(path)],
            capture_output=True,
            text=True,
            check=True,
        )
        return json.loads(out.stdout.strip().splitlines()[-1])


# -- the measurements --------------------------------------------------------------------


def traced(grid, shapes):
    """trace() of a camera frame's rays, the time spent making the rays in its timings."""
    start = time.perf_counter()
    rays = grid_rays(grid)
    made = time.perf_counter() - start
    result = trace(rays, shapes, complete=False)
    result.timings["rays"] = made
    return result


def frame(width: int, height: int, count: int, with_blender: bool) -> dict:
    """The whole analytic pass over a camera frame; Blender and Embree on the same scene."""
    shapes = primitives(count, cover=1.5)
    out = {"width": width, "height": height, "objects": count}
    if with_blender:
        blender_scene(shapes)
        verts, tris = world_triangles()
        out["triangles"] = len(tris)
    for ortho in (True, False):
        grid = camera(width, height, ortho)
        first, best, result, timings = best_of(lambda g=grid: traced(g, shapes))
        rays = result.rays
        row = {
            "analytic_first_s": first,
            "analytic_s": best,
            "rays": len(rays),
            "rays_s": timings["rays"],
            "depth_s": timings["cull_and_intersect"],
            "normals_s": timings["normals"],
            "hits": int((result.nearest >= 0).sum()),
            "pairs_tested": int(result.candidates_per_ray.sum()),
            "pairs": result.pairs,
        }
        result = None
        threads, workers.THREADS = workers.THREADS, 1
        try:  # the same pass on one thread: what the second one buys
            row["one_thread_s"] = best_of(lambda g=grid: traced(g, shapes))[1]
        finally:
            workers.THREADS = threads
        row["threads"] = threads
        if with_blender:
            idx = sample(rays, 20000)
            row["ray_cast_us_per_ray"] = 1e6 * scene_ray_cast_per_ray(rays, idx)
            row["ray_cast_frame_s"] = row["ray_cast_us_per_ray"] * 1e-6 * len(rays)
            row["bvhtree_us_per_ray"] = 1e6 * bvhtree_per_ray(rays, idx, verts, tris)
            row["embree"] = embree(rays, verts, tris)
        out["ortho" if ortho else "persp"] = row
    return out


def scaling(width: int, height: int, counts=(100, 1000), rounds: int = REPEATS) -> dict:
    """The frame pass with 100 and with 1,000 primitives covering the same area, runs of
    the two taken in turn so that both see the same machine; the best of each."""
    out = {}
    for ortho in (True, False):
        grid = camera(width, height, ortho)
        scenes = {m: primitives(m, cover=1.5) for m in counts}
        best = dict.fromkeys(counts, float("inf"))
        for _ in range(rounds):
            for m in counts:
                start = time.perf_counter()
                result = trace(grid_rays(grid), scenes[m], complete=False)
                best[m] = min(best[m], time.perf_counter() - start)
                del result
        out["ortho" if ortho else "persp"] = {
            "seconds": {str(m): best[m] for m in counts},
            "ratio": best[counts[1]] / best[counts[0]],
        }
    return out


def kinds_mix(width: int, height: int, count: int = 100, rounds: int = REPEATS) -> dict:
    """The frame pass on the seed's three kinds and on every kind mixed in (the same number
    of objects covering the same area), runs of the two in turn; the best of each."""
    from bench_scenes import ALL_KINDS, SEED_KINDS

    out = {}
    for ortho in (True, False):
        grid = camera(width, height, ortho)
        scenes = {
            "seed": primitives(count, 1.5, kinds=SEED_KINDS),
            "all": primitives(count, 1.5, kinds=ALL_KINDS),
        }
        best = dict.fromkeys(scenes, float("inf"))
        for _ in range(rounds):
            for key, shapes in scenes.items():
                start = time.perf_counter()
                result = trace(grid_rays(grid), shapes, complete=False)
                best[key] = min(best[key], time.perf_counter() - start)
                del result
        out["ortho" if ortho else "persp"] = {"seconds": best, "ratio": best["all"] / best["seed"]}
    return out


def peak_memory(width: int, height: int, count: int) -> dict:
    """Peak resident memory of the fast pass alone, in a fresh process."""
    # VmHWM, not ru_maxrss: Linux carries ru_maxrss over from the forking parent.
    code = (
        "import sys; sys.path.insert(0, %r); sys.path.insert(0, %r)\n"
        "hwm = lambda: next(int(x.split()[1]) for x in open('/proc/self/status')"
        " if x.startswith('VmHWM'))\n"
        "from bench_scenes import camera, primitives\n"
        "from addon.analytic.tracer import trace\n"
        "from addon.analytic.rays import grid_rays\n"
        "base = hwm()\n"
        "shapes = primitives(%d, 1.5)\n"
        "r = trace(grid_rays(camera(%d, %d, %s)), shapes, complete=False)\n"
        "print(base, hwm())\n"
    )
    out = {}
    for ortho in (True, False):
        src = code % (str(ROOT), str(ROOT / "tools"), count, width, height, ortho)
        done = subprocess.run(
            [sys.executable, "-c", src], capture_output=True, text=True, check=True
        )
        base, peak = map(int, done.stdout.split()[-2:])
        out["ortho" if ortho else "persp"] = {"peak_mb": peak / 1024, "baseline_mb": base / 1024}
    return out


def culling_modes(width: int, height: int, count: int) -> list:
    """Pairs tested and time for no culling, the seed's bounds, tight bounds, image space."""
    shapes = primitives(count, cover=1.5)
    grid = camera(width, height, ortho=True)
    rays = grid_rays(grid)
    flat = make_rays(rays.origins, rays.given, basis=rays.basis[:2])  # no grid: every pair
    packed = Packed(shapes)
    rows = []

    def no_culling():
        n = len(flat)
        depth = np.full(n, np.inf)
        for j in range(len(shapes)):
            t, _ = intersect(packed, flat.o, np.broadcast_to(flat.d, (3, n)), np.full(n, j))
            np.minimum(depth, t, out=depth)
        return depth

    first, best, _, _ = best_of(no_culling, 1)
    rows.append({"mode": "none", "pairs_tested": len(flat) * len(shapes), "seconds": best})
    for bounds in ("exercise", "tight"):
        first, best, r, _ = best_of(lambda b=bounds: trace(flat, shapes, b, complete=False), 1)
        rows.append(
            {"mode": bounds, "pairs_tested": int(r.candidates_per_ray.sum()), "seconds": best}
        )
    first, best, r, _ = best_of(lambda: trace(rays, shapes, "tight", complete=False), 1)
    rows.append(
        {
            "mode": "image-space (tight)",
            "pairs_tested": int(r.candidates_per_ray.sum()),
            "seconds": best,
        }
    )
    return rows


def precision(width: int, height: int, count: int) -> dict:
    shapes = primitives(count, cover=1.5)
    out = {}
    for ortho in (True, False):
        rays = grid_rays(camera(width, height, ortho))
        _, t64, a, _ = best_of(lambda r=rays: trace(r, shapes, complete=False), 2)
        _, t32, b, _ = best_of(
            lambda r=rays: trace(r, shapes, complete=False, precision="single"), 2
        )
        both = (a.nearest >= 0) & (b.nearest >= 0)
        same = both.copy()  # errors where both found the same object's surface
        same[both] = a.hit_obj[a.nearest[both]] == b.hit_obj[b.nearest[both]]
        ta, tb = a.hit_t[a.nearest[same]], b.hit_t[b.nearest[same]]
        na, nb = a.hit_normal[a.nearest[same]], b.hit_normal[b.nearest[same]]
        cos = np.clip(np.einsum("ij,ij->i", na, nb), -1, 1)
        out["ortho" if ortho else "persp"] = {
            "double_s": t64,
            "single_s": t32,
            "max_rel_distance_error": float(np.max(np.abs(tb - ta) / ta)),
            "max_normal_error_deg": float(np.degrees(np.arccos(cos)).max()),
            "hit_mask_differences": int(np.sum((a.nearest >= 0) != (b.nearest >= 0))),
            "different_object": int(
                np.sum(a.hit_obj[a.nearest[both]] != b.hit_obj[b.nearest[both]])
            ),
        }
    return out


def objects_sweep(width: int, height: int, counts: list[int]) -> list:
    rows = []
    for count in counts:
        shapes = primitives(count, cover=1.5)
        rays = grid_rays(camera(width, height, ortho=False))
        _, best, _, _ = best_of(lambda s=shapes, r=rays: trace(r, s, complete=False), 2)
        blender_scene(shapes)
        verts, tris = world_triangles()
        idx = sample(rays, 5000)
        e = embree(rays, verts, tris)
        rows.append(
            {
                "objects": count,
                "analytic_us_per_ray": 1e6 * best / len(rays),
                "ray_cast_us_per_ray": 1e6 * scene_ray_cast_per_ray(rays, idx),
                "embree_us_per_ray": 1e6 * e["cast_s"] / len(rays) if e else None,
            }
        )
    return rows


# The mesh-resolution sweep's primitives: one of each kind with a resolution (a box and
# a plane are exact at any), about 1 across, seen from -z.
SWEEP = {
    "sphere": Sphere("mesh", (0, 0, 0), 1.0),
    "ellipsoid": Ellipsoid(
        "mesh", (0, 0, 0), np.array([[1.0, 0.2, 0], [0, 0.6, 0.1], [0.1, 0, 1.3]])
    ),
    "cylinder": Cylinder("mesh", (0, -1, 0), (0, 1, 0), 1.0, True),
    "elliptic_cylinder": EllipticCylinder(
        "mesh", (0, -1, 0), np.array([[1.0, 0, 0.3], [0, 0, 2.0], [0, 0.6, 0]]), True
    ),
    "cone": Cone.right("mesh", (0, -1, 0), (0, 1, 0), 1.0, 0.0, True),
    "disc": Disc.spanned("mesh", (0, 0, 0), (1.0, 0, 0), (0, 0.8, 0.3)),
}


def mesh_sweep(segments: list[int], rays_per: int = 20000) -> list:
    """How fine must the mesh be: Blender's ray_cast on meshes of each kind and resolution
    against the exact primitive."""
    rows = []
    side = int(np.sqrt(rays_per))
    g = np.linspace(-1.2, 1.2, side)
    xy = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    rng = np.random.default_rng(3)
    for kind, shape in SWEEP.items():
        tilt = rng.normal(size=(len(xy), 3)) * 0.15
        rays = make_rays(np.c_[xy, np.full(len(xy), -5.0)], tilt + [0, 0, 1])
        exact = trace(rays, [shape], complete=True)
        _, analytic_s, _, _ = best_of(lambda r=rays, s=shape: trace(r, [s], complete=False), 2)
        for n in segments:
            blender_scene([shape], segments=n)
            obj = bpy.context.scene.objects[0]
            verts, tris = world_triangles()
            result = analyse_scene(bpy.context.scene, rays)
            cmp = result.comparison
            hits = exact.nearest >= 0
            all_idx = np.arange(len(rays))
            rows.append(
                {
                    "kind": kind,
                    "segments": n,
                    "triangles": len(tris),
                    "ray_cast_us_per_ray": 1e6 * scene_ray_cast_per_ray(rays, all_idx[:5000]),
                    "bvhtree_us_per_ray": 1e6 * bvhtree_per_ray(rays, all_idx[:5000], verts, tris),
                    "analytic_us_per_ray": 1e6 * analytic_s / len(rays),
                    "silhouette_miss_rate": float(np.sum(cmp.status == SILHOUETTE) / hits.sum()),
                    "worst_surface_distance": float(np.nanmax(cmp.surface_error)),
                    "worst_normal_deg": float(np.nanmax(cmp.normal_error_deg)),
                    "sagitta": result.objects[0].deviation.surface,
                    "disagreements": int(np.sum(~cmp.agree)),
                    "recognised": result.objects[0].kind,
                    "name": obj.name,
                }
            )
    return rows


def machine() -> dict:
    o3d = None
    if BENCH_PY.exists():
        o3d = (
            subprocess.run(
                [str(BENCH_PY), "-c", "import open3d; print(open3d.__version__)"],
                capture_output=True,
                text=True,
            ).stdout.strip()
            or None
        )
    return machine_basics() | {
        "numpy": np.__version__,
        "bpy": bpy.app.version_string,
        "open3d": o3d,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(ROOT / "docs"))
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    args = parser.parse_args()
    from addon.analytic.memory import own_process

    own_process()  # the kernels' memory as the command line has it (no huge-page faults)
    out = Path(args.out)
    (out / "bench").mkdir(parents=True, exist_ok=True)
    q = args.quick
    w, h = (480, 270) if q else (1920, 1080)
    results = {"machine": machine()}
    counts = [10, 30, 100] if q else [10, 30, 100, 300, 1000]
    segments = [8, 32] if q else [8, 16, 32, 64, 128, 256, 512]
    import bench_user

    scenes = tempfile.mkdtemp(prefix="bench-user-")
    user_counts, big = ((100,), 0) if q else ((100, 1000), 10_000)
    steps = [
        ("user", lambda: bench_user.run(Path(scenes), user_counts, big)),
        ("frame_100", lambda: frame(w, h, 100, True)),
        ("scaling", lambda: scaling(w, h)),
        ("kinds", lambda: kinds_mix(w, h)),
        ("memory_4k_1000", lambda: peak_memory(*((960, 540) if q else (3840, 2160)), 1000)),
        ("culling", lambda: culling_modes(w // 2, h // 2, 100)),
        ("precision", lambda: precision(w, h, 100)),
        ("objects", lambda: objects_sweep(w // 2, h // 2, counts)),
        ("mesh", lambda: mesh_sweep(segments, 2500 if q else 20000)),
    ]
    for name, step in steps:
        start = time.perf_counter()
        print(f"bench: {name} ...", file=sys.stderr, flush=True)
        results[name] = step()
        print(f"bench: {name} done in {time.perf_counter() - start:.0f} s", file=sys.stderr)
    results["peak_rss_mb_of_bench"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    (out / "bench" / "results.json").write_text(json.dumps(results, indent=1))
    if BENCH_PY.exists():
        subprocess.run(
            [
                str(BENCH_PY),
                str(ROOT / "tools" / "bench_plot.py"),
                str(out / "bench" / "results.json"),
                str(out / "benchmarks.png"),
            ],
            check=True,
        )
    from bench_report import write_markdown

    write_markdown(results, out / "BENCHMARKS.md")
    print(f"bench: wrote {out / 'BENCHMARKS.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
