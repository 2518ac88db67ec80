"""Drive Debian's headless Chromium from a test, with nothing but the standard library.

Chromium is started with ``--remote-debugging-pipe``: it reads Chrome DevTools Protocol
commands from file descriptor 3 and writes its answers and events to descriptor 4, each
message JSON ended by a NUL byte.  No driver, no websocket library, no download; the browser
opens no port.  Every wait is bounded (a hang guard, never a timing assertion).
"""
from __future__ import annotations

import json
import os
import select
import shutil
import subprocess
import tempfile
import time

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--disable-dev-shm-usage", "--remote-debugging-pipe"]


def chromium() -> str | None:
    """The browser's path, or None when this machine has none."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


class Browser:
    """One headless browser and one page in it (``open``, ``evaluate``, ``click``)."""

    def __init__(self, executable: str, guard: float = 120.0) -> None:
        self.guard = guard
        self.profile = tempfile.TemporaryDirectory(prefix="dl-browser-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def wire():
            # in the child: fds 3 and 4 become the pipe's ends (moved up first, so that one
            # end already at 3 or 4 is not overwritten by the other); dup2 leaves them
            # inheritable, and close_fds=False keeps them (subprocess closes fds after this)
            import fcntl
            ends = [fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in (to_browser_r, from_browser_w)]
            os.dup2(ends[0], 3)
            os.dup2(ends[1], 4)

        self.process = subprocess.Popen(
            [executable, *FLAGS, f"--user-data-dir={self.profile.name}", "about:blank"],
            close_fds=False, preexec_fn=wire, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._next = 0
        self.events: list[dict] = []
        self.session: str | None = None

    def send(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self._next += 1
        message = {"id": self._next, "method": method, "params": params or {}}
        if session or self.session:
            message["sessionId"] = session or self.session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + self.guard
        while True:
            for reply in self._read(deadline):
                if reply.get("id") == self._next:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
                self.events.append(reply)

    def _read(self, deadline: float) -> list[dict]:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError("the browser did not answer (hang guard)")
        ready, _, _ = select.select([self._from_browser], [], [], left)
        if not ready:
            raise TimeoutError("the browser did not answer (hang guard)")
        chunk = os.read(self._from_browser, 1 << 20)
        if not chunk:
            raise RuntimeError("the browser closed its pipe")
        self._buffer += chunk
        *messages, self._buffer = self._buffer.split(b"\0")
        return [json.loads(m) for m in messages if m]

    def open(self, url: str) -> None:
        """A new page at ``url``, its network events recorded in :attr:`events`."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = self.send("Target.attachToTarget",
                                 {"targetId": target, "flatten": True})["sessionId"]
        self.send("Network.enable")
        self.send("Page.enable")
        self.send("Page.navigate", {"url": url})

    def evaluate(self, expression: str):
        result = self.send("Runtime.evaluate", {"expression": expression,
                                                "returnByValue": True, "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_for(self, expression: str, guard: float | None = None):
        """Poll ``expression`` until it is truthy; its value.  Bounded by a hang guard.  (A DOM
        node comes back as ``{}``, which is false: ask ``!!node``.)"""
        deadline = time.monotonic() + (guard or self.guard)
        while time.monotonic() < deadline:
            try:
                value = self.evaluate(expression)
            except RuntimeError:           # the page is still loading
                value = None
            if value:
                return value
            time.sleep(0.2)
        raise TimeoutError(f"still false after the hang guard: {expression}")

    def click(self, selector: str) -> None:
        """A real mouse click at the middle of the element (as a student clicks)."""
        box = self.evaluate(f"(() => {{ const e = document.querySelector({json.dumps(selector)}); "
                            f"e.scrollIntoView({{block: 'center'}}); "
                            f"const r = e.getBoundingClientRect(); return [r.x + r.width / 2, "
                            f"r.y + r.height / 2]; }})()")
        for kind in ("mousePressed", "mouseReleased"):
            self.send("Input.dispatchMouseEvent", {"type": kind, "x": box[0], "y": box[1],
                                                   "button": "left", "clickCount": 1})

    def type_text(self, text: str) -> None:
        """Type ``text`` at the caret, as a keyboard would."""
        self.send("Input.insertText", {"text": text})

    def requested_urls(self) -> list[str]:
        return [e["params"]["request"]["url"] for e in self.events
                if e.get("method") == "Network.requestWillBeSent"]

    def close(self) -> None:
        import signal
        try:        # the browser and its helper processes: the group it leads
            os.killpg(self.process.pid, signal.SIGKILL)
        except OSError:
            pass
        try:
            self.process.wait(timeout=30)
        finally:
            for fd in (self._to_browser, self._from_browser):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self.profile.cleanup()
