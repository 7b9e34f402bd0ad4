"""Mitsuba 3's scene.ray_intersect on a scene and rays from tools/bench_peer.py.

Runs in .venv-bench (Mitsuba and Dr.Jit are bench-only). Reads an .npz with ``rays``
(n, 6) float32 (origin, direction) and ``scene`` (a JSON string: Mitsuba shapes as
plain data, each ``{"type", "to_world" (4x4 rows) or params, "owner"}``, and shape groups
of canonical shapes that instances place); casts every ray at once in the given variant;
writes ``owner`` (int32, -1 on a miss), ``t``, ``point`` and ``normal`` (float32) of each
ray's hit to the output .npz and prints one line of JSON timings.

Exits non-zero with one line on stderr if Mitsuba, the variant or libLLVM is missing.
"""

from __future__ import annotations

import ctypes.util
import json
import os
import statistics
import sys
import time

import numpy as np

if "DRJIT_LIBLLVM_PATH" not in os.environ:  # Dr.Jit looks for libLLVM itself; name Debian's
    found = ctypes.util.find_library("LLVM-15")
    if found:
        os.environ["DRJIT_LIBLLVM_PATH"] = found

try:
    import drjit as dr
    import mitsuba as mi
except ImportError as exc:
    sys.exit(f"bench_mitsuba: cannot import Mitsuba 3 ({exc}); make .venv-bench/.installed")


def transform(rows) -> mi.ScalarTransform4f:
    return mi.ScalarTransform4f(np.asarray(rows, dtype=np.float64).tolist())


def shape_dict(spec: dict) -> dict:
    """One Mitsuba shape (or instance) from the plain description."""
    out = {k: v for k, v in spec.items() if k not in ("owner", "to_world", "group")}
    if "to_world" in spec:
        out["to_world"] = transform(spec["to_world"])
    if spec["type"] == "instance":
        out["shapegroup"] = {"type": "ref", "id": spec["group"]}
    return out


def load(description: dict):
    """The scene, and a table from Dr.Jit's shape registry ids to owner primitives."""
    scene = {"type": "scene"}
    for gid, members in description["groups"].items():
        scene[gid] = {"type": "shapegroup"}
        for j, spec in enumerate(members):
            scene[gid][f"{gid}_{j}"] = shape_dict(spec)
    owners = {}
    for spec in description["shapes"]:
        scene[spec["id"]] = shape_dict({k: v for k, v in spec.items() if k != "id"})
        owners[spec["id"]] = spec["owner"]
    scene = mi.load_dict(scene)
    ids, own = [], []
    for shape in scene.shapes():
        if shape.id() in owners:
            ids.append(int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0]))
            own.append(owners[shape.id()])
    table = np.full(max(ids) + 1, -1, dtype=np.int32)
    table[ids] = own
    return scene, table


def start(variant: str) -> None:
    """The variant, its LLVM back end started; one line and exit 1 if it cannot be."""
    try:
        mi.set_variant(variant)
        dr.eval(dr.arange(mi.Float, 4) + 1)
    except Exception as exc:  # noqa: BLE001 (one line, whatever Dr.Jit raised)
        sys.exit(f"bench_mitsuba: variant {variant} unavailable: {exc}".splitlines()[0])
    mi.set_log_level(mi.LogLevel.Error)


def main(path: str, out_path: str, variant: str, repeats: int) -> None:
    start(variant)
    data = np.load(path)
    description = json.loads(str(data["scene"]))
    r = np.ascontiguousarray(data["rays"], dtype=np.float32)

    clock = time.perf_counter()
    scene, table = load(description)
    build = time.perf_counter() - clock

    clock = time.perf_counter()
    ray = mi.Ray3f(
        mi.Point3f(*(mi.Float(r[:, i]) for i in range(3))),
        mi.Vector3f(*(mi.Float(r[:, i]) for i in range(3, 6))),
    )
    dr.eval(ray)
    dr.sync_thread()
    rays_in = time.perf_counter() - clock

    def cast():
        si = scene.ray_intersect(ray)
        out = (
            si.t,
            si.p,
            si.n,
            dr.reinterpret_array(mi.UInt32, si.shape),
            dr.reinterpret_array(mi.UInt32, si.instance),
        )
        dr.eval(*out)
        dr.sync_thread()
        return out

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()  # clears it
    clock = time.perf_counter()
    out = cast()
    first = time.perf_counter() - clock
    kernels = [k for k in dr.kernel_history() if "codegen_time" in k]
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    times = []
    for _ in range(repeats):
        out = None
        clock = time.perf_counter()
        out = cast()
        times.append(time.perf_counter() - clock)

    clock = time.perf_counter()
    t, p, n, shape, inst = (x.numpy() for x in out)
    results_out = time.perf_counter() - clock
    key = np.where(inst != 0, inst, shape).astype(np.int64)
    owner = np.where(
        np.isfinite(t) & (key > 0) & (key < len(table)), table[np.clip(key, 0, len(table) - 1)], -1
    )
    np.savez(
        out_path,
        owner=owner.astype(np.int32),
        t=t.astype(np.float32),
        point=np.asarray(p, np.float32).T,
        normal=np.asarray(n, np.float32).T,
    )
    print(
        json.dumps(
            {
                "variant": variant,
                "mitsuba": mi.__version__,
                "drjit": dr.__version__,
                "llvm": ".".join(map(str, dr.detail.llvm_version())),
                "libllvm": os.environ.get("DRJIT_LIBLLVM_PATH"),
                "embree": bool(mi.MI_ENABLE_EMBREE),
                "threads": dr.thread_count(),
                "numpy": np.__version__,
                "scene_build_s": build,
                "rays_in_s": rays_in,
                "results_out_s": results_out,
                "first_s": first,
                "steady_best_s": min(times),
                "steady_median_s": statistics.median(times),
                "steady_all_s": times,
                "kernels_first": len(kernels),
                "codegen_s": sum(k["codegen_time"] for k in kernels) * 1e-3,
                "backend_compile_s": sum(k.get("backend_time", 0.0) for k in kernels) * 1e-3,
                "kernels_cached": sum(bool(k.get("cache_hit")) for k in kernels),
                "shapes": len(scene.shapes()),
                "rays": len(r),
                "hits": int((owner >= 0).sum()),
            }
        )
    )


if __name__ == "__main__":
    if sys.argv[1:2] == ["--check"]:  # the variant runs here: print the versions
        start(sys.argv[2] if len(sys.argv) > 2 else "llvm_ad_rgb")
        print(json.dumps({"mitsuba": mi.__version__, "drjit": dr.__version__}))
        sys.exit(0)
    main(
        sys.argv[1],
        sys.argv[2],
        sys.argv[3] if len(sys.argv) > 3 else "llvm_ad_rgb",
        int(sys.argv[4]) if len(sys.argv) > 4 else 7,
    )
