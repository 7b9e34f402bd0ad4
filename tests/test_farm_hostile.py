"""Farms given hostile settings: --dask addresses that are no scheduler's (a port that
never answers, one that answers garbage, a web server, schemes this Dask cannot use, an
empty address) are refused in one line and bounded time; the Flamenco job type refuses
files outside its root, and the same file spelt twice, however the paths are spelt."""

from __future__ import annotations

import shlex
import socket
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from helpers.farm import CompileError, cli_env, compile_job, not_a_scheduler

from addon.analytic.inputs import InputError

BOUND_S = 40  # the refusals wait CONNECT_TIMEOUT_S (10 s) at most, and start Python


def timed_cli(*args, cwd: Path) -> tuple[subprocess.CompletedProcess, float]:
    """``python -m addon ARGS`` as a pipeline runs it, and the seconds it took; a run
    that outlives twice the bound fails the test rather than waiting for it."""
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-m", "addon", *map(str, args)],
        cwd=cwd,
        env=cli_env(),
        capture_output=True,
        text=True,
        timeout=2 * BOUND_S,
    )
    return done, time.monotonic() - start


# -- Dask ----------------------------------------------------------------------------------


def closed_port() -> int:
    """A loopback port nothing listens on (one just let go)."""
    with socket.create_server(("127.0.0.1", 0)) as listener:
        return listener.getsockname()[1]


@pytest.mark.main_only
def test_dask_refuses_what_is_no_scheduler_in_one_line_and_bounded_time(tmp_path):
    pytest.importorskip("distributed")
    files = []
    for name in ("a.blend", "b.blend"):  # never opened: the refusal comes first
        files.append(tmp_path / name)
        files[-1].write_bytes(b"BLENDER-v500")
    with (
        not_a_scheduler("silent") as silent,
        not_a_scheduler("garbage") as garbage,
        not_a_scheduler("http") as web,
    ):
        cases = {  # address: what the line says of it
            f"tcp://{silent}": "is not a Dask scheduler",
            f"tcp://{garbage}": "is not a Dask scheduler",
            f"tcp://{web}": "is not a Dask scheduler",
            f"ws://{web}": "is not a Dask scheduler",
            f"ws://{silent}": "is not a Dask scheduler",
            f"tls://{silent}": "needs Dask's TLS settings",
            f"wss://{web}": "needs Dask's TLS settings",
            f"ucx://{silent}": "has no ucx://",
            f"tcp://127.0.0.1:{closed_port()}": "cannot reach the Dask scheduler",
            "": "not a scheduler address",
            "  ": "not a scheduler address",
        }

        def refuse(k: int, address: str):
            out = tmp_path / f"out-{k}"
            args = [*files, "--report", f"{out}/"] if k % 2 else [files[0], "--report", out]
            return timed_cli("validate", *args, "--dask", address, cwd=tmp_path)

        with ThreadPoolExecutor(4) as pool:  # mostly waiting: four at a time
            runs = list(pool.map(refuse, range(len(cases)), cases))
    for (address, reason), (done, elapsed) in zip(cases.items(), runs, strict=True):
        lines = done.stderr.splitlines()
        assert done.returncode == 2 and len(lines) == 1, (address, done.stderr[-2000:])
        assert lines[0].startswith("analytic-raycast: "), lines
        assert shlex.quote(address) in lines[0] and reason in lines[0], lines
        assert elapsed < BOUND_S, (address, elapsed)
    assert not list(tmp_path.glob("out-*")), "a refused run wrote something"


def test_blank_and_unusable_dask_addresses_are_input_errors():
    """What the command line relies on: every bad address, blank ones included, is an
    InputError from _check_address (no network asked)."""
    pytest.importorskip("distributed")
    from addon.farm.on_dask import _check_address

    for address in (
        "",
        " ",
        "\t\n",
        "ucx://127.0.0.1:8786",
        "tls://127.0.0.1:8786",
        "wss://127.0.0.1:8786",
        "tcp://127.0.0.1:8786\n",
    ):
        with pytest.raises(InputError) as refused:
            _check_address(address)
        assert len(str(refused.value).splitlines()) == 1, refused.value
    _check_address("tcp://127.0.0.1:8786")
    _check_address("ws://127.0.0.1:8786")


# -- Flamenco ------------------------------------------------------------------------------


def validate_args(job: dict) -> list[list[str]]:
    """Each validate task's arguments after ``validate``."""
    out = []
    for task in job["tasks"]:
        args = task["commands"][0]["parameters"]["args"]
        if "validate" in args:
            out.append(args[args.index("validate") + 1 :])
    return out


@pytest.mark.main_only
def test_the_flamenco_job_type_refuses_files_outside_root_and_second_spellings():
    def refused(*message: str, **settings):
        """The job refused with a line holding each part of ``message``."""
        settings = {"report_dir": "/r", "chunk_size": 1, **settings}
        with pytest.raises(CompileError) as refusal:
            compile_job(settings)
        line = str(refusal.value)
        assert all(part in line for part in message), (settings, line)
        assert len(line.splitlines()) == 1

    # One file however spelt, each in a task of its own that would write reports/a.json.
    for second in ("/s/./a.blend", "/s//a.blend", "/s/b/../a.blend", "//s/a.blend"):
        refused(f"{second} ", "is listed twice (as /s/a.blend)", files=f"/s/a.blend\n{second}")
    refused("/s/./a.blend (that is /s/a.blend) is listed twice", files="/s/a.blend\n/s/./a.blend")
    refused("listed twice", files="a.blend\n./a.blend", root="/s")
    refused("listed twice", files="C:\\s\\a.blend\nC:/s/./a.blend")
    refused("would write the same reports", files="/s/a.blend\n/s/a.blend1")
    # Outside root, by .. however deep, named with what it comes to.
    refused(
        "/s/../../../etc/passwd.blend (that is /etc/passwd.blend) is not under root /s",
        files="/s/../../../etc/passwd.blend",
        root="/s",
    )
    refused(
        "../../etc/passwd.blend (that is /etc/passwd.blend) is not under root /s",
        files="../../etc/passwd.blend",
        root="/s/",
    )
    refused("is not under root {shots}/s1", files="{shots}/s1/../s2/x.blend", root="{shots}/s1")
    refused("is not under root {shots}/s1", files="a/../../x.blend", root="{shots}/s1")
    refused("is not under root C:/s", files="C:\\s\\..\\t\\a.blend", root="C:\\s")
    # A Manager variable's folder is as far up as .. can go; a root or report_dir too.
    refused(".. climbs out of {render}", files="{render}/../x.blend")
    refused("root {shots}/..: .. climbs out of {shots}", files="/s/a.blend", root="{shots}/..")
    refused(
        "report_dir {out}/a/../../r: .. climbs out of {out}",
        files="/s/a.blend",
        report_dir="{out}/a/../../r",
    )


@pytest.mark.main_only
def test_the_flamenco_job_type_passes_each_path_in_normal_form():
    # The same tasks as for the plain spelling of every path.
    plain = compile_job({"files": "/s/a.blend\n/s/b/c.blend", "report_dir": "/r/x"})
    odd = compile_job({"files": "/s/./a.blend\n/s//b/../b/c.blend", "report_dir": "/r//y/../x/"})
    assert (
        validate_args(odd)
        == validate_args(plain)
        == [
            [
                "/s/a.blend",
                "/s/b/c.blend",
                "--root",
                "/s",
                "--report",
                "/r/x/",
                "--summary",
                "summary-validate-001.json",
                "--exit-zero",
            ]
        ]
    )
    assert [t["commands"] for t in odd["tasks"]] == [t["commands"] for t in plain["tasks"]]
    rooted = compile_job({"files": "a.blend\nb/./c.blend", "root": "/s/t/../", "report_dir": "/r"})
    assert validate_args(rooted)[0][:4] == ["/s/a.blend", "/s/b/c.blend", "--root", "/s"]
    # Drive letters and Manager variables as before, less their redundant parts.
    windows = compile_job({"files": "C:\\s\\a.blend\nC:\\s\\.\\b\\c.blend", "report_dir": "D:\\r"})
    assert validate_args(windows)[0][:6] == [
        "C:/s/a.blend",
        "C:/s/b/c.blend",
        "--root",
        "C:/s",
        "--report",
        "D:/r/",
    ]
    variables = compile_job(
        {"files": "a.blend\n./b//c.blend", "root": "{shots}/s1/", "report_dir": "{out}/./r"}
    )
    assert validate_args(variables)[0][:6] == [
        "{shots}/s1/a.blend",
        "{shots}/s1/b/c.blend",
        "--root",
        "{shots}/s1",
        "--report",
        "{out}/r/",
    ]
