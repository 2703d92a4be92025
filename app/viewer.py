"""Where a recording goes: the native viewer, a file, or a web viewer bound to loopback.

Python's ``rr.serve_grpc`` and ``rr.serve_web_viewer`` bind every interface, and ``rr.spawn()``
hangs and loses the data on a machine without a display. So the web viewer is the ``rerun``
command-line tool run as a child process with ``--bind 127.0.0.1``: it hosts the gRPC proxy and
the web viewer on loopback, and a session connects to it over gRPC.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import quote

LOOPBACK = "127.0.0.1"


class ViewerError(RuntimeError):
    """The rerun viewer or its server could not be started."""


def has_display() -> bool:
    """Return whether a native window can be opened here (X11 or Wayland)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rerun_executable() -> str:
    """Return the path of the ``rerun`` command-line tool that comes with rerun-sdk.

    The binary itself (in the ``rerun_cli`` package) is preferred to the ``rerun`` script in
    the environment's ``bin``: that script runs the binary as a child process, which a signal
    to the script would leave running.

    Raises
    ------
    ViewerError
        If no ``rerun`` executable can be found.
    """
    try:
        import rerun_cli

        binary = Path(rerun_cli.__file__).with_name("rerun")
        if binary.exists():
            return str(binary)
    except ImportError:
        pass
    beside = Path(sys.executable).with_name("rerun")
    if beside.exists():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerError("the `rerun` executable (from rerun-sdk) is not on PATH nor beside "
                          f"{sys.executable}; install rerun-sdk into this environment")
    return found


def rerun_env() -> dict[str, str]:
    """Return the environment for the ``rerun`` tool: ``CI=1`` keeps it from writing analytics."""
    return {**os.environ, "CI": "1"}


def free_port(host: str = LOOPBACK) -> int:
    """Return a TCP port that is free on `host` right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _accepts(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


class WebViewer:
    """A ``rerun --serve-web`` child process: gRPC proxy and web viewer, on one address.

    Parameters
    ----------
    files : sequence of path
        Recordings to load into the server (empty: wait for a session to connect and log).
    bind : str
        Address to listen on; loopback unless the user asks for more.
    grpc_port, web_port : int or None
        Ports; None picks free ones.
    server_memory_limit : str
        How much the server buffers for late viewers before dropping the oldest data.
    """

    def __init__(self, files: Sequence[str | os.PathLike] = (), *, bind: str = LOOPBACK,
                 grpc_port: int | None = None, web_port: int | None = None,
                 server_memory_limit: str = "1GiB") -> None:
        self.bind = bind
        self.host = LOOPBACK if bind in ("0.0.0.0", "::", LOOPBACK) else bind
        self.grpc_port = grpc_port or free_port()
        self.web_port = web_port or free_port()
        self.files = [str(f) for f in files]
        self.server_memory_limit = server_memory_limit
        self.process: subprocess.Popen | None = None

    @property
    def grpc_url(self) -> str:
        """URL a logging SDK connects to."""
        return f"rerun+http://{self.host}:{self.grpc_port}/proxy"

    @property
    def url(self) -> str:
        """URL to open in a browser: the web viewer, connected to the gRPC proxy."""
        return f"http://{self.host}:{self.web_port}/?url={quote(self.grpc_url, safe='')}"

    def start(self, *, timeout: float = 30.0) -> WebViewer:
        """Start the server and wait until both ports accept connections.

        Raises
        ------
        ViewerError
            If the server exits or does not listen within `timeout` seconds.
        """
        cmd = [rerun_executable(), "--serve-web", "--bind", self.bind,
               "--port", str(self.grpc_port), "--web-viewer-port", str(self.web_port),
               "--server-memory-limit", self.server_memory_limit, *self.files]
        self.process = subprocess.Popen(cmd, env=rerun_env(), stdin=subprocess.DEVNULL,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                        start_new_session=True)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                err = self.process.stderr.read().decode(errors="replace") if \
                    self.process.stderr else ""
                raise ViewerError(f"`{' '.join(cmd)}` exited with {self.process.returncode}: "
                                  f"{err.strip()[-2000:]}")
            if _accepts(self.host, self.grpc_port) and _accepts(self.host, self.web_port):
                # the server's log is not read from here on; don't let a full pipe block it
                if self.process.stderr:
                    self.process.stderr.close()
                return self
            time.sleep(0.1)
        self.stop()
        raise ViewerError(f"`{' '.join(cmd)}` did not listen on ports {self.grpc_port} and "
                          f"{self.web_port} within {timeout:.0f} s")

    def stop(self) -> None:
        """Stop the server and anything it started (SIGTERM, then SIGKILL after 5 s)."""
        if self.process is None or self.process.poll() is not None:
            return
        # the server runs in its own session: signal its whole process group
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.process.pid, signal.SIGTERM)
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()

    def __enter__(self) -> WebViewer:
        return self.start() if self.process is None else self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def wait_forever(message: str) -> None:
    """Print `message` and sleep until Ctrl-C or SIGTERM (raised as KeyboardInterrupt)."""
    print(message, flush=True)
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        print("stopped.", flush=True)


def open_native(files: Sequence[str | os.PathLike]) -> int:
    """Open recordings in the native viewer and wait for it to close; return its exit code."""
    return subprocess.call([rerun_executable(), *map(str, files)], env=rerun_env())


# ---------------------------------------------------------------------------------------------
# the web viewer in headless Chromium (for tests and documentation screenshots)

# Debian's chromium by default; SMCL_CHROMIUM names another Chromium or Chrome binary
CHROMIUM = os.environ.get("SMCL_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_FLAGS = ("--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run")
# What an offline browser reports about the viewer's calls home (telemetry, release check,
# examples, fonts); every one of them is to a non-loopback host, which `browse` blocks.
_OFFLINE_NOISE = ("Failed to load resource", "TypeError: Failed to fetch")


class BrowserReport:
    """What `browse` saw: the recording the viewer loaded, and every error reported.

    Attributes
    ----------
    rrd : bytes
        The viewer's active recording, encoded as RRD by the viewer itself.
    errors : list of str
        Page errors, a viewer panic, failed loopback requests, console errors other than the
        expected offline ones.
    seconds_to_load : float
        From opening the page until the loaded recording stopped growing.
    """

    def __init__(self, rrd: bytes, errors: list[str], seconds_to_load: float) -> None:
        self.rrd = rrd
        self.errors = errors
        self.seconds_to_load = seconds_to_load


_SAVE_JS = """() => {
  try {
    const b = window._handle.save_recording();
    let s = '';
    for (let i = 0; i < b.length; i += 0x8000)
      s += String.fromCharCode.apply(null, b.subarray(i, i + 0x8000));
    return btoa(s);
  } catch (e) { return null; }
}"""
_SIZE_JS = ("() => { try { return window._handle.save_recording().length } "
            "catch (e) { return -1 } }")


def check_browser() -> None:
    """Raise `ViewerError` saying what is missing if `browse` cannot run here."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError as exc:
        raise ViewerError("the browser needs Python playwright (pip install playwright)") from exc
    if not Path(CHROMIUM).exists():
        raise ViewerError(f"the browser needs Chromium at {CHROMIUM} (apt-get install "
                          "chromium, or set SMCL_CHROMIUM to a Chromium binary)")


def browse(url: str, *, screenshot: str | os.PathLike | None = None,
           size: tuple[int, int] = (1600, 1000), timeout: float = 120.0,
           settle: float = 4.0) -> BrowserReport:
    """Open the web viewer at `url` in headless Chromium and wait until it has loaded a recording.

    Requests to anything but 127.0.0.1 are blocked (the viewer works offline). The recording
    counts as loaded once the viewer's active recording (``WebHandle.save_recording()``) has
    stopped growing for three polls a second apart.

    Parameters
    ----------
    url : str
        The viewer's URL (``WebViewer.url``).
    screenshot : path, optional
        Where to save a PNG of the page once loaded, after `settle` more seconds of rendering.
    size : (int, int)
        Viewport width and height in pixels.
    timeout : float
        Seconds to wait for the viewer to start and load.

    Raises
    ------
    ViewerError
        If Chromium or Playwright is missing, or the recording was not loaded within `timeout`
        (and no error explains why).
    """
    import base64
    import re

    check_browser()
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    started = time.monotonic()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_FLAGS),
                                     headless=True)
        try:
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.route(re.compile(r"^(?!https?://(127\.0\.0\.1|localhost)[:/])"),
                       lambda route: route.abort())
            page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
            page.on("requestfailed", lambda r: errors.append(
                f"request failed: {r.url} {r.failure}") if re.match(
                r"^https?://(127\.0\.0\.1|localhost)[:/]", r.url) else None)
            page.on("console", lambda m: errors.append(f"console: {m.text[:500]}") if (
                m.type == "error" and not m.text.startswith(_OFFLINE_NOISE)) else None)
            page.goto(url)
            page.wait_for_function("window._handle !== undefined", timeout=timeout * 1000)
            sizes: list[int] = []
            stable = False
            while time.monotonic() - started < timeout:
                if page.evaluate("window._handle.has_panicked()"):
                    errors.append("viewer panicked: " + str(page.evaluate(
                        "window._handle.panic_message()")))
                    break
                sizes.append(int(page.evaluate(_SIZE_JS)))
                if len(sizes) >= 3 and sizes[-1] > 0 and sizes[-1] == sizes[-2] == sizes[-3]:
                    stable = True
                    break
                time.sleep(1.0)
            loaded_after = time.monotonic() - started
            encoded = page.evaluate(_SAVE_JS)
            if encoded is None or not (stable or errors):
                raise ViewerError(f"the viewer at {url} did not finish loading a recording "
                                  f"within {timeout:.0f} s (sizes seen: {sizes[-5:]}); "
                                  f"errors: {errors}")
            if screenshot is not None:
                time.sleep(settle)
                Path(screenshot).parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(screenshot))
        finally:
            browser.close()
    return BrowserReport(base64.b64decode(encoded), errors, loaded_after)
