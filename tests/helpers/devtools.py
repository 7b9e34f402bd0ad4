"""Headless Chromium driven over the DevTools protocol, through the pipe Chromium offers
(``--remote-debugging-pipe``: JSON messages ending in NUL, read on fd 3, written on fd 4),
so that no browser driver or socket library is needed: a page's links clicked as a user
clicks them (mouse events at their place), every request and dialog of every tab seen."""

from __future__ import annotations

import json
import os
import select
import subprocess
import tempfile
import time
from pathlib import Path

from .chromium import FLAGS, executable


class Browser:
    """One headless Chromium; every tab it opens is attached, its requests (URLs) and
    JavaScript dialogs recorded (dialogs dismissed), before its scripts run."""

    def __init__(self) -> None:
        exe = executable()
        if exe is None:
            raise FileNotFoundError("chromium is not installed (apt-get install chromium)")
        # Chromium may still be writing its profile as it is killed: cleaned up regardless.
        self.profile = tempfile.TemporaryDirectory(
            prefix="chromium-profile-", ignore_cleanup_errors=True
        )
        to_r, self._to = os.pipe()
        self._from, from_w = os.pipe()

        def pipes() -> None:  # in the child: its fd 3 reads our messages, fd 4 answers
            a, b = os.dup(to_r), os.dup(from_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        env = dict(os.environ, HOME=self.profile.name)
        self.proc = subprocess.Popen(
            [
                exe,
                *FLAGS,
                "--remote-debugging-pipe",
                f"--user-data-dir={self.profile.name}",
                "about:blank",
            ],
            preexec_fn=pipes,
            pass_fds=(3, 4),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_r)
        os.close(from_w)
        self._buf, self._id = b"", 0
        self.requests: list[str] = []  # every URL any tab asked for
        self.dialogs: list[str] = []  # every JavaScript dialog's message
        self.pages: dict[str, str] = {}  # session -> its tab's target id
        self.call("Target.setDiscoverTargets", {"discover": True})
        self.call(
            "Target.setAutoAttach",
            {"autoAttach": True, "waitForDebuggerOnStart": True, "flatten": True},
        )

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait()
        os.close(self._to)
        os.close(self._from)
        self.profile.cleanup()

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # The protocol: one message out, answers and events in.
    def _send(self, method: str, params: dict | None = None, session: str | None = None) -> int:
        self._id += 1
        message = {"id": self._id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to, json.dumps(message).encode() + b"\0")
        return self._id

    def _receive(self, timeout: float) -> dict | None:
        end = time.monotonic() + timeout
        while b"\0" not in self._buf:
            ready, _, _ = select.select([self._from], [], [], max(0.0, end - time.monotonic()))
            if not ready:
                return None
            chunk = os.read(self._from, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium went away")
            self._buf += chunk
        text, self._buf = self._buf.split(b"\0", 1)
        return json.loads(text)

    def call(
        self,
        method: str,
        params: dict | None = None,
        session: str | None = None,
        timeout: float = 30,
    ) -> dict:
        """The answer to one command; events that come meanwhile are handled."""
        wanted = self._send(method, params, session)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            message = self._receive(end - time.monotonic())
            if message is None:
                break
            if message.get("id") == wanted:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self._event(message)
        raise TimeoutError(f"{method}: no answer in {timeout} s")

    def settle(self, seconds: float = 0.5) -> None:
        """Handle events until none has come for ``seconds``."""
        while (message := self._receive(seconds)) is not None:
            self._event(message)

    def _event(self, message: dict) -> None:
        method, params = message.get("method"), message.get("params", {})
        if method == "Target.attachedToTarget":
            session = params["sessionId"]
            if params["targetInfo"]["type"] == "page":
                self.pages[session] = params["targetInfo"]["targetId"]
                for domain in ("Page", "Network", "Runtime"):
                    self._send(f"{domain}.enable", {}, session)
            self._send("Runtime.runIfWaitingForDebugger", {}, session)
        elif method == "Network.requestWillBeSent":
            self.requests.append(params["request"]["url"])
        elif method == "Page.javascriptDialogOpening":
            self.dialogs.append(params.get("message", ""))
            self._send("Page.handleJavaScriptDialog", {"accept": False}, message.get("sessionId"))
        elif method == "Target.targetCreated" and params["targetInfo"]["type"] == "page":
            url = params["targetInfo"].get("url")
            if url:
                self.requests.append(url)

    # What a test does with a tab.
    def open(self, url: str) -> str:
        """A new tab showing ``url``; its session."""
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.settle(0.3)
        session = next(s for s, t in self.pages.items() if t == target)
        self.go(session, url)
        return session

    def go(self, session: str, url: str) -> None:
        self.call("Page.navigate", {"url": url}, session)
        self.settle(0.5)

    def evaluate(self, session: str, expression: str):
        result = self.call(
            "Runtime.evaluate", {"expression": expression, "returnByValue": True}, session
        )
        return result.get("result", {}).get("value")

    def click(self, session: str, selector: str, index: int) -> bool:
        """Click the ``index``-th element matching ``selector`` as a user would: scrolled into
        view, the mouse pressed and released at its middle. False if there is none."""
        box = self.evaluate(
            session,
            f"""(() => {{
            const el = document.querySelectorAll({json.dumps(selector)})[{index}];
            if (!el) return null;
            el.scrollIntoView({{block: "center"}});
            const r = el.getBoundingClientRect();
            return [r.left + r.width / 2, r.top + r.height / 2];
        }})()""",
        )
        if box is None:
            return False
        for kind in ("mousePressed", "mouseReleased"):
            self.call(
                "Input.dispatchMouseEvent",
                {"type": kind, "x": box[0], "y": box[1], "button": "left", "clickCount": 1},
                session,
            )
        self.settle(0.5)
        return True


def file_url(path: Path) -> str:
    return Path(path).resolve().as_uri()
