"""The HTML report in a real headless Chromium (Debian's `chromium`): a screenshot is
not blank, the page makes no network request and logs no console message, every check id is visible,
and a class named with markup is shown as text.

Skipped when chromium is not installed, except under CI (environment variable CI set), where a
missing browser is a failure: `.ci/run` installs it.
"""
from __future__ import annotations

import fcntl
import json
import os
import queue
import shutil
import subprocess
import threading
import time
from urllib.parse import urlparse

import numpy as np
import pytest
from PIL import Image

from test_report_html import CHECK_IDS, EVIL, sample_result

from readkit.report.html_report import CSP, render_html

TIMEOUT_S = 60
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def find_chromium() -> str | None:
    for name in ("chromium", "/usr/bin/chromium"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def chromium() -> str:
    path = find_chromium()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("CI is set but Debian's chromium is not on PATH (.ci/run installs it with apt-get)")
        pytest.skip("chromium is not installed (apt-get install chromium) — browser test skipped locally")
    return path


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """The report of a small synthetic roster whose second class is named with markup."""
    d = tmp_path_factory.mktemp("report")
    path = d / "index.html"
    path.write_text(render_html(sample_result(classes=("scout", EVIL, "sniper"))), encoding="utf-8")
    return path


def run_chromium(chromium: str, tmp_path, *args: str) -> subprocess.CompletedProcess:
    profile = tmp_path / "profile"
    profile.mkdir(exist_ok=True)
    cmd = [chromium, *FLAGS, f"--user-data-dir={profile}", *args]
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"chromium did not finish within {TIMEOUT_S} s: {' '.join(cmd)}")


# --------------------------------------------------------------------------------------------------
# a minimal DevTools-protocol client over --remote-debugging-pipe (fd 3 in, fd 4 out, NUL-separated JSON)
# --------------------------------------------------------------------------------------------------

class PipeBrowser:
    """Chromium driven through the DevTools protocol on a pipe; no extra package, no TCP port."""

    def __init__(self, chromium: str, profile):
        r_cmd, w_cmd = os.pipe()
        r_evt, w_evt = os.pipe()
        # move the child's ends above 100 so the shell's 3</4> redirections can never clobber them
        hi_r = fcntl.fcntl(r_cmd, fcntl.F_DUPFD_CLOEXEC, 100)
        hi_w = fcntl.fcntl(w_evt, fcntl.F_DUPFD_CLOEXEC, 100)
        os.close(r_cmd)
        os.close(w_evt)
        args = [*FLAGS, f"--user-data-dir={profile}", "--remote-debugging-pipe", "about:blank"]
        self.proc = subprocess.Popen(
            ["/bin/bash", "-c", f'exec "$0" "$@" 3<&{hi_r} 4>&{hi_w} {hi_r}<&- {hi_w}>&-', chromium, *args],
            pass_fds=(hi_r, hi_w), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(hi_r)
        os.close(hi_w)
        self.out = os.fdopen(w_cmd, "wb", buffering=0)
        self.inbox: queue.Queue = queue.Queue()
        self.events: list[dict] = []
        self.next_id = 0
        self.deadline = time.monotonic() + TIMEOUT_S
        threading.Thread(target=self._read, args=(r_evt,), daemon=True).start()

    def _read(self, fd):
        buf = b""
        with os.fdopen(fd, "rb", buffering=0) as f:
            while True:
                chunk = f.read(1 << 16)
                if not chunk:
                    self.inbox.put(None)
                    return
                buf += chunk
                while b"\0" in buf:
                    msg, buf = buf.split(b"\0", 1)
                    self.inbox.put(json.loads(msg))

    def _get(self, timeout: float):
        left = self.deadline - time.monotonic()
        if left <= 0:
            pytest.fail(f"chromium DevTools session took longer than {TIMEOUT_S} s")
        msg = self.inbox.get(timeout=min(timeout, left))
        if msg is None:
            pytest.fail("chromium closed the DevTools pipe (did it crash or fail to start?)")
        return msg

    def send(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        try:
            self.out.write(json.dumps(msg).encode() + b"\0")
        except BrokenPipeError:
            pytest.fail(f"chromium is not reading the DevTools pipe (sending {method})")
        while True:
            try:
                reply = self._get(timeout=TIMEOUT_S)
            except queue.Empty:
                pytest.fail(f"no DevTools reply to {method} within {TIMEOUT_S} s")
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    pytest.fail(f"DevTools {method} failed: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def open(self, url: str, settle_s: float = 0.5) -> str:
        """Open url in a new page with Network, Runtime, Log and Page events on; wait for its load
        event and then `settle_s` of quiet. Returns the session id."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Network", "Runtime", "Log", "Page"):
            self.send(f"{domain}.enable", session=session)
        self.send("Page.navigate", {"url": url}, session=session)
        loaded = False
        while True:
            try:
                msg = self._get(timeout=settle_s if loaded else 1.0)
            except queue.Empty:
                if loaded:
                    return session
                continue
            self.events.append(msg)
            if msg.get("method") == "Page.loadEventFired" and msg.get("sessionId") == session:
                loaded = True

    def evaluate(self, expression: str, session: str):
        return self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True},
                         session=session)["result"].get("value")

    def requests(self) -> list[str]:
        return [e["params"]["request"]["url"] for e in self.events if e.get("method") == "Network.requestWillBeSent"]

    def console(self) -> list[str]:
        """Every console message, log entry (CSP violations, failed loads) and uncaught exception."""
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.consoleAPICalled":
                out.append(f"console.{p.get('type')}: " + " ".join(str(a.get("value")) for a in p.get("args", [])))
            elif m == "Log.entryAdded":
                out.append(f"log {p['entry'].get('level')}: {p['entry'].get('text')}")
            elif m == "Runtime.exceptionThrown":
                out.append(f"exception: {p.get('exceptionDetails', {}).get('text')}")
        return out

    def close(self):
        try:
            self.out.write(json.dumps({"id": 0, "method": "Browser.close"}).encode() + b"\0")
        except (BrokenPipeError, ValueError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.out.close()


def external(urls: list[str], page_url: str) -> list[str]:
    """Requests other than the page itself and data: URIs."""
    return [u for u in urls if u != page_url and urlparse(u).scheme != "data"]


def browse(chromium, tmp_path, url):
    b = PipeBrowser(chromium, tmp_path / "profile-cdp")
    try:
        session = b.open(url)
        facts = {"text": b.evaluate("document.body.innerText", session),
                 "scripts": b.evaluate("document.scripts.length", session),
                 "images": b.evaluate("Array.from(document.images).filter(i => i.complete && i.naturalWidth > 0).length",
                                      session),
                 "all_images": b.evaluate("document.images.length", session)}
    finally:
        b.close()
    return b, facts


# --------------------------------------------------------------------------------------------------
# the tests
# --------------------------------------------------------------------------------------------------

def dump_dom(chromium, tmp_path, url) -> tuple[str, list[str], subprocess.CompletedProcess]:
    """(DOM after load, chromium's console log lines, the run) with --enable-logging=stderr --v=1."""
    res = run_chromium(chromium, tmp_path, "--enable-logging=stderr", "--v=1", "--dump-dom", url)
    return res.stdout, [ln for ln in res.stderr.splitlines() if "CONSOLE" in ln], res


def test_screenshot_is_not_blank(chromium, page, tmp_path):
    png = tmp_path / "shot.png"
    res = run_chromium(chromium, tmp_path, f"--screenshot={png}", "--window-size=1280,2000", page.as_uri())
    assert png.exists(), f"chromium wrote no screenshot (exit {res.returncode}): {res.stderr[-2000:]}"
    img = np.asarray(Image.open(png).convert("RGB"))
    assert img.shape == (2000, 1280, 3)
    grey = img.astype(float) @ np.array([0.2126, 0.7152, 0.0722])
    assert grey.std() > 20.0, f"screenshot looks blank: luminance std {grey.std():.1f}"
    colours = np.unique((img // 16).reshape(-1, 3), axis=0)
    assert len(colours) > 40, f"only {len(colours)} distinct colours in the screenshot"
    # the overall FAIL badge (#c5221f) is drawn at the top of the page
    fail = np.all(np.abs(img[:400].astype(int) - (0xC5, 0x22, 0x1F)) <= 6, axis=2)
    assert fail.sum() > 500, "the red FAIL verdict badge is not at the top of the page"


def test_no_network_request_no_console_message_and_all_visible(chromium, page, tmp_path):
    b, facts = browse(chromium, tmp_path, page.as_uri())
    assert b.requests() and b.requests()[0] == page.as_uri(), b.requests()[:3]
    assert external(b.requests(), page.as_uri()) == []
    assert b.console() == [], b.console()
    assert facts["scripts"] == 0
    assert facts["all_images"] > 0 and facts["images"] == facts["all_images"], facts
    for cid in CHECK_IDS:                       # innerText holds only rendered (visible) text
        assert cid in facts["text"], cid
    assert EVIL in facts["text"]                # the markup class name is text on the page


def test_the_harness_catches_external_requests_and_console_errors(chromium, tmp_path):
    """Negative control: a page with an https image and a console.error is caught by both checks,
    and the report's CSP blocks the image and logs the violation."""
    bad = tmp_path / "bad.html"
    bad.write_text('<!DOCTYPE html><meta charset="utf-8"><p>x</p><img src="https://example.invalid/a.png">'
                   '<script>console.error("boom")</script>', encoding="utf-8")
    b, _ = browse(chromium, tmp_path, bad.as_uri())
    assert external(b.requests(), bad.as_uri()) == ["https://example.invalid/a.png"]
    assert any("boom" in line for line in b.console()), b.console()
    csp = tmp_path / "csp.html"
    csp.write_text(f'<!DOCTYPE html><meta charset="utf-8"><meta http-equiv="Content-Security-Policy" content="{CSP}">'
                   '<p>x</p><img src="https://example.invalid/a.png">', encoding="utf-8")
    b, _ = browse(chromium, tmp_path, csp.as_uri())
    assert any("Content Security Policy" in line for line in b.console()), b.console()
    _, console, _ = dump_dom(chromium, tmp_path, bad.as_uri())           # and the log-based check
    assert any('"boom"' in line for line in console), console


def test_dump_dom_shows_every_check_id_and_the_markup_as_text(chromium, page, tmp_path):
    dom, console, res = dump_dom(chromium, tmp_path, page.as_uri())
    assert "</html>" in dom, f"no DOM dumped (exit {res.returncode}): {res.stderr[-2000:]}"
    for cid in CHECK_IDS:
        assert f"<code>{cid}</code>" in dom, cid
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in dom
    assert "<script" not in dom.lower()
    assert "Content-Security-Policy" in dom
    assert console == [], console
