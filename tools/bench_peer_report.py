"""docs/PEER.md from docs/bench/peer.json (tools/bench_peer.py): tables and what they mean."""

from __future__ import annotations

import json
import sys
from pathlib import Path

VIEWS = (("ortho", "orthographic"), ("persp", "perspective"))

SHAPES = [
    ("sphere", "`sphere` (centre, radius)"),
    ("cylinder", "`cylinder` (p0, p1, radius: an open tube) and a `disk` on each end"),
    ("box", "six `rectangle`s, one on each face"),
    (
        "ellipsoid",
        "an `instance` of a unit `sphere` in a `shapegroup`, under the affine map "
        "(Mitsuba's sphere keeps a centre and a radius only)",
    ),
    (
        "elliptic_cylinder",
        "`cylinder` and two `disk`s under the affine map (Mitsuba "
        "intersects both through the whole `to_world`; it warns that its sampling assumes no "
        "uneven scale)",
    ),
    ("plane", "`rectangle` under the affine map"),
    ("disc", "`disk` under the affine map"),
]


def g(x, digits: int = 3) -> str:
    """A number as the tables show it."""
    if x is None:
        return "–"
    if isinstance(x, int):
        return f"{x:,}"
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def pair(a, b) -> str:
    return f"{g(a)} / {g(b)}"


def frame_table(scene: dict) -> list[str]:
    rows = ["| | orthographic | perspective |", "| --- | --- | --- |"]

    def row(label, fn):
        rows.append(f"| {label} | " + " | ".join(fn(scene[v]) for v, _ in VIEWS) + " |")

    row("rays", lambda f: g(f["rays"]))
    row("Mitsuba shapes (for 100 primitives)", lambda f: g(f["mitsuba_shapes"]))
    row(
        "**analytic pass** (the camera's rays made, culling, intersection, nearest hit, "
        "points and normals), best / median, s",
        lambda f: pair(f["analytic"]["pass"]["best_s"], f["analytic"]["pass"]["median_s"]),
    )
    row(
        "analytic pass on the rays already made, best / median, s",
        lambda f: pair(
            f["analytic"]["trace_only"]["best_s"], f["analytic"]["trace_only"]["median_s"]
        ),
    )
    row(
        "**Mitsuba** `scene.ray_intersect` (t, point, normal, shape of every ray), "
        "best / median, s",
        lambda f: pair(f["mitsuba"]["steady_best_s"], f["mitsuba"]["steady_median_s"]),
    )
    row(
        "Mitsuba's time over the analytic pass's (best)",
        lambda f: g(f["mitsuba"]["steady_best_s"] / f["analytic"]["pass"]["best_s"], 2) + "×",
    )
    row(
        "Mitsuba's first call, compiling its kernel (empty kernel cache), s",
        lambda f: g(f["mitsuba"]["compile_first_s"]),
    )
    row(
        "of which LLVM's compilation, s",
        lambda f: g(f["mitsuba"]["per_round"][0]["backend_compile_s"]),
    )
    row(
        "Mitsuba's first call in a new process, kernel from Dr.Jit's disk cache, s",
        lambda f: g(
            min(
                (r["first_s"] for r in f["mitsuba"]["per_round"][1:] if r["kernels_cached"]),
                default=None,
            )
        ),
    )
    row(
        "Mitsuba's scene build (`load_dict`, Embree's BVH), s",
        lambda f: g(f["mitsuba"]["scene_build_s"]),
    )
    row(
        "rays into Mitsuba's arrays / its results back to numpy, s",
        lambda f: pair(f["mitsuba"]["rays_in_s"], f["mitsuba"]["results_out_s"]),
    )
    row("rays hitting the same primitive in both", lambda f: g(f["agreement"]["both_hit_same"]))
    row("rays missed by both", lambda f: g(f["agreement"]["both_miss"]))
    row("**rays where they disagree**", lambda f: g(f["agreement"]["disagree"]))
    row(
        "of which: different primitives / only the analytic pass hits / only Mitsuba hits",
        lambda f: " / ".join(
            g(f["agreement"][k])
            for k in ("different_objects", "only_analytic_hits", "only_mitsuba_hits")
        ),
    )
    row(
        "**the 60-digit reference sides with** the analytic pass / Mitsuba / neither",
        lambda f: " / ".join(
            g(f["agreement"]["sided_with"][k]) for k in ("analytic", "mitsuba", "neither")
        ),
    )
    row(
        "disagreements where the reference, on the ray rounded to float32, picks Mitsuba's",
        lambda f: g(f["agreement"]["float32_ray_sides_with_mitsuba"]),
    )
    row(
        "distance difference where they agree: median / 99th percentile / largest",
        lambda f: " / ".join(
            g(f["agreement"]["distance_abs"][k]) for k in ("median", "p99", "max")
        ),
    )
    row(
        "the same, relative to the distance",
        lambda f: " / ".join(
            g(f["agreement"]["distance_rel"][k]) for k in ("median", "p99", "max")
        ),
    )
    row(
        "of those, rays whose distances differ by more than 1e-3 relative (another point "
        "of the same primitive)",
        lambda f: g(f["agreement"]["same_object_rel_over_1e-3"]),
    )
    row(
        "normal angle where they agree, median / largest, degrees",
        lambda f: pair(f["agreement"]["normal_deg"]["median"], f["agreement"]["normal_deg"]["max"]),
    )
    row(
        "on the {n} largest distance differences: largest error against the reference, "
        "analytic / Mitsuba",
        lambda f: pair(
            max(w["analytic_error"] for w in f["agreement"]["worst_distance"]),
            max(w["mitsuba_error"] for w in f["agreement"]["worst_distance"]),
        ),
    )
    row(
        "rays whose normals differ by more than 1° (at an edge, the other face's)",
        lambda f: g(f["agreement"]["same_object_normal_over_1deg"]),
    )
    n = len(scene["ortho"]["agreement"]["worst_distance"])
    return [r.replace("{n}", str(n)) for r in rows]


def kind_table(scene: dict) -> list[str]:
    rows = [
        "| kind | rays (ortho, persp) | largest distance difference | largest relative | "
        "largest normal angle, ° |",
        "| --- | --- | --- | --- | --- |",
    ]
    kinds = sorted(
        set(scene["ortho"]["agreement"]["by_kind"]) | set(scene["persp"]["agreement"]["by_kind"])
    )
    for k in kinds:
        cells = [scene[v]["agreement"]["by_kind"].get(k) for v, _ in VIEWS]
        have = [c for c in cells if c]
        rows.append(
            f"| {k} | "
            + ", ".join(g(c["rays"]) if c else "0" for c in cells)
            + " | "
            + " | ".join(
                g(max(c[key] for c in have))
                for key in ("distance_abs_max", "distance_rel_max", "normal_deg_max")
            )
            + " |"
        )
    return rows


def disagreements(results: dict) -> list[str]:
    rows = [
        "| scene | view | pixel (row, column) | analytic pass | Mitsuba | reference | "
        "reference, float32 ray | reference's gap between the two |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    cols = results["width"]

    def who(x):
        return "miss" if x["object"] < 0 else f"{x['kind']} {x['object']}, t = {g(x['t'], 9)}"

    for name, scene in results["scenes"].items():
        for v, _ in VIEWS:
            for j in scene[v]["agreement"]["judged"]:
                r, c = divmod(j["ray"], cols)
                ref32 = j["reference_float32_ray"]
                same = (
                    "as on the double ray"
                    if ref32 == j["reference"]["object"]
                    else "Mitsuba's"
                    if ref32 == j["mitsuba"]["object"]
                    else str(ref32)
                )
                rows.append(
                    f"| {name} | {v} | {r}, {c} | {who(j['analytic'])} | "
                    f"{who(j['mitsuba'])} | {who(j['reference'])} | {same} | "
                    f"{g(j['reference_gap'])} |"
                )
    return rows


def how(j: dict) -> str | None:
    """How the side the reference does not side with went wrong on a judged ray."""
    loser = {"analytic": "mitsuba", "mitsuba": "analytic"}.get(j["sided_with"])
    if loser is None:
        return None
    if j[loser]["object"] >= 0 and not j["reference_meets"][loser]:
        return "hit a primitive the ray does not meet"
    return "missed the primitive the ray meets first"


def totals(results: dict) -> dict:
    out = {"disagree": 0, "analytic": 0, "mitsuba": 0, "neither": 0, "f32": 0, "rays": 0, "how": {}}
    for scene in results["scenes"].values():
        for v, _ in VIEWS:
            a = scene[v]["agreement"]
            out["disagree"] += a["disagree"]
            out["rays"] += a["rays"]
            out["f32"] += a["float32_ray_sides_with_mitsuba"]
            for k in ("analytic", "mitsuba", "neither"):
                out[k] += a["sided_with"][k]
            for j in a["judged"]:
                key = (j["sided_with"], how(j))
                out["how"][key] = out["how"].get(key, 0) + 1
    return out


def plural(n: int, word: str) -> str:
    return word if n == 1 else word + "s"


def _every(results: dict, fn) -> list:
    return [fn(scene[v]) for scene in results["scenes"].values() for v, _ in VIEWS]


def _span(xs: list, digits: int = 2) -> str:
    lo, hi = min(xs), max(xs)
    return g(lo, digits) if g(lo, digits) == g(hi, digits) else f"{g(lo, digits)}–{g(hi, digits)}"


def meaning(results: dict) -> list[str]:
    t = totals(results)
    ratios = _every(
        results, lambda f: f["mitsuba"]["steady_best_s"] / f["analytic"]["pass"]["best_s"]
    )
    compiles = _every(results, lambda f: f["mitsuba"]["compile_first_s"])
    llvm = _every(results, lambda f: f["mitsuba"]["per_round"][0]["backend_compile_s"])
    cached = [
        x
        for x in _every(
            results,
            lambda f: min(
                (r["first_s"] for r in f["mitsuba"]["per_round"][1:] if r["kernels_cached"]),
                default=None,
            ),
        )
        if x is not None
    ]
    worst = [w for ws in _every(results, lambda f: f["agreement"]["worst_distance"]) for w in ws]
    far = sum(_every(results, lambda f: f["agreement"]["same_object_rel_over_1e-3"]))
    edges = sum(_every(results, lambda f: f["agreement"]["same_object_normal_over_1deg"]))
    judged = [j for js in _every(results, lambda f: f["agreement"]["judged"]) for j in js]

    loads = _every(results, lambda f: f["load"]["loadavg"][0])
    cores = results["machine"]["cores"]

    def q(what, at):  # a quantile of the distance differences over every frame
        return _span(_every(results, lambda f: f["agreement"][what][at]))

    tubes = sum(
        any(
            k in ("cylinder", "elliptic_cylinder")
            for k in (j["analytic"]["kind"], j["mitsuba"]["kind"])
        )
        for j in judged
    )
    faster = (
        "faster on every frame"
        if max(ratios) < 1
        else "slower on every frame"
        if min(ratios) > 1
        else "faster on some frames, slower on others"
    )
    loser = {"analytic": "Mitsuba", "mitsuba": "the analytic pass"}
    ways = "; ".join(
        f"on {n}, {loser[side]} {what}"
        for (side, what), n in sorted(t["how"].items(), key=lambda x: -x[1])
        if what
    )
    return [
        f"- **Speed.** Mitsuba's steady cast took {_span(ratios)}× the analytic pass's time "
        f"(best of {results['rounds_x_repeats']} runs each): Mitsuba was {faster} here. It "
        "casts in float32, with Embree's BVH and a kernel LLVM compiled for this CPU; the "
        "analytic pass works in double, in numpy, using the frame's structure (each object "
        "tested on its block of pixels only), and its time includes making the camera's "
        f"rays. Both used the machine's {results['machine']['cores']} cores.",
        f"- **Compile time.** A new process's first call took {_span(compiles)} s with an "
        f"empty kernel cache, of which LLVM's compilation {_span(llvm)} s; "
        + (
            f"with the kernel loaded from Dr.Jit's disk cache (~/.drjit, when the kernel's "
            f"hash matched an earlier run's) it still took {_span(cached)} s, more than a "
            "steady call: a first call does more than compile. "
            if cached
            else "no later run found its kernel in Dr.Jit's disk cache. "
        )
        + "A process that casts one frame pays all of it; one that casts many, once.",
        f"- **Agreement.** Of {t['rays']:,} rays, {t['disagree']} hit a different primitive "
        f"or one of the two missed. The reference sided with the analytic pass on "
        f"{t['analytic']} of them, with Mitsuba on {t['mitsuba']}, with neither on "
        f"{t['neither']}" + (f" ({ways})" if ways else "") + f". {tubes} of the "
        f"{t['disagree']} involve a cylinder (circular or elliptic): Mitsuba's cylinder "
        "solves its quadratic in float32 from the ray's origin as given, tens of radii "
        "away here, so a ray that grazes the tube goes either way, while its sphere first "
        "moves the origin to the plane through its centre across the ray (the analytic "
        "pass starts every kind from the closest approach, in double). On "
        f"{t['f32']} of them the reference, given the ray rounded to float32 as Mitsuba "
        "got it, picks Mitsuba's answer: there "
        "the rounding of the ray alone explains the difference. The gap column is how far "
        "apart, by the reference, the two answers' surfaces are along the ray (blank when "
        "the ray does not meet one of them): a small gap is a near tie between two "
        "primitives that touch or cross.",
        "- **Distances.** Where both hit the same primitive, Mitsuba's distances differ "
        f"from the analytic ones by {q('distance_abs', 'median')} at the median and "
        f"{q('distance_abs', 'p99')} at the 99th percentile (relative: "
        f"{q('distance_rel', 'median')}, {q('distance_rel', 'p99')}; the "
        "frame's distances are about 40); the largest are on the curved kinds (the tables "
        "by kind). On the rays of the largest differences, the "
        f"analytic pass is within {g(max(w['analytic_error'] for w in worst), 2)} of the "
        f"reference and Mitsuba off by up to {g(max(w['mitsuba_error'] for w in worst), 2)}: "
        "the difference is Mitsuba's."
        + (
            f" {far} {plural(far, 'ray')} on the same primitive "
            f"{'differs' if far == 1 else 'differ'} by more than 1e-3 relative: there one "
            "side took another point of it (entered by another face, or missed the near side "
            "and hit the far one)."
            if far
            else ""
        )
        + (
            f" {edges} {plural(edges, 'ray')}' normals differ by more than 1°: a ray at an "
            "edge, given the "
            "other face's normal."
            if edges
            else ""
        ),
        "- **Left out.** Cones: " + results["left_out"]["cone"] + ". Mitsuba computes a "
        "whole surface interaction (uv, partial derivatives, a shading frame) that the pass "
        "does not; its time includes them. A non-differentiable LLVM variant "
        "(`llvm_rgb`, which the wheel does not ship: Mitsuba built from source) solves its "
        "sphere and cylinder quadratics in double; it was not measured.",
        f"- **The machine.** Its load average over one minute, as each projection ended: "
        f"{', '.join(loads)}, on {cores} cores. "
        + (
            "Other work shared the cores during this run: the absolute times are longer than "
            "on an idle machine, for both sides; their ratio less so, as the two were timed "
            "in turn, round after round."
            if max(map(float, loads)) > cores / 2
            else "Little else ran beside it."
        ),
    ]


def write_markdown(results: dict, path: Path) -> None:
    m = results["machine"]
    first = next(iter(results["scenes"].values()))["ortho"]
    results = {**results, "rounds_x_repeats": first["rounds"] * first["repeats"]}
    lines = [
        "# Mitsuba 3 beside the analytic pass",
        "",
        f"Written by `make bench-peer` (tools/bench_peer.py) on {m['date']}: {m['cpu']}, "
        f"{m['cores']} cores, {m['memory_gb']} GB, {m['os']}; Python {m['python']}, numpy "
        f"{m['numpy']}; Mitsuba {m['mitsuba']} (variant `{results['variant']}`), Dr.Jit "
        f"{m['drjit']}, LLVM {m['llvm']} ({m['libllvm']}), Embree "
        f"{'on' if m['embree'] else 'off'}, {m['threads']} threads, numpy {m['numpy_bench']} "
        "in `.venv-bench`. Every figure comes from this run (docs/bench/peer.json).",
        "",
        "Mitsuba 3 is the closest peer: it also intersects spheres, cylinders, disks and "
        "rectangles by formula rather than as triangles. Its `llvm_ad_rgb` variant works in "
        "float32 (the PyPI wheel's vectorised CPU variants are all differentiable `llvm_ad_` "
        "ones). The same 100 primitives (tools/"
        f"bench_scenes.py, covering the frame about 1.5 times) and the same "
        f"{results['width']} × {results['height']} camera rays (`grid_rays`, rounded to "
        "float32 for Mitsuba) go to both; Mitsuba casts all of them at once with "
        "`scene.ray_intersect` on one `mi.Ray3f`, in .venv-bench (tools/bench_mitsuba.py). "
        f"Each projection runs {first['rounds']} rounds in turn, each timing the analytic "
        f"pass {first['repeats']} times after a first run and then Mitsuba in a new process "
        f"{first['repeats']} times after its first call; best and median are over all of "
        "them. Where the two hit different primitives, or one misses, the 60-digit "
        "reference (tests/helpers/reference.py, mpmath) decides which is right.",
        "",
        "How each kind becomes Mitsuba shapes:",
        "",
        "| kind | Mitsuba |",
        "| --- | --- |",
        *[f"| {k} | {text} |" for k, text in SHAPES],
        f"| cone | left out: {results['left_out']['cone']} |",
        "",
    ]
    for scene in results["scenes"].values():
        lines += [
            f"## {scene['label'][0].upper() + scene['label'][1:]}",
            "",
            f"Kinds: {', '.join(scene['kinds'])}.",
            "",
            *frame_table(scene),
            "",
            "Where they agree on the primitive, by kind (both projections):",
            "",
            *kind_table(scene),
            "",
        ]
    lines += [
        "## Every disagreement",
        "",
        "Each ray where the two differ, judged by the reference on the double-precision "
        "ray; the float32 column gives the reference's answer on the ray as Mitsuba "
        "got it. Distances t are along the unit direction.",
        "",
        *disagreements(results),
        "",
        "## What the numbers mean",
        "",
        *meaning(results),
        "",
    ]
    path.write_text("\n".join(lines))


if __name__ == "__main__":  # PEER.md again from a peer.json: bench_peer_report.py JSON MD
    write_markdown(json.loads(Path(sys.argv[1]).read_text()), Path(sys.argv[2]))
