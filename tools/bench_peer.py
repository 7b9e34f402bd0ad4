"""make bench-peer: the analytic frame pass beside its closest peer, Mitsuba 3.

Mitsuba 3 is an analytic ray tracer too: its sphere, cylinder (an open tube), disk and
rectangle are intersected by formula, not as meshes. Here it casts the bench's
100-primitive Full-HD frame (orthographic and perspective) with ``scene.ray_intersect``
over every ray at once, in its ``llvm_ad_rgb`` variant (float32, JIT-compiled by LLVM,
Embree for the traversal), in .venv-bench (tools/bench_mitsuba.py, a subprocess). The
analytic pass runs on the same rays in this process.

Written: docs/bench/peer.json (every figure, the machine and the versions) and
docs/PEER.md (made from it). The rays where the two hit different primitives (or one
misses) are judged by the 60-digit reference of tests/helpers/reference.py.

No file is written unless every measurement ran: without Mitsuba it exits non-zero
with one line.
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
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "tools")]

import mpmath as mp  # noqa: E402
from bench_scenes import ALL_KINDS, SEED_KINDS, camera, primitives  # noqa: E402
from helpers.reference import hit  # noqa: E402
from machine import machine as machine_basics  # noqa: E402

from addon.analytic import workers  # noqa: E402
from addon.analytic.kinds import (  # noqa: E402
    Box,
    Cylinder,
    Disc,
    Ellipsoid,
    EllipticCylinder,
    Plane,
    Sphere,
    table_name,
)
from addon.analytic.rays import grid_rays  # noqa: E402
from addon.analytic.tracer import trace  # noqa: E402

BENCH_PY = ROOT / ".venv-bench" / "bin" / "python"
PEER = ROOT / "tools" / "bench_mitsuba.py"
VARIANT = "llvm_ad_rgb"
REPEATS = 7  # warm runs, as tools/bench.py times the frame pass
ROUNDS = 5  # of both, in turn (the published run used these defaults)
WORST = 12  # agreeing rays of the largest distance difference checked against the reference

# What Mitsuba 3 intersects by formula: every kind of the bench but the cone.
LEFT_OUT = {
    "cone": "Mitsuba 3 has no analytic cone (only a mesh would do), so cones are "
    "left out of the scene rather than set against triangles"
}
PEER_KINDS = tuple(k for k in ALL_KINDS if k not in LEFT_OUT)
SCENES = {
    "peer": ("every kind Mitsuba has analytically", PEER_KINDS),
    "seed": ("the frame of docs/BENCHMARKS.md: spheres, capped cylinders, boxes", SEED_KINDS),
}


class PeerError(RuntimeError):
    """Mitsuba could not be run: reported in one line, nothing written."""


# -- the scene as Mitsuba shapes ---------------------------------------------------------


def _affine(linear, origin) -> list:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = linear, origin
    return m.tolist()


def _across(k) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to the unit vector k and to each other."""
    u = np.cross(k, [1.0, 0, 0] if abs(k[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    return u, np.cross(k, u)


# Mitsuba's sphere keeps a centre and a radius only (it warns of, and ignores, any other
# map): an ellipsoid is an instance of the unit sphere under its affine map.
GROUPS = {"unit_sphere": [{"type": "sphere"}]}


def mitsuba_shapes(index: int, s) -> list[dict]:
    """The Mitsuba shapes of one primitive, each naming it as its owner."""
    out = []

    def add(spec):
        out.append({"id": f"p{index:04d}_{len(out)}", "owner": index, **spec})

    if isinstance(s, Sphere):
        add({"type": "sphere", "center": s.center.tolist(), "radius": float(s.radius)})
    elif isinstance(s, Cylinder):
        add(
            {
                "type": "cylinder",
                "p0": s.c1.tolist(),
                "p1": s.c2.tolist(),
                "radius": float(s.radius),
            }
        )
        if s.capped:  # Mitsuba's cylinder is an open tube: a disk on each end
            k = (s.c2 - s.c1) / np.linalg.norm(s.c2 - s.c1)
            u, v = _across(k)
            for c in (s.c1, s.c2):
                add(
                    {
                        "type": "disk",
                        "to_world": _affine(np.stack([u * s.radius, v * s.radius, k], axis=1), c),
                    }
                )
    elif isinstance(s, Box):  # six rectangles ([-1, 1]^2 each) on the faces
        e = np.asarray(s.edges)
        for i in range(3):
            j, k = [a for a in range(3) if a != i]
            for side in (0.0, 1.0):
                centre = s.apex + side * e[i] + (e[j] + e[k]) / 2
                add(
                    {
                        "type": "rectangle",
                        "to_world": _affine(np.stack([e[j] / 2, e[k] / 2, e[i]], axis=1), centre),
                    }
                )
    elif isinstance(s, Plane):  # the canonical [0, 1]^2 is Mitsuba's [-1, 1]^2 halved
        a = s.axes
        add(
            {
                "type": "rectangle",
                "to_world": _affine(a * [0.5, 0.5, 1.0], s.origin + (a[:, 0] + a[:, 1]) / 2),
            }
        )
    elif isinstance(s, Ellipsoid):
        add({"type": "instance", "group": "unit_sphere", "to_world": _affine(s.axes, s.origin)})
    elif isinstance(s, (EllipticCylinder, Disc)):
        # Mitsuba's cylinder (x^2 + y^2 = 1, 0 <= z <= 1) and disk (x^2 + y^2 <= 1, z = 0)
        # are this project's canonical ones: intersected, bounded and given normals through
        # the whole to_world map, which may be any affine one (Mitsuba warns that its
        # sampling assumes no shear or uneven scale; casting rays needs none of that).
        # An instance of the unit shape would do too, and cast slower.
        if isinstance(s, Disc):
            add({"type": "disk", "to_world": _affine(s.axes, s.origin)})
        else:
            add({"type": "cylinder", "to_world": _affine(s.axes, s.origin)})
            for z in (0.0, 1.0) if s.capped else ():
                add({"type": "disk", "to_world": _affine(s.axes, s.origin + z * s.axes[:, 2])})
    else:
        raise TypeError(f"{type(s).__name__} has no analytic Mitsuba shape")
    return out


def mitsuba_scene(shapes: list) -> dict:
    specs = [spec for i, s in enumerate(shapes) for spec in mitsuba_shapes(i, s)]
    used = {spec["group"] for spec in specs if spec["type"] == "instance"}
    return {"shapes": specs, "groups": {g: GROUPS[g] for g in sorted(used)}}


def peer(rays32: np.ndarray, description: dict, repeats: int, home: Path) -> tuple[dict, dict]:
    """Mitsuba's cast in .venv-bench: (its timings, its per-ray hits). ``home`` is the HOME
    it runs with, whose .drjit holds Dr.Jit's kernel cache: empty, the first call compiles;
    from an earlier run, it loads the kernel from there."""
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "scene.npz", Path(tmp) / "hits.npz"
        np.savez(src, rays=rays32, scene=json.dumps(description))
        done = subprocess.run(
            [str(BENCH_PY), str(PEER), str(src), str(dst), VARIANT, str(repeats)],
            capture_output=True,
            text=True,
            env={**os.environ, "HOME": str(home)},
        )
        if done.returncode != 0:
            lines = (done.stderr.strip() or done.stdout.strip() or "no output").splitlines()
            raise PeerError(lines[-1])
        stats = json.loads(done.stdout.strip().splitlines()[-1])
        with np.load(dst) as f:
            hits = {k: f[k] for k in f.files}
    return stats, hits


def check() -> None:
    """Mitsuba imports and its variant runs, before anything is measured."""
    if not BENCH_PY.exists():
        raise PeerError(f"{BENCH_PY.relative_to(ROOT)} is missing: make .venv-bench/.installed")
    done = subprocess.run(
        [str(BENCH_PY), str(PEER), "--check", VARIANT], capture_output=True, text=True
    )
    if done.returncode != 0:
        raise PeerError((done.stderr.strip() or "no output").splitlines()[-1])


# -- the analytic pass -------------------------------------------------------------------


def timed(fn, repeats: int) -> dict:
    start = time.perf_counter()
    fn()
    first = time.perf_counter() - start
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
        del result
    return {
        "first_s": first,
        "best_s": min(times),
        "median_s": statistics.median(times),
        "all_s": times,
    }


def per_ray(result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(object or -1, distance or inf, normal) of each ray's nearest hit."""
    k = result.nearest
    hit_ = k >= 0
    obj = np.where(hit_, result.hit_obj[np.where(hit_, k, 0)], -1)
    t = np.where(hit_, result.hit_t[np.where(hit_, k, 0)], np.inf)
    n = np.where(hit_[:, None], result.hit_normal[np.where(hit_, k, 0)], np.nan)
    return obj, t, n


# -- the reference -----------------------------------------------------------------------


def reference_nearest(shapes, spheres, o, d) -> tuple[int, mp.mpf | None, dict]:
    """The 60-digit nearest hit of the ray (o, d) among the shapes: (object or -1, t,
    every object's t). Objects whose bounding sphere the ray's line clearly misses are
    skipped (in double, with a margin)."""
    du = d / np.linalg.norm(d)
    ts = {}
    for j, (c, r) in enumerate(spheres):
        f = c - o
        if np.linalg.norm(f - (f @ du) * du) > r * (1 + 1e-6) + 1e-9:
            continue
        h = hit(shapes[j], o, d)
        if h is not None:
            ts[j] = h[0]
    if not ts:
        return -1, None, ts
    j = min(ts, key=ts.get)
    return j, ts[j], ts


def judge(shapes, spheres, rays, rays32, i, a, m) -> dict:
    """Who of the two the reference sides with on ray i: a, m are (object, t)."""
    o, d = rays.origins[i], rays.directions[i]
    ref, t, ts = reference_nearest(shapes, spheres, o, d)
    ref32, _, _ = reference_nearest(
        shapes, spheres, rays32[i, :3].astype(float), rays32[i, 3:].astype(float)
    )
    side = "analytic" if ref == a[0] else "mitsuba" if ref == m[0] else "neither"
    gap = None  # how far apart, by the reference, the two answers' surfaces are on this ray
    if a[0] >= 0 and m[0] >= 0 and a[0] in ts and m[0] in ts:
        gap = float(abs(ts[a[0]] - ts[m[0]]))
    kind = [table_name(type(shapes[j])) if j >= 0 else None for j in (a[0], m[0], ref)]
    # By the reference: does the ray meet each answer's primitive at all?
    meets = [None if j < 0 else bool(j in ts) for j in (a[0], m[0])]
    return {
        "ray": int(i),
        "analytic": {"object": int(a[0]), "kind": kind[0], "t": _f(a[1])},
        "mitsuba": {"object": int(m[0]), "kind": kind[1], "t": _f(m[1])},
        "reference": {"object": int(ref), "kind": kind[2], "t": None if t is None else float(t)},
        "reference_float32_ray": int(ref32),
        "reference_gap": gap,
        "sided_with": side,
        "reference_meets": {"analytic": meets[0], "mitsuba": meets[1]},
    }


def _f(x) -> float | None:
    return float(x) if np.isfinite(x) else None


def quantiles(x: np.ndarray) -> dict:
    if len(x) == 0:
        return {}
    q = np.quantile(x, [0.5, 0.9, 0.99, 0.999])
    return {
        "median": float(q[0]),
        "p90": float(q[1]),
        "p99": float(q[2]),
        "p99.9": float(q[3]),
        "max": float(x.max()),
    }


def agreement(shapes, rays, rays32, ours, theirs) -> dict:
    a_obj, a_t, a_n = ours
    m_obj, m_t, m_n = theirs["owner"], theirs["t"].astype(float), theirs["normal"].astype(float)
    same = (a_obj == m_obj) & (a_obj >= 0)
    differ = a_obj != m_obj
    out = {
        "rays": len(a_obj),
        "both_hit_same": int(same.sum()),
        "both_miss": int(((a_obj < 0) & (m_obj < 0)).sum()),
        "disagree": int(differ.sum()),
        "only_analytic_hits": int((differ & (m_obj < 0)).sum()),
        "only_mitsuba_hits": int((differ & (a_obj < 0)).sum()),
        "different_objects": int((differ & (a_obj >= 0) & (m_obj >= 0)).sum()),
    }
    keys = np.array([table_name(type(s)) for s in shapes])
    dt = np.abs(m_t[same] - a_t[same])
    rel = dt / a_t[same]
    cos = np.abs(np.einsum("ij,ij->i", a_n[same], m_n[same]) / np.linalg.norm(m_n[same], axis=1))
    angle = np.degrees(np.arccos(np.clip(cos, 0, 1)))
    out["distance_abs"] = quantiles(dt)
    out["distance_rel"] = quantiles(rel)
    out["normal_deg"] = quantiles(angle)
    # Same primitive, another point of it: one side entered by another face or the far side
    out["same_object_rel_over_1e-3"] = int((rel > 1e-3).sum())
    out["same_object_normal_over_1deg"] = int((angle > 1).sum())
    owner = keys[a_obj[same]]
    out["by_kind"] = {
        k: {
            "rays": int((owner == k).sum()),
            "distance_abs_max": float(dt[owner == k].max()),
            "distance_rel_max": float(rel[owner == k].max()),
            "normal_deg_max": float(angle[owner == k].max()),
        }
        for k in sorted(set(owner.tolist()))
    }
    spheres = [(np.asarray(c, float), float(r)) for c, r in (s.bounding_sphere() for s in shapes)]
    idx = np.flatnonzero(differ)
    out["judged"] = [
        judge(shapes, spheres, rays, rays32, i, (a_obj[i], a_t[i]), (m_obj[i], m_t[i])) for i in idx
    ]
    sides = [j["sided_with"] for j in out["judged"]]
    out["sided_with"] = {s: sides.count(s) for s in ("analytic", "mitsuba", "neither")}
    out["float32_ray_sides_with_mitsuba"] = sum(
        j["reference_float32_ray"] == j["mitsuba"]["object"] for j in out["judged"]
    )
    # The largest distance differences where the two agree on the object: whose error?
    ray_of = np.flatnonzero(same)
    worst = ray_of[np.argsort(dt)[::-1][:WORST]]
    rows = []
    for i in worst:
        h = hit(shapes[a_obj[i]], rays.origins[i], rays.directions[i])
        ref_t = mp.mpf(0) if h is None else h[0]
        rows.append(
            {
                "ray": int(i),
                "kind": table_name(type(shapes[a_obj[i]])),
                "t": float(a_t[i]),
                "analytic_error": float(abs(mp.mpf(float(a_t[i])) - ref_t)),
                "mitsuba_error": float(abs(mp.mpf(float(m_t[i])) - ref_t)),
                "reference_hit": h is not None,
            }
        )
    out["worst_distance"] = rows
    return out


# -- one frame ---------------------------------------------------------------------------


def frame(kinds, width, height, ortho, repeats, rounds) -> dict:
    """One projection: ``rounds`` rounds, each timing the analytic pass and then Mitsuba
    (``repeats`` warm runs each), so that both see the same machine; the first round's
    Mitsuba compiles its kernel, the later ones load it from Dr.Jit's disk cache."""
    shapes = primitives(100, cover=1.5, kinds=kinds)
    grid = camera(width, height, ortho)
    rays = grid_rays(grid)
    rays32 = np.concatenate([rays.origins, rays.directions], axis=1).astype(np.float32)
    description = mitsuba_scene(shapes)
    passes, traces, casts = [], [], []
    with tempfile.TemporaryDirectory() as home:
        for _ in range(rounds):
            passes.append(timed(lambda: trace(grid_rays(grid), shapes, complete=False), repeats))
            traces.append(timed(lambda: trace(rays, shapes, complete=False), repeats))
            stats, theirs = peer(rays32, description, repeats, Path(home))
            casts.append(stats)
    result = trace(rays, shapes, complete=False)
    ours = per_ray(result)
    result = None
    mitsuba = dict(casts[0])
    mitsuba["steady_all_s"] = [t for c in casts for t in c["steady_all_s"]]
    mitsuba["steady_best_s"] = min(mitsuba["steady_all_s"])
    mitsuba["steady_median_s"] = statistics.median(mitsuba["steady_all_s"])
    mitsuba["compile_first_s"] = casts[0]["first_s"]  # an empty kernel cache
    mitsuba["cached_first_s"] = [c["first_s"] for c in casts[1:]]
    mitsuba["per_round"] = [
        {
            k: c[k]
            for k in (
                "first_s",
                "kernels_first",
                "kernels_cached",
                "codegen_s",
                "backend_compile_s",
                "steady_best_s",
                "scene_build_s",
            )
        }
        for c in casts
    ]
    return {
        "rays": len(rays),
        "objects": len(shapes),
        "rounds": rounds,
        "repeats": repeats,
        "mitsuba_shapes": len(description["shapes"]),
        "mitsuba_shape_types": dict(Counter(x["type"] for x in description["shapes"])),
        "analytic": {
            "pass": merged(passes),
            "trace_only": merged(traces),
            "threads": workers.THREADS,
            "hits": int((ours[0] >= 0).sum()),
        },
        "mitsuba": mitsuba,
        "agreement": agreement(shapes, rays, rays32, ours, theirs),
        "load": load_now(),
    }


def merged(runs: list[dict]) -> dict:
    every = [t for r in runs for t in r["all_s"]]
    return {
        "first_s": runs[0]["first_s"],
        "best_s": min(every),
        "median_s": statistics.median(every),
        "all_s": every,
    }


def load_now() -> dict:
    """The machine's load when a projection ended: another process on the 2 cores moves
    every figure."""
    out = {"loadavg": open("/proc/loadavg").read().split()[:3]}
    try:
        out["cpu_pressure"] = open("/proc/pressure/cpu").readline().strip()
    except OSError:
        pass
    return out


def machine() -> dict:
    return machine_basics() | {"numpy": np.__version__, "mpmath": mp.__version__}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "docs"))
    parser.add_argument("--quick", action="store_true", help="480 x 270, for a smoke test")
    parser.add_argument("--repeats", type=int, default=REPEATS)
    parser.add_argument("--rounds", type=int, default=ROUNDS)
    parser.add_argument("--scenes", nargs="+", choices=sorted(SCENES), default=list(SCENES))
    args = parser.parse_args()
    w, h = (480, 270) if args.quick else (1920, 1080)
    results = {
        "machine": machine(),
        "variant": VARIANT,
        "width": w,
        "height": h,
        "left_out": LEFT_OUT,
        "scenes": {},
    }
    try:
        check()
        for name in args.scenes:
            label, kinds = SCENES[name]
            scene = results["scenes"][name] = {"label": label, "kinds": list(kinds)}
            for ortho in (True, False):
                view = "ortho" if ortho else "persp"
                start = time.perf_counter()
                print(f"bench-peer: {name} {view} ...", file=sys.stderr, flush=True)
                scene[view] = frame(kinds, w, h, ortho, args.repeats, args.rounds)
                print(
                    f"bench-peer: {name} {view} done in {time.perf_counter() - start:.0f} s",
                    file=sys.stderr,
                )
    except PeerError as exc:
        sys.exit(f"bench-peer: Mitsuba 3 could not run, nothing written: {exc}")
    m = results["scenes"][args.scenes[0]]["ortho"]["mitsuba"]
    results["machine"].update(
        {k: m[k] for k in ("mitsuba", "drjit", "llvm", "libllvm", "embree", "threads")}
    )
    results["machine"]["numpy_bench"] = m["numpy"]
    out = Path(args.out)
    (out / "bench").mkdir(parents=True, exist_ok=True)
    (out / "bench" / "peer.json").write_text(json.dumps(results, indent=1))
    from bench_peer_report import write_markdown

    write_markdown(results, out / "PEER.md")
    print(f"bench-peer: wrote {out / 'PEER.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
