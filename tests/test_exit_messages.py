"""What Blender prints as a process ends ("Error: Not freed memory blocks", bpy 5.0.1
reading a file of a newer Blender) goes to stderr: stdout holds only what the command
says (a report written to ``-`` stays JSON)."""

from __future__ import annotations

import subprocess
import sys

from helpers.cli import ROOT

SCRIPT = """
import atexit, os
atexit.register(lambda: os.write(1, b"printed at exit\\n"))  # runs after ours (LIFO)
from addon.outputs.atomic import blender_exit_on_stderr
blender_exit_on_stderr()
blender_exit_on_stderr()  # once a process, however often asked
print("said while running")
"""


def test_what_is_printed_at_exit_goes_to_stderr():
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert done.stdout == "said while running\n"
    assert done.stderr == "printed at exit\n"


FAULTY = """
import sys
import addon.cli as cli
def broken(args):
    raise RuntimeError("a broken invariant")
cli.run_merge = broken
sys.exit(cli.main(["merge", "in.json", "--out", "out.json", "--exit-zero"]))
"""


def test_a_fault_of_the_program_is_no_verdict():
    """A bug (an exception no check expected) exits 3, not 1 (a FAIL) nor 0 (with
    --exit-zero): one line saying so, then the traceback to report."""
    done = subprocess.run([sys.executable, "-c", FAULTY], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 3, done.stderr
    first = done.stderr.splitlines()[0]
    assert first == (
        "analytic-raycast: internal error (a bug, no verdict): RuntimeError: a broken invariant"
    )
    assert "Traceback" in done.stderr and done.stdout == ""
