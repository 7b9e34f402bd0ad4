"""Headless Chromium (Debian's package) on a page from disk: its DOM once the page has
loaded and run its scripts, or a screenshot. A fresh profile each time, and the flags that
keep it off the network (it tries otherwise, and the network is closed here)."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--force-device-scale-factor=1",
)


def executable() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _run(page: Path, fragment: str, *args: str) -> subprocess.CompletedProcess:
    exe = executable()
    if exe is None:
        raise FileNotFoundError("chromium is not installed (apt-get install chromium)")
    url = Path(page).resolve().as_uri() + (f"#{fragment}" if fragment else "")
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        env = dict(os.environ, HOME=profile)  # nothing of the user's own profile
        return subprocess.run(
            [exe, *FLAGS, f"--user-data-dir={profile}", *args, url],
            capture_output=True,
            text=True,
            timeout=120,
            env=env,
            check=True,
        )


def dump_dom(page: Path, fragment: str = "") -> str:
    """The page's DOM as HTML, after its load event (its scripts have drawn it)."""
    return _run(page, fragment, "--dump-dom").stdout


def screenshot(
    page: Path, out: Path, size: tuple[int, int] = (1280, 1000), fragment: str = ""
) -> Path:
    """A PNG of the page's first ``size`` pixels."""
    out = Path(out).resolve()
    _run(page, fragment, f"--screenshot={out}", f"--window-size={size[0]},{size[1]}")
    return out
