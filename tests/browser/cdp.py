"""A headless Chromium driven over the DevTools protocol (for the viewer's browser test).

:class:`Chromium` starts Debian's ``chromium`` headless with software WebGL
(SwiftShader), opens one page, and offers ``navigate``, ``screenshot`` (PNG
bytes) and the console errors seen so far. Nothing but loopback is contacted.

Run alone, it takes one screenshot of a URL::

    python tests/browser/cdp.py http://127.0.0.1:8080 /tmp/shot.png
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from websockets.sync.client import connect

#: Flags of the headless browser (software GL, no network beyond the page, no first-run UI).
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-extensions", "--mute-audio", "--hide-scrollbars",
)  # fmt: skip


def chromium_path() -> str | None:
    """Path of the chromium executable, or ``None``."""
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


class Chromium:
    """One headless browser and one page (close it with :meth:`close`)."""

    def __init__(self, width: int = 1280, height: int = 800, timeout: float = 30.0):
        exe = chromium_path()
        if exe is None:
            raise FileNotFoundError("chromium is not installed")
        self.profile = tempfile.mkdtemp(prefix="flexarm-chromium-")
        self.proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={self.profile}", f"--window-size={width},{height}",
             "--remote-debugging-port=0", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        port_file = Path(self.profile) / "DevToolsActivePort"
        deadline = time.monotonic() + timeout
        while not (port_file.is_file() and len(port_file.read_text().split()) >= 2):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.close()
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.1)
        port, path = port_file.read_text().split()[:2]
        self.ws = connect(f"ws://127.0.0.1:{port}{path}", max_size=None, open_timeout=timeout)
        self._id = 0
        self._lock = threading.Lock()
        self.events: list[dict] = []
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable", session=True)
        self.call(
            "Emulation.setDeviceMetricsOverride",
            session=True, width=width, height=height, deviceScaleFactor=1, mobile=False,
        )  # fmt: skip

    def call(self, method: str, session: bool = False, timeout: float = 60.0, **params):
        """Send one DevTools command and return its result (events are kept)."""
        with self._lock:
            self._id += 1
            msg = {"id": self._id, "method": method, "params": params}
            if session:
                msg["sessionId"] = self.session
            self.ws.send(json.dumps(msg))
            deadline = time.monotonic() + timeout
            while True:
                reply = json.loads(self.ws.recv(timeout=max(0.1, deadline - time.monotonic())))
                if reply.get("id") == self._id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
                if "method" in reply:
                    self.events.append(reply)

    def navigate(self, url: str) -> None:
        """Open ``url`` in the page."""
        self.call("Page.navigate", session=True, url=url)

    def screenshot(self) -> bytes:
        """PNG of the page's viewport."""
        return base64.b64decode(self.call("Page.captureScreenshot", session=True, format="png")["data"])  # fmt: skip

    def evaluate(self, expression: str):
        """Value of a JavaScript expression in the page."""
        res = self.call("Runtime.evaluate", session=True, expression=expression, returnByValue=True)
        return res.get("result", {}).get("value")

    def console_errors(self) -> list[str]:
        """Console errors, uncaught exceptions and error log entries seen so far."""
        self.call("Runtime.evaluate", session=True, expression="1")  # drain pending events
        out = []
        for e in self.events:
            p = e.get("params", {})
            if e["method"] == "Runtime.consoleAPICalled" and p.get("type") == "error":
                out.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))  # fmt: skip
            elif e["method"] == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                out.append(d.get("exception", {}).get("description") or d.get("text", ""))
            elif e["method"] == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                out.append(p["entry"].get("text", "") + " " + p["entry"].get("url", ""))
        return out

    def close(self) -> None:
        """Stop the browser and remove its profile."""
        try:
            if getattr(self, "ws", None) is not None:
                self.ws.close()
        finally:
            if self.proc.poll() is None:
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait(timeout=10)
            shutil.rmtree(self.profile, ignore_errors=True)


if __name__ == "__main__":  # pragma: no cover - manual use
    browser = Chromium()
    try:
        browser.navigate(sys.argv[1])
        time.sleep(float(os.environ.get("WAIT", "10")))
        Path(sys.argv[2]).write_bytes(browser.screenshot())
        print("\n".join(browser.console_errors()) or "no console errors")
    finally:
        browser.close()
