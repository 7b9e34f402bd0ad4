"""make bench (its farm part): 40 small files through --jobs 2, the Flamenco job type's
commands and --dask, on this machine.

Checks that the Flamenco commands and Dask give --jobs 2's summary and reports, and
measures Dask's overhead: the wall time of ``validate --dask`` on a fresh LocalCluster
(two one-thread worker processes on loopback, up before the clock starts: its workers
import bpy in the run, as --jobs 2's processes do) against ``validate --jobs 2``, and
again on the same, now warm, workers. Writes docs/bench/farm.json and docs/FARM.md.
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
from importlib.metadata import version
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from helpers.farm import (  # noqa: E402
    build_scenes,
    cli_env,
    compile_job,
    local_cluster,
    node,
    python_cli,
    run_job,
)
from machine import machine as machine_basics  # noqa: E402

FILES, STRIDE, REPEATS = 40, "2", 5
GOAL_RATIO = 1.5  # Dask's wall time at most this many times --jobs 2's


def cli(*args: str) -> tuple[float, subprocess.CompletedProcess]:
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "addon", *map(str, args)],
        cwd=ROOT,
        env=cli_env(),
        capture_output=True,
        text=True,
    )
    return time.perf_counter() - start, done


def outputs(folder: Path) -> tuple[dict, dict]:
    """(the summary, every per-file report timings aside) of a run's report folder."""
    summary = json.loads((folder / "summary.json").read_text())
    reports = {}
    for p in sorted(folder.rglob("*.json")):
        data = json.loads(p.read_text())
        if data["format"].startswith("analytic-raycast-report/"):
            data.pop("timings_s", None)
            reports[str(p.relative_to(folder))] = data
    return summary, reports


def ratio(runs: list[float], reference: list[float]) -> float:
    return statistics.median(a / b for a, b in zip(runs, reference, strict=True))


def machine() -> dict:
    node_version = subprocess.run([node(), "--version"], capture_output=True, text=True)
    return machine_basics() | {
        "bpy": version("bpy"),
        "dask": version("dask"),
        "distributed": version("distributed"),
        "node": node_version.stdout.strip(),
        "load_average": os.getloadavg(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(ROOT / "docs"))
    args = parser.parse_args()
    out = Path(args.out)
    (out / "bench").mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        files = build_scenes(tmp / "scenes", FILES)
        runs = {"jobs2": [], "dask_cold": [], "dask_warm": [], "cluster_start": [], "flamenco": []}
        same = {"dask_cold": True, "dask_warm": True, "flamenco": True}
        reference = None
        for r in range(REPEATS):
            print(f"bench_farm: round {r + 1} of {REPEATS}", file=sys.stderr, flush=True)
            seconds, done = cli(
                "validate",
                *files,
                "--report",
                f"{tmp}/jobs2-{r}/",
                "--jobs",
                "2",
                "--stride",
                STRIDE,
                "--quiet",
            )
            assert done.returncode == 2, done.stderr  # the corrupt file among them
            runs["jobs2"].append(seconds)
            reference = reference or outputs(tmp / f"jobs2-{r}")
            start = time.perf_counter()
            with local_cluster() as address:
                runs["cluster_start"].append(time.perf_counter() - start)
                for kind in ("cold", "warm"):
                    folder = tmp / f"dask-{kind}-{r}"
                    seconds, done = cli(
                        "validate",
                        *files,
                        "--report",
                        f"{folder}/",
                        "--stride",
                        STRIDE,
                        "--dask",
                        address,
                        "--quiet",
                    )
                    assert done.returncode == 2, done.stderr
                    runs[f"dask_{kind}"].append(seconds)
                    same[f"dask_{kind}"] &= outputs(folder) == reference
            folder = tmp / f"flamenco-{r}"
            listed = "\n".join(map(str, files))
            job = compile_job(
                {
                    "files": listed,
                    "report_dir": str(folder),
                    "command": python_cli(),
                    "extra_args": f"--stride {STRIDE}",
                }
            )
            (tmp / "worker").mkdir(exist_ok=True)
            start = time.perf_counter()
            ran = run_job(job, cwd=tmp / "worker")
            runs["flamenco"].append(time.perf_counter() - start)
            assert all(d.returncode == 0 for _, d in ran), [d.stderr for _, d in ran]
            same["flamenco"] &= outputs(folder) == reference
    median = {k: statistics.median(v) for k, v in runs.items()}
    totals = reference[0]["totals"]
    results = {
        "machine": machine(),
        "files": FILES,
        "stride": int(STRIDE),
        "repeats": REPEATS,
        "rays_per_file": totals["rays"] // totals["checked"],
        "totals": totals,
        "wall_s": runs,
        "median_s": median,
        "flamenco_tasks": len(job["tasks"]),
        # Each round's own ratio (the runs of a round share the machine's load), their median.
        "dask_over_jobs2": ratio(runs["dask_cold"], runs["jobs2"]),
        "dask_warm_over_jobs2": ratio(runs["dask_warm"], runs["jobs2"]),
        "flamenco_over_jobs2": ratio(runs["flamenco"], runs["jobs2"]),
        "goal_ratio": GOAL_RATIO,
        "summaries_equal_jobs2": same,
    }
    results["goal_met"] = results["dask_over_jobs2"] <= GOAL_RATIO and all(same.values())
    (out / "bench" / "farm.json").write_text(json.dumps(results, indent=1))
    (out / "FARM.md").write_text(markdown(results))
    print(f"bench_farm: wrote {out / 'FARM.md'}", file=sys.stderr)


def markdown(r: dict) -> str:
    m, s, t = r["machine"], r["median_s"], r["totals"]
    same = r["summaries_equal_jobs2"]
    yes = {True: "yes", False: "**no**"}
    rows = [
        ("`validate --jobs 2`", s["jobs2"], "—", "the reference"),
        (
            "`validate --dask` (fresh workers)",
            s["dask_cold"],
            f"{r['dask_over_jobs2']:.2f}×",
            yes[same["dask_cold"]],
        ),
        (
            "`validate --dask` (warm workers)",
            s["dask_warm"],
            f"{r['dask_warm_over_jobs2']:.2f}×",
            yes[same["dask_warm"]],
        ),
        (
            f"Flamenco job type's {r['flamenco_tasks']} tasks, run one after another",
            s["flamenco"],
            f"{r['flamenco_over_jobs2']:.2f}×",
            yes[same["flamenco"]],
        ),
    ]
    table = "\n".join(f"| {a} | {b:.2f} | {c} | {d} |" for a, b, c, d in rows)
    verdict = "met" if r["goal_met"] else "**not met**"
    return f"""# More files than one machine: measured

Written by `make bench` (`tools/bench_farm.py`, {m["date"]}); every figure comes from
that run.

{r["files"]} small files: scenes of 3 to 6 spheres, cubes and cylinders at 48 × 32
pixels, stride {r["stride"]} ({r["rays_per_file"]} rays each); {t["failed"]} of them fail
and {t["errors"]} cannot be read. Each run {r["repeats"]} times: the median wall time, and
the median of each round's ratio to that round's `--jobs 2`.

- Dask: a `LocalCluster` on loopback, two worker processes of one thread each, started
  before the clock (in {s["cluster_start"]:.1f} s). Its fresh workers import bpy during
  the run, as `--jobs 2`'s two processes do; the warm run follows on the same workers.
- Flamenco: the job type's commands (compiled by node against the tests' stand-in of the
  Manager's job compiler), run here by one "worker" one after another, each task a
  Python start and a bpy import. On a farm they run side by side.

| run | wall time (s) | against `--jobs 2` | summary and reports as `--jobs 2`'s |
| --- | ---: | ---: | --- |
{table}

Goal: Dask at most {r["goal_ratio"]}× the wall time of `--jobs 2`, with the same summary:
{verdict}.

Machine: {m["cpu"]}, {m["cores"]} cores, {m["memory_gb"]} GB, load average
{m["load_average"][0]:.1f} at the start (other work shares it); {m["os"]}; Python
{m["python"]}, bpy {m["bpy"]}, dask {m["dask"]}, distributed {m["distributed"]}, node
{m["node"]}.
"""


if __name__ == "__main__":
    main()
