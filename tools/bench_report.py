"""docs/BENCHMARKS.md from the results of tools/bench.py (nothing here is typed by hand)."""

from __future__ import annotations

from pathlib import Path

from bench_user import AGREEMENT

GOAL_FRAME_S = 0.15
GOAL_RAY_CAST_RATIO = 300
GOAL_SCALING = 2.0
GOAL_MEMORY_MB = 1024


def _f(x, digits: int = 3) -> str:
    if x is None:
        return "—"
    if isinstance(x, int):
        return f"{x:,}"
    return f"{x:.{digits}g}"


def _met(ok: bool) -> str:
    return "met" if ok else "**not met**"


def user_section(u: dict) -> list[str]:
    """The headline: whole commands as a user runs them (tools/bench_user.py)."""
    g, sizes = u["goals"], u["sizes"]
    counts = sorted(sizes, key=int)
    cols = " | ".join(f"{int(n):,} primitives" for n in counts)
    lines = [
        "## What a user waits for",
        "",
        "Whole commands, each in a fresh process as a user runs it (Python starting, bpy "
        "imported, the file opened, recognised, cast, compared, the report written), on "
        "Full-HD perspective frames of the bench's scenes of every kind (32-segment "
        f"meshes); the median of {u['repeats']} runs. *Beyond a stride-64 run*: less the "
        "same file's stride-64 run, the fixed cost of starting Blender and reading the file."
        + (f" Measured {u['measured']}." if u.get("measured") else "")
        + " On this shared 2-core virtual machine whole commands vary by up to a second or"
        " two between runs of the bench (a cold process's page faults most of all): a"
        " difference of two medians, as *beyond a stride-64 run*, can even come out negative.",
        "",
        f"| | {cols} | goal |",
        "| --- | " + " | ".join("---" for _ in counts) + " | --- |",
    ]

    def row(label, get, goal=None, digits=3, unit=" s"):
        cells = []
        for n in counts:
            try:
                v = get(sizes[n])
            except (KeyError, TypeError):
                v = None
            cells.append("—" if v is None else f"{v:.{digits}g}{unit}")
        goals = goal or ""
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {goals} |")

    def each_size(limits, value, unit=" s") -> str:
        """Each size's goal and whether it is met: "≤ 3 s met, ≤ 5 s **not met**"."""
        return ", ".join(
            f"≤ {limits(n):g}{unit} {_met(value(sizes[n]) <= limits(n))}" for n in counts
        )

    def goal(key, unit=" s"):
        return each_size(lambda n: g[key][int(n)], lambda x: x[key + "_s"], unit)

    # JSON made the sizes' keys strings: numbers again (named keys, as report_mb's, stay).
    def keyed(v):
        return {int(a) if str(a).isdigit() else a: b for a, b in v.items()}

    g = {k: keyed(v) if isinstance(v, dict) else v for k, v in g.items()}
    row("`validate --stride 64 --compare none`", lambda x: x["stride64"]["median_s"])
    row("`validate --compare none`, Full HD", lambda x: x["none"]["median_s"])
    row("… beyond a stride-64 run", lambda x: x["none_beyond_s"], goal("none_beyond"))
    row("`validate --compare bvh` (the default), Full HD", lambda x: x["bvh"]["median_s"])
    row("… beyond a stride-64 run", lambda x: x["bvh_beyond_s"], goal("bvh_beyond"))
    row("… of which BVH ray casting", lambda x: x["bvh"]["timings_s"]["bvh"])
    row("… of which recognition", lambda x: x["bvh"]["timings_s"]["recognise"])
    row("… of which the analytic pass", lambda x: x["bvh"]["timings_s"]["analytic_total"])
    row("Scene.ray_cast, the frame (its rate on a stride-16 run)", lambda x: x["ray_cast_frame_s"])
    cast_goal = each_size(lambda n: g["cast_bvh"][int(n)], lambda x: x["cast"]["cast_s"])
    row("Cast in Blender (compare BVH, stride 1)", lambda x: x["cast"]["cast_s"], cast_goal)
    bake_goal = each_size(lambda n: g["bake_s"], lambda x: x["cast"]["bake_s"])
    row("Bake of that cast", lambda x: x["cast"]["bake_s"], bake_goal)
    row("the saved file", lambda x: x["cast"]["saved_mb"], unit=" MB")
    row("opening it (overlays evaluated)", lambda x: x["cast"]["open_saved_s"])
    mb = g["report_mb"]
    row(
        "report of a Full-HD frame",
        lambda x: x["bvh"]["report_mb"],
        f"≤ {mb['frame']:g} MB",
        unit=" MB",
    )
    row(
        "report of a stride-64 run",
        lambda x: x["stride64"]["report_mb"],
        f"≤ {mb['stride64']:g} MB",
        unit=" MB",
    )
    row("the analytic pass, first frame in a process", lambda x: x["cold_frame"]["first_s"])
    row("… the next ones (best of four)", lambda x: x["cold_frame"]["warm_s"])
    row(
        "… first over next",
        lambda x: x["cold_frame"]["ratio"],
        each_size(lambda n: 1.5, lambda x: x["cold_frame"]["ratio"], ""),
        unit="×",
    )
    row(
        "disagreements on the frame (BVH)",
        lambda x: x["bvh"]["summary"]["disagreements"],
        digits=6,
        unit="",
    )
    row(
        "BVH against Scene.ray_cast, stride 16: largest count gap, % of the rays",
        lambda x: 100 * max(x["engine_gap"].values()),
        each_size(
            lambda n: 100 * AGREEMENT,
            lambda x: (
                100 * max(x["engine_gap"].values()) if x["engine_same_verdict"] else float("inf")
            ),
            " %",
        ),
        unit=" %",
    )
    lines.append("")
    small, large = sizes.get("100"), sizes.get("1000")
    if small and large:
        base = small["stride64"]["median_s"]
        distinct = large["stride64"]["median_s"] - base
        linked = u["linked_1000_stride64"]["median_s"] - base
        lines += [
            "| stride-64 runs | more than 100 primitives | goal |",
            "| --- | --- | --- |",
            f"| 1,000 distinct meshes | {distinct:.3g} s | ≤ {g['distinct_1000_over_100']:g} s "
            f"{_met(distinct <= g['distinct_1000_over_100'])} |",
            f"| 1,000 linked duplicates (8 meshes) | {linked:.3g} s | ≤ "
            f"{g['distinct_1000_over_100']:g} s {_met(linked <= g['distinct_1000_over_100'])} |",
        ]
        big = u.get("big")
        if big:
            more = big["stride64"]["median_s"] - base
            size = big["stride64"]["report_mb"]
            lines.append(
                f"| {big['objects']:,} distinct meshes | {more:.3g} s, report {size:.2g} MB | "
                f"≤ {g['stride64_10000_over_100']:g} s "
                f"{_met(more <= g['stride64_10000_over_100'])}, ≤ {mb['stride64_10000']:g} MB "
                f"{_met(size <= mb['stride64_10000'])} |"
            )
        lines.append("")
    return lines


def write_markdown(r: dict, path: Path) -> None:
    m = r["machine"]
    f100, sc = r["frame_100"], r["scaling"]
    lines = [
        "# Benchmarks",
        "",
        f"Written by `make bench` (tools/bench.py) on {m['date']}: {m['cpu']}, {m['cores']} "
        f"cores, {m['memory_gb']} GB, {m['os']}; Python {m['python']}, numpy {m['numpy']}, "
        f"bpy {m['bpy']}, Open3D {m['open3d'] or 'not installed'}. Double precision unless "
        "said otherwise. A frame pass's time is the best of seven runs after a first one (the "
        "others' of two or three); the first run is shown apart, as it also pays for fresh "
        "memory pages (slow on this virtual machine). Blender's `ray_cast` is timed on a second "
        "pass over its rays, once each object's BVH tree is built (Embree's build is not timed "
        "either).",
        "",
        "![benchmarks](benchmarks.png)",
        "",
        *(user_section(r["user"]) if r.get("user") else []),
        "## A camera frame (the analytic pass alone, warm: the kernel's row)",
        "",
        f"{f100['width']} × {f100['height']} rays, {f100['objects']} mixed primitives (spheres, "
        "capped cylinders, boxes) under random transforms covering the frame about 1.5 times; "
        f"the Blender meshes have {f100.get('triangles', 0):,} triangles. The whole analytic "
        "pass: rays, culling, intersection, nearest hit, normals of the visible hits.",
        "",
        "| | orthographic | perspective |",
        "| --- | --- | --- |",
    ]
    o, p = f100["ortho"], f100["persp"]

    def row(label, key):
        lines.append(f"| {label} | {_f(o.get(key))} | {_f(p.get(key))} |")

    row(f"analytic pass ({o['threads']} threads), s", "analytic_s")
    row("of which the rays, s", "rays_s")
    row("of which culling, intersection and the depth buffer, s", "depth_s")
    row("of which points and normals after the depth pass, s", "normals_s")
    row("analytic pass on one thread, s", "one_thread_s")
    row("analytic pass, first run, s", "analytic_first_s")
    row("(ray, object) pairs tested", "pairs_tested")
    row("of all pairs", "pairs")
    row("Scene.ray_cast, µs per ray (20,000 rays)", "ray_cast_us_per_ray")
    row("Scene.ray_cast, the frame, s (from the above)", "ray_cast_frame_s")
    row("BVHTree.ray_cast (one tree of all meshes), µs per ray", "bvhtree_us_per_ray")
    emb_o, emb_p = o.get("embree"), p.get("embree")
    if emb_o and emb_p:
        lines.append(
            f"| Embree (Open3D RaycastingScene), the frame, s | {_f(emb_o['cast_s'])} "
            f"| {_f(emb_p['cast_s'])} |"
        )
    ratio_o = o["ray_cast_frame_s"] / o["analytic_s"]
    ratio_p = p["ray_cast_frame_s"] / p["analytic_s"]
    lines.append(f"| speed-up over Scene.ray_cast | {ratio_o:.0f}× | {ratio_p:.0f}× |")
    scale_o, scale_p = sc["ortho"]["ratio"], sc["persp"]["ratio"]
    mem = r["memory_4k_1000"]
    worst = max(o["analytic_s"], p["analytic_s"])
    share_o, share_p = (x["analytic_s"] / x["one_thread_s"] for x in (o, p))
    need_o, need_p = (
        x["ray_cast_frame_s"] / GOAL_RAY_CAST_RATIO / x["one_thread_s"] for x in (o, p)
    )
    lines += [
        "",
        "### Against the goals",
        "",
        "| goal | measured | |",
        "| --- | --- | --- |",
        f"| the pass in at most {GOAL_FRAME_S} s | {worst:.3g} s (worst projection) | "
        f"{_met(worst <= GOAL_FRAME_S)} |",
        f"| at least {GOAL_RAY_CAST_RATIO}× faster than Scene.ray_cast | "
        f"{min(ratio_o, ratio_p):.0f}×: {GOAL_RAY_CAST_RATIO}× needs the pass in "
        f"{o['ray_cast_frame_s'] / GOAL_RAY_CAST_RATIO:.3g} s ortho, "
        f"{p['ray_cast_frame_s'] / GOAL_RAY_CAST_RATIO:.3g} s persp; the pass on one thread, "
        f"halved (two cores sharing it perfectly), is {o['one_thread_s'] / 2:.3g} s, "
        f"{p['one_thread_s'] / 2:.3g} s | "
        f"{_met(min(ratio_o, ratio_p) >= GOAL_RAY_CAST_RATIO)} |",
    ]
    if emb_o and emb_p:
        e = max(o["analytic_s"] / emb_o["cast_s"], p["analytic_s"] / emb_p["cast_s"])
        lines.append(f"| no slower than Embree | {e:.2g}× Embree's time | {_met(e <= 1)} |")
    lines += [
        f"| 1,000 primitives (same area) at most {GOAL_SCALING}× the time of 100 | "
        f"{scale_o:.2g}× ortho ({_f(sc['ortho']['seconds']['1000'])} s), "
        f"{scale_p:.2g}× persp ({_f(sc['persp']['seconds']['1000'])} s); runs of the two "
        "in turn, best of seven | "
        f"{_met(max(scale_o, scale_p) <= GOAL_SCALING)} |",
        *(
            [
                f"| every kind mixed in (ellipsoids, elliptic cylinders, cones, planes, discs) "
                f"within ±10% of the seed's three kinds, 100 primitives | "
                f"{r['kinds']['ortho']['ratio']:.2f}× ortho, {r['kinds']['persp']['ratio']:.2f}× "
                "persp, runs of the two in turn, best of seven | "
                f"{_met(max(abs(r['kinds'][k]['ratio'] - 1) for k in ('ortho', 'persp')) <= 0.1)} |"
            ]
            if r.get("kinds")
            else []
        ),
        f"| peak memory at most 1 GB, 3840 × 2160, 1,000 primitives | "
        f"{mem['ortho']['peak_mb']:.0f} MB ortho, {mem['persp']['peak_mb']:.0f} MB persp "
        f"(of which {mem['ortho']['baseline_mb']:.0f} MB is Python, numpy and the module) | "
        f"{_met(max(mem['ortho']['peak_mb'], mem['persp']['peak_mb']) <= GOAL_MEMORY_MB)} |",
        "",
        "Cost grows with the pixels each object covers: each object is tested only on the "
        "block of pixels its bounding rectangle (orthographic) or its bounding sphere's "
        "projection (perspective) covers, its rays are slices of the frame's ray images, "
        "an affine kind is intersected as its canonical shape on the frame seen in its own "
        "space (addon/analytic/pixels.py), and points and normals are computed for the "
        "nearest hits only. The depth pass takes the objects in order on one thread: numpy "
        "holds the GIL between its calls, which on an object's block are mostly too small "
        "for a second thread to gain. The hits are then collected object by object, split "
        "between two threads by their counts, where numpy's operations are large. So two "
        f"threads take {share_o:.2f} (ortho) and {share_p:.2f} (persp) of one thread's "
        f"time, where {GOAL_RAY_CAST_RATIO}× over Scene.ray_cast asks for {need_o:.2f} and "
        f"{need_p:.2f}.",
        "",
        "## Culling modes",
        "",
        "Orthographic, half the frame's size, 100 primitives. *none* intersects every pair; "
        "*seed* and *tight* test every pair against the bounds first; *image-space* tests each "
        "object only on its block of pixels.",
        "",
        "| mode | pairs tested | time, s |",
        "| --- | --- | --- |",
    ]
    for c in r["culling"]:
        lines.append(f"| {c['mode']} | {c['pairs_tested']:,} | {_f(c['seconds'])} |")
    lines += [
        "",
        "## Double against single precision",
        "",
        'The same frame intersected in float32 on request (`precision="single"`); culling, '
        "points and normals stay in double. The frame kernels that use the frame's structure "
        "are double only, so single precision runs the generic kernels, in float32: on numpy "
        "it is slower, not faster. Errors are against the double-precision result, "
        "on the rays where both hit the same object (the others are counted below); a "
        "normal error of tens of degrees is a ray at an edge that enters by the other face.",
        "",
        "| | orthographic | perspective |",
        "| --- | --- | --- |",
    ]
    pr = r["precision"]
    for label, key in (
        ("double, s", "double_s"),
        ("single, s", "single_s"),
        ("largest relative distance error", "max_rel_distance_error"),
        ("largest normal error, degrees", "max_normal_error_deg"),
        ("rays hit in one and not the other", "hit_mask_differences"),
        ("rays whose nearest object differs", "different_object"),
    ):
        lines.append(f"| {label} | {_f(pr['ortho'][key])} | {_f(pr['persp'][key])} |")
    lines += [
        "",
        "## Time per ray against the number of objects",
        "",
        "Perspective, half the frame's size, the objects covering it about 1.5 times.",
        "",
        "| objects | analytic, µs per ray | Scene.ray_cast, µs per ray | Embree, µs per ray |",
        "| --- | --- | --- | --- |",
    ]
    for x in r["objects"]:
        cells = [
            _f(x[k]) for k in ("analytic_us_per_ray", "ray_cast_us_per_ray", "embree_us_per_ray")
        ]
        lines.append(f"| {x['objects']:,} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## How fine must a mesh be?",
        "",
        "A unit sphere (UV, segments × segments/2) and a unit capped cylinder (height 2) as "
        "Blender meshes, 20,000 rays aimed across them with random tilts. The worst gap is the "
        "farthest Blender's hit lies from the exact surface; the silhouette-miss rate is the "
        "share of the exact hits that the inscribed mesh misses; the worst normal angle is "
        "between Blender's face normal and the exact normal. The analytic answer is exact by "
        "construction (its own error is in docs/ACCURACY.md).",
        "",
        "| mesh | segments | triangles | worst gap | sagitta | silhouette misses | worst "
        "normal, ° | Scene.ray_cast µs/ray | BVHTree µs/ray | analytic µs/ray |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for x in r["mesh"]:
        lines.append(
            f"| {x['kind']} | {x['segments']} | {x['triangles']:,} | "
            f"{_f(x['worst_surface_distance'])} | {_f(x['sagitta'])} | "
            f"{100 * x['silhouette_miss_rate']:.2g} % | {_f(x['worst_normal_deg'])} | "
            f"{_f(x['ray_cast_us_per_ray'])} | {_f(x['bvhtree_us_per_ray'])} | "
            f"{_f(x['analytic_us_per_ray'])} |"
        )
    lines += [
        "",
        "The gap falls as 1/segments² (the sagitta r(1 − cos π/n)), the normal error as "
        "1/segments, while the cost of Blender's ray cast grows with the triangles.",
        "",
    ]
    path.write_text("\n".join(lines))
