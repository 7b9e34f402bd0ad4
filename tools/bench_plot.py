"""The benchmark plot, from docs/bench/results.json (runs in .venv-bench: matplotlib)."""

import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(results_path: str, png_path: str) -> None:
    r = json.load(open(results_path))
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(15, 4.5))
    rows = r["objects"]
    n = [x["objects"] for x in rows]
    a.loglog(n, [x["analytic_us_per_ray"] for x in rows], "o-", label="analytic (numpy)")
    a.loglog(n, [x["ray_cast_us_per_ray"] for x in rows], "s-", label="Blender Scene.ray_cast")
    if all(x["embree_us_per_ray"] for x in rows):
        a.loglog(n, [x["embree_us_per_ray"] for x in rows], "^-", label="Embree (Open3D)")
    a.set(xlabel="objects in the scene", ylabel="µs per ray", title="Time per ray")
    a.legend()
    markers = ("o-", "s-", "^-", "v-", "D-", "x-", "+-")
    kinds = list(dict.fromkeys(x["kind"] for x in r["mesh"]))
    for kind, marker in zip(kinds, markers, strict=False):
        m = [x for x in r["mesh"] if x["kind"] == kind]
        seg = [x["segments"] for x in m]
        b.loglog(seg, [x["worst_surface_distance"] for x in m], marker, label=f"{kind}: worst gap")
        c.loglog(seg, [x["ray_cast_us_per_ray"] for x in m], marker, label=f"{kind}: ray_cast")
        c.loglog(
            seg, [x["bvhtree_us_per_ray"] for x in m], marker[0] + "--", label=f"{kind}: BVHTree"
        )
    b.set(
        xlabel="mesh segments",
        ylabel="worst distance to the exact surface (r = 1)",
        title="Mesh accuracy",
    )
    b.legend()
    c.axhline(r["mesh"][0]["analytic_us_per_ray"], color="k", lw=1, label="analytic")
    c.set(xlabel="mesh segments", ylabel="µs per ray", title="Cost of a finer mesh")
    c.legend(fontsize=8)
    fig.suptitle(
        f"{r['machine']['cpu']}, {r['machine']['cores']} cores — bpy "
        f"{r['machine']['bpy']}, numpy {r['machine']['numpy']}"
    )
    fig.tight_layout()
    fig.savefig(png_path, dpi=90)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
