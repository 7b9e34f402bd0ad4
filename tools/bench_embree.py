"""Embree, through Open3D's RaycastingScene, on triangles and rays from tools/bench.py.

Runs in .venv-bench (Open3D needs its own numpy). Reads an .npz with ``vertices``
(V, 3), ``triangles`` (T, 3) and ``rays`` (n, 6) float32; prints JSON timings.
"""

import json
import sys
import time

import numpy as np
import open3d as o3d


def main(path: str, repeats: int = 3) -> None:
    data = np.load(path)
    scene = o3d.t.geometry.RaycastingScene()
    start = time.perf_counter()
    scene.add_triangles(
        o3d.core.Tensor(data["vertices"].astype(np.float32)),
        o3d.core.Tensor(data["triangles"].astype(np.uint32)),
    )
    rays = o3d.core.Tensor(data["rays"].astype(np.float32))
    scene.cast_rays(rays[:1])  # builds the BVH
    build = time.perf_counter() - start
    times, hits = [], 0
    for _ in range(repeats):
        start = time.perf_counter()
        result = scene.cast_rays(rays)
        times.append(time.perf_counter() - start)
        hits = int(np.isfinite(result["t_hit"].numpy()).sum())
    print(
        json.dumps(
            {"build_s": build, "cast_s": min(times), "hits": hits, "open3d": o3d.__version__}
        )
    )


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3)
