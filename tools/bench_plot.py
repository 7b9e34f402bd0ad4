"""The benchmark plot, from docs/bench/results.json and, where make bench has written it,
docs/bench/scatter.json beside it (runs in .venv-bench: matplotlib)."""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(results_path: str, png_path: str) -> None:
    r = json.load(open(results_path))
    scatter_path = Path(results_path).with_name("scatter.json")
    scatter = json.loads(scatter_path.read_text()) if scatter_path.exists() else None
    panels = 4 if scatter else 3
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 4.5))
    a, b, c = axes[:3]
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
    if scatter:
        scatter_panel(axes[3], scatter)
    fig.suptitle(
        f"{r['machine']['cpu']}, {r['machine']['cores']} cores — bpy "
        f"{r['machine']['bpy']}, numpy {r['machine']['numpy']}"
    )
    fig.tight_layout()
    fig.savefig(png_path, dpi=90)


def scatter_panel(ax, scatter: dict) -> None:
    """Whole validate commands against the instances of a scatter, per prototype: the
    time a user waits at Full HD with Blender's comparison and without it."""
    markers = {"sphere": "o", "cube": "s", "cylinder": "^"}
    kinds = list(dict.fromkeys(row["kind"] for row in scatter["rows"]))
    for k, kind in enumerate(kinds):
        colour = f"C{k}"
        rows = sorted(
            (x for x in scatter["rows"] if x["kind"] == kind), key=lambda x: x["instances"]
        )
        n = [x["instances"] for x in rows]
        mark = markers.get(kind, "x")
        ax.loglog(
            n,
            [x["bvh"]["full"]["median_s"] for x in rows],
            mark + "-",
            color=colour,
            label=f"{kind}: bvh",
        )
        ax.loglog(
            n,
            [x["none"]["full"]["median_s"] for x in rows],
            mark + "--",
            color=colour,
            label=f"{kind}: none",
        )
    v = scatter["versions"]
    ax.set(
        xlabel="instances (Geometry Nodes scatter)",
        ylabel="s, whole validate command, Full HD",
        title=f"Scatters (bpy {v['bpy']}, {scatter['machine']['date']})",
    )
    ax.legend(fontsize=8)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
