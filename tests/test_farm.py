"""More files than one machine: --exit-zero and a summary per task for farms, the
Flamenco job type (compiled by node against a stand-in of the Manager's job compiler,
its commands then run here in order) and --dask on a real LocalCluster, each giving the
summary and the reports of --jobs 2."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.cli import run_cli
from helpers.farm import (
    CRASH_PRELOAD,
    CompileError,
    build_scenes,
    cli_env,
    compile_job,
    local_cluster,
    python_cli,
    run_job,
)

from addon.cli import main

STRIDE = "4"


def load(path: Path) -> dict:
    return json.loads(path.read_text())


def reports(folder: Path) -> dict:
    """Every per-file report under the folder by its name there, timings aside."""
    out = {}
    for p in sorted(folder.rglob("*.json")):
        data = load(p)
        if data["format"].startswith("analytic-raycast-report/"):
            out[str(p.relative_to(folder))] = {k: v for k, v in data.items() if k != "timings_s"}
    return out


def progress(stderr: str) -> list[str]:
    """The progress lines, their timings left out."""
    return [
        re.sub(r" \([0-9.]+ s(, about [0-9]+ s left)?\)$", "", line)
        for line in stderr.splitlines()
        if line.startswith("[")
    ]


@pytest.fixture(scope="module")
def forty(tmp_path_factory) -> list[Path]:
    """40 files in nested folders: 39 scenes (six fail) and a corrupt one."""
    return build_scenes(tmp_path_factory.mktemp("forty"), 40)


@pytest.fixture(scope="module")
def jobs2(forty, tmp_path_factory) -> tuple[Path, str]:
    """The reference: validate --jobs 2 on the 40 files (its folder and its stderr)."""
    out = tmp_path_factory.mktemp("jobs2")
    done = run_cli("validate", *forty, "--report", f"{out}/", "--jobs", "2", "--stride", STRIDE)
    assert done.returncode == 2, done.stderr  # the corrupt file
    t = load(out / "summary.json")["totals"]
    assert (t["files"], t["passed"], t["failed"], t["errors"]) == (40, 33, 6, 1)
    return out, done.stderr


def test_exit_zero_and_a_summary_per_task(tmp_path):
    """Verdicts leave the exit status 0 with --exit-zero once the reports are written;
    two tasks writing into one folder keep their summaries apart, and merge of the folder
    gives a single run's summary."""
    files = build_scenes(tmp_path / "src", 5)
    by_name = {f.name: f for f in files}
    failing, corrupt = by_name["scene-003.blend"], by_name["scene-004.blend"]
    single = tmp_path / "one.json"
    assert run_cli("validate", failing, "--report", single, "--quiet").returncode == 1
    assert run_cli("validate", failing, "--report", single, "--exit-zero").returncode == 0
    assert load(single)["summary"]["status"] == "failed"
    # One corrupt file with --report FILE: bad input, nothing written, whatever the flag.
    done = run_cli("validate", corrupt, "--report", tmp_path / "bad.json", "--exit-zero")
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1
    assert not (tmp_path / "bad.json").exists()
    # Two tasks, one folder, a summary each; then merge, and a single run to compare.
    out, root = tmp_path / "farm", tmp_path / "src"
    for name, part in (("summary-1.json", files[:3]), ("summary-2.json", files[3:])):
        done = run_cli(
            "validate",
            *part,
            "--root",
            root,
            "--report",
            f"{out}/",
            "--summary",
            name,
            "--exit-zero",
            "--stride",
            "4",
        )
        assert done.returncode == 0, done.stderr
    assert [load(out / f"summary-{k}.json")["totals"]["files"] for k in (1, 2)] == [3, 2]
    done = run_cli("validate", *files, "--report", f"{tmp_path}/whole/", "--stride", "4")
    assert done.returncode == 2
    assert run_cli("merge", out, "--out", out / "summary.json").returncode == 2
    done = run_cli("merge", out, "--out", out / "summary.json", "--exit-zero")
    assert done.returncode == 0, done.stderr
    assert load(out / "summary.json") == load(tmp_path / "whole/summary.json")
    # Still 2 when a report cannot be written, or for bad usage.
    (tmp_path / "a-file").write_text("")
    for args in (
        [files[0], "--report", f"{tmp_path}/a-file/r/"],
        [files[0], "--report", f"{out}/", "--summary", "sub/s.json"],
        [files[0], "--report", tmp_path / "r.json", "--summary", "s.json"],
        [files[0], "--report", f"{out}/", "--stride", "0"],
    ):
        done = run_cli("validate", *args, "--exit-zero")
        assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    done = run_cli("merge", tmp_path / "src", "--out", tmp_path / "m.json", "--exit-zero")
    assert done.returncode == 2 and "no reports to merge" in done.stderr


def test_dask_is_refused_inside_blender_and_for_bad_addresses(tmp_path, capsys):
    argv = ["validate", str(tmp_path / "x.blend"), "--report", str(tmp_path / "r.json")]
    assert main([*argv, "--dask", "tcp://127.0.0.1:8786"], inside_blender=True) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--dask needs the command line's Python" in err[0]
    assert main([*argv, "--dask", "tcp://127.0.0.1:8786", "--jobs", "2"]) == 2
    assert "leave out --jobs" in capsys.readouterr().err
    pytest.importorskip("distributed")
    for address in ("nonsense", "inproc://x", "tcp://127.0.0.1:port"):
        assert main([*argv[:3], f"{tmp_path}/out/", "--dask", address]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "not a scheduler address" in err[0], err
    assert not (tmp_path / "out").exists() and not (tmp_path / "r.json").exists()


# -- Flamenco ------------------------------------------------------------------------------


@pytest.mark.main_only
def test_the_flamenco_job_type_authors_chunks_and_a_merge(tmp_path):
    files = [f"/farm/shots/{s}/scene-{i:02d}.blend" for s in ("a", "b/c") for i in range(23)]
    job = compile_job({"files": "\n".join(files) + "\n\n", "report_dir": "/farm/reports/"})
    tasks = {t["name"]: t for t in job["tasks"]}
    assert list(tasks) == ["validate-001", "validate-002", "validate-003", "merge"]
    listed = []
    for name in list(tasks)[:3]:
        [command] = tasks[name]["commands"]
        assert command["name"] == "exec" and tasks[name]["type"] == "blender"
        exe, args = command["parameters"]["exe"], command["parameters"]["args"]
        assert [exe, *args[:4]] == ["blender", "-b", "-c", "analytic_raycast", "validate"]
        chunk = args[4 : args.index("--root")]
        assert 0 < len(chunk) <= 20  # the default chunk size
        listed += chunk
        assert args[args.index("--root") + 1] == "/farm/shots"
        assert args[args.index("--report") + 1] == "/farm/reports/"
        assert args[args.index("--summary") + 1] == f"summary-{name}.json"
        assert "--exit-zero" in args and tasks[name]["dependencies"] == []
    assert listed == files  # every file once, in the order given
    merge = tasks["merge"]
    assert set(merge["dependencies"]) == {tasks[n]["uuid"] for n in list(tasks)[:3]}
    assert merge["commands"][0]["parameters"]["args"] == [
        "-b",
        "-c",
        "analytic_raycast",
        "merge",
        "/farm/reports/",
        "--out",
        "/farm/reports/summary.json",
        "--exit-zero",
    ]
    # Settings as a farm gives them: a variable, quotes, a root for relative paths.
    job = compile_job(
        {
            "files": "a/x.blend\nb/y.blend",
            "root": "{shots}/s1",
            "report_dir": "{out}/r",
            "command": "'{blender}' -b -c analytic_raycast",
            "chunk_size": 1,
            "extra_args": '--stride 4 --scene "Main 2"',
        }
    )
    first = job["tasks"][0]["commands"][0]["parameters"]
    assert first["exe"] == "{blender}" and len(job["tasks"]) == 3
    assert first["args"][3:6] == ["validate", "{shots}/s1/a/x.blend", "--root"]
    assert first["args"][-4:] == ["--stride", "4", "--scene", "Main 2"]
    args = compile_job({"files": "/x.blend\n/y/z.blend", "report_dir": "/r"})["tasks"][0]
    args = args["commands"][0]["parameters"]["args"]
    assert args[args.index("--root") + 1] == "/"  # the folder they share, as validate's
    for settings, message in (
        ({"files": "scene.blend", "report_dir": "/r"}, "absolute paths"),
        ({"files": "/a/x.blend\n/a/x.blend", "report_dir": "/r"}, "listed twice"),
        ({"files": " \n", "report_dir": "/r"}, "no .blend file"),
        ({"files": "/a/x.blend", "report_dir": "/r", "chunk_size": 0}, "chunk_size"),
        ({"files": "/a/x.blend", "report_dir": "reports"}, "report_dir must be an absolute"),
        ({"files": "/a/summary.blend\n/a/b/y.blend", "report_dir": "/r"}, "summary.json"),
        ({"files": "/a/x.blend", "root": "/b", "report_dir": "/r"}, "is not under root"),
        ({"files": "/a/x.blend", "report_dir": "/r", "command": "'blender"}, "closing quote"),
    ):
        with pytest.raises(CompileError, match=message):
            compile_job(settings)


@pytest.mark.main_only
def test_the_flamenco_commands_give_the_summary_of_jobs_2(forty, jobs2, tmp_path):
    out = tmp_path / "reports"
    settings = {
        "files": "\n".join(map(str, forty)),
        "report_dir": str(out),
        "chunk_size": 14,
        "command": python_cli(),
        "extra_args": f"--stride {STRIDE}",
    }
    job = compile_job(settings)
    assert [t["name"] for t in job["tasks"]] == [f"validate-00{i}" for i in (1, 2, 3)] + ["merge"]
    (tmp_path / "worker").mkdir()
    ran = run_job(job, cwd=tmp_path / "worker")
    # Every task succeeds though files fail and one is corrupt: the verdicts are reports.
    assert [(name, done.returncode) for name, done in ran] == [
        (t["name"], 0) for t in job["tasks"]
    ], [done.stderr[-500:] for _, done in ran]
    per_task = sorted(p.name for p in out.glob("summary-*.json"))
    assert per_task == [f"summary-validate-00{i}.json" for i in (1, 2, 3)]
    assert sum(load(out / p)["totals"]["files"] for p in per_task) == 40
    reference, _ = jobs2
    assert load(out / "summary.json") == load(reference / "summary.json")
    assert reports(out) == reports(reference) and len(reports(out)) == 40


# -- Dask ----------------------------------------------------------------------------------


@pytest.mark.main_only
def test_dask_gives_the_reports_and_progress_of_jobs_2(forty, jobs2, tmp_path):
    out, here = tmp_path / "reports", Path(os.path.commonpath(forty))
    relative = [f.relative_to(here) for f in forty]  # the workers run in folders of their own
    with local_cluster() as address:
        done = run_cli(
            "validate",
            *relative,
            "--report",
            f"{os.path.relpath(out, here)}/",
            "--stride",
            STRIDE,
            "--dask",
            address,
            cwd=here,
        )
        # One file, one report, as without --dask: a bad one is bad input, nothing written.
        corrupt = relative.index(Path("a/scene-039.blend"))
        single = [
            run_cli(
                "validate",
                relative[k],
                "--report",
                tmp_path / f"{k}.json",
                "--stride",
                STRIDE,
                "--dask",
                address,
                cwd=here,
            )
            for k in (0, 1, corrupt)
        ]
    assert [d.returncode for d in single] == [0, 1, 2]  # passes, fails (flipped), corrupt
    assert "Missing DNA block" in single[2].stderr and len(single[2].stderr.splitlines()) == 1
    assert not (tmp_path / f"{corrupt}.json").exists()
    assert done.returncode == 2, done.stderr  # the corrupt file, as with --jobs
    reference, reference_err = jobs2
    assert load(out / "summary.json") == load(reference / "summary.json")
    assert reports(out) == reports(reference) and len(reports(out)) == 40
    for k in (0, 1):
        mine = {k: v for k, v in load(tmp_path / f"{k}.json").items() if k != "timings_s"}
        assert mine == reports(reference)[str(relative[k].with_suffix(".json"))]
    lines = progress(done.stderr)
    assert [line.split("]")[0] for line in lines] == [f"[{k}/40" for k in range(1, 41)]
    assert "about" in done.stderr.splitlines()[0]

    def by_file(lines):  # each file's line, its own name as given, relative to here
        return sorted(line.split("] ", 1)[1].replace(f"{here}/", "") for line in lines)

    assert by_file(lines) == by_file(progress(reference_err))


@pytest.mark.main_only
def test_a_dask_worker_dying_on_a_file_gives_it_an_error_report(forty, jobs2, tmp_path):
    """A file that kills its worker (SIGSEGV, as Blender crashing) is reported as such;
    the others, including any that waited on the dying worker, get their own reports."""
    src, out = tmp_path / "src", tmp_path / "reports"
    src.mkdir()
    picked = forty[:6]  # a/scene-000.blend ...: the first one fails
    for f in picked:
        shutil.copy(f, src / f.name)
    shutil.copy(forty[0], src / "crash.blend")
    # No second chance: the file queued behind crash.blend on its worker is given up with it.
    failures = {"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    with local_cluster(preload=CRASH_PRELOAD, env=failures) as address:
        done = run_cli(
            "validate",
            *sorted(src.iterdir()),
            "--report",
            f"{out}/",
            "--stride",
            STRIDE,
            "--dask",
            address,
            "--exit-zero",
            "--quiet",
        )
    assert done.returncode == 0, done.stderr
    crash = load(out / "crash.json")
    assert crash["error"].startswith(f"Blender crashed on {src / 'crash.blend'} (")
    assert done.stderr.strip().splitlines() == [f"analytic-raycast: {crash['error']}"]
    reference, got = reports(jobs2[0]), reports(out)
    root = Path(os.path.commonpath(forty))
    for f in picked:  # the same report as jobs2's of the file it is a copy of
        mine = got[f"{f.stem}.json"]
        theirs = reference[str(f.relative_to(root).with_suffix(".json"))]
        assert mine["source"].pop("file") == str(src / f.name)
        assert theirs["source"].pop("file") == str(f)
        assert mine == theirs
    t = load(out / "summary.json")["totals"]
    assert (t["files"], t["passed"], t["failed"], t["errors"]) == (7, 5, 1, 1)


@pytest.mark.main_only
def test_dask_refuses_workers_of_several_threads_and_a_missing_scheduler(forty, tmp_path):
    with local_cluster() as address:  # a scheduler that goes away during the run
        run = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "addon",
                "validate",
                *map(str, forty),
                "--report",
                f"{tmp_path}/gone/",
                "--dask",
                address,
            ],
            env=cli_env(),
            cwd=tmp_path,
            stderr=subprocess.PIPE,
            text=True,
        )
        first = run.stderr.readline()
    rest = run.stderr.read()
    assert run.wait(60) == 2 and first.startswith("[1/40]"), first + rest
    assert rest.strip().splitlines()[-1].startswith("analytic-raycast: the Dask cluster dropped")
    assert "Traceback" not in rest and not (tmp_path / "gone/summary.json").exists()
    with local_cluster(workers=1, threads=2) as address:
        done = run_cli("validate", *forty[:2], "--report", f"{tmp_path}/r/", "--dask", address)
        from distributed import Client

        with Client(address, set_as_default=False) as client:
            [worker] = client.scheduler_info()["workers"]
        to_worker = run_cli("validate", *forty[:2], "--report", f"{tmp_path}/r/", "--dask", worker)
    assert done.returncode == 2
    assert "one thread each" in done.stderr and len(done.stderr.splitlines()) == 1
    # A worker's address for the scheduler's: it answers, and says what it is.
    assert to_worker.returncode == 2 and to_worker.stderr.splitlines() == [
        f"analytic-raycast: {worker} is not a Dask scheduler: it says it is a Worker"
    ], to_worker.stderr
    port = address.rsplit(":", 1)[1]  # closed now
    done = run_cli(
        "validate", *forty[:2], "--report", f"{tmp_path}/r/", "--dask", f"tcp://127.0.0.1:{port}"
    )
    assert done.returncode == 2 and "cannot reach the Dask scheduler" in done.stderr
    assert len(done.stderr.splitlines()) == 1 and not (tmp_path / "r").exists()


def test_what_dask_is_sent_unpickles_without_the_add_on(tmp_path):
    """The scheduler unpickles the tasks it is given: the function goes by value and the
    task as bytes, so a scheduler without the add-on (a shared cluster's) can take them."""
    cloudpickle = pytest.importorskip("cloudpickle")
    import pickle

    from addon.farm.on_dask import _sent_by_value
    from addon.outputs.request import Options, Task

    sent = cloudpickle.dumps(
        (
            _sent_by_value("addon.farm.on_dask"),
            pickle.dumps(Task("/x.blend", "/r/x.json", None, None, Options())),
        )
    )
    (tmp_path / "sent.pickle").write_bytes(sent)
    code = (
        "import importlib.util, pickle, sys\n"
        "assert importlib.util.find_spec('addon') is None\n"
        "validate, payload = pickle.load(open(sys.argv[1], 'rb'))\n"
        "print(type(payload).__name__, callable(validate))\n"
    )
    clean = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "sent.pickle")],
        cwd=tmp_path,
        env=clean,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0 and done.stdout.split() == ["bytes", "True"], done.stderr
