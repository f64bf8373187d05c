"""The HTML report in a real headless Chromium (Debian's `chromium`): a screenshot is
not blank, the page makes no network request and logs no console message, every check id is visible,
and a class named with markup is shown as text. On the flawed example, at 1400 and 800 px: the
verdict and the start of "Fix these first" are on the first screen without sideways scrolling, the
list has one group per planted flaw (read from the roster's notes), no ring is green beside FAIL,
the page stays under 2 MB, and a screenshot of each width is left in the test's temporary folder.

Skipped when chromium is not installed, except under CI (environment variable CI set), where a
missing browser is a failure: `.ci/run` installs it.
"""
from __future__ import annotations

import base64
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

from assets import FLAWED
from test_report_html import CHECK_IDS, EVIL, sample_result

from readkit.inputs.roster import load_roster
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


# --------------------------------------------------------------------------------------------------
# the flawed example as an art lead sees it: the first screen at 1400 and 800 px
# --------------------------------------------------------------------------------------------------

WIDTHS = (1400, 800)
FOLD_PX = 900                      # the height of the first screen
SIZE_BUDGET = 2_000_000            # bytes of index.html (issue 17)
PLANTED = "planted flaw"           # how the flawed roster's notes mark a planted flaw


def planted_flaws(roster_path) -> set[tuple[str, str]]:
    """(class, check id) of every planted flaw: the class notes that start with "planted flaw", and
    ("roster", check id) for the roster's own (examples/tf2_roster_flawed/roster.toml; adding a flaw
    there is adding its note)."""
    notes = load_roster(roster_path, check_meshes=False).notes
    per_class = {(cls, cid) for cls, own in notes.get("classes", {}).items() for cid, text in own.items()
                 if cid != "*" and text.lower().startswith(PLANTED)}
    return per_class | {("roster", cid) for cid, text in notes.get("roster", {}).items()
                        if text.lower().startswith(PLANTED)}


@pytest.fixture(scope="module")
def flawed_page(tmp_path_factory, chromium):
    """The flawed example's report (every class and view at the roster's own quality; no accuracy run,
    which changes no status) written where a person can open it."""
    from readkit.audit import run_audit

    d = tmp_path_factory.mktemp("flawed_report")
    result = run_audit(FLAWED, accuracy=False)
    path = d / "index.html"
    path.write_text(render_html(result), encoding="utf-8")
    return path, result


FIRST_SCREEN_JS = """(() => {
  const box = el => { const r = el.getBoundingClientRect(); return {top: r.top, bottom: r.bottom, left: r.left, right: r.right}; };
  const verdict = document.querySelector('header.verdict');
  const fix = document.querySelector('#fix-first');
  const groups = Array.from(document.querySelectorAll('li.fix-group'));
  const wide = el => Array.from(el.querySelectorAll('*')).concat([el])
      .filter(e => e.scrollWidth > e.clientWidth + 1 && getComputedStyle(e).overflowX !== 'visible').length;
  return {
    inner: [window.innerWidth, window.innerHeight],
    verdict: box(verdict), fix: box(fix), fixHeading: box(fix.querySelector('h2')),
    first: groups.length ? box(groups[0]) : null,
    scrollers: wide(verdict) + wide(fix),
    groups: groups.map(g => ({classes: g.dataset.classes.split(' '), checks: g.dataset.checks.split(' '),
                               text: g.innerText})),
    rings: Array.from(document.querySelectorAll('tr.check-row')).map(r => ({
      check: r.dataset.check, status: r.dataset.status,
      badge: r.querySelector('.badge').innerText.trim().toLowerCase(),
      stroke: (r.querySelector('.gauge .arc') ? getComputedStyle(r.querySelector('.gauge .arc')).stroke : null)})),
    fail: getComputedStyle(document.documentElement).getPropertyValue('--fail').trim(),
    pass: getComputedStyle(document.documentElement).getPropertyValue('--pass').trim(),
  };
})()"""


def _rgb(css: str) -> tuple[int, int, int]:
    """'rgb(1, 2, 3)' or '#010203' as a tuple."""
    css = css.strip()
    if css.startswith("#"):
        return tuple(int(css[i:i + 2], 16) for i in (1, 3, 5))
    return tuple(int(float(v)) for v in css[css.index("(") + 1:css.index(")")].split(",")[:3])


def test_flawed_first_screen_at_1400_and_800_px(chromium, flawed_page, tmp_path):
    path, result = flawed_page
    size = path.stat().st_size
    print(f"\nflawed example report: {size / 1e6:.2f} MB ({path})")
    assert size <= SIZE_BUDGET, f"index.html is {size} bytes, over the {SIZE_BUDGET} budget"
    planted = planted_flaws(FLAWED)
    assert planted, "the flawed roster marks no planted flaw in its notes"
    b = PipeBrowser(chromium, tmp_path / "profile-flawed")
    shots = {}
    try:
        session = b.open(path.as_uri())
        facts = {}
        for w in WIDTHS:
            b.send("Emulation.setDeviceMetricsOverride", {"width": w, "height": FOLD_PX, "deviceScaleFactor": 1,
                                                          "mobile": False}, session=session)
            facts[w] = b.evaluate(FIRST_SCREEN_JS, session)
            png = b.send("Page.captureScreenshot", {"format": "png"}, session=session)["data"]
            shots[w] = tmp_path / f"flawed_first_screen_{w}px.png"
            shots[w].write_bytes(base64.b64decode(png))
    finally:
        b.close()
    print("screenshots: " + ", ".join(str(p) for p in shots.values()))
    assert external(b.requests(), path.as_uri()) == []
    assert b.console() == [], b.console()
    for w, f in facts.items():
        assert f["inner"] == [w, FOLD_PX], f["inner"]
        # the verdict and the start of the fix-first list (its heading and first group) on the first screen
        assert 0 <= f["verdict"]["top"] and f["verdict"]["bottom"] <= FOLD_PX, (w, f["verdict"])
        assert f["fixHeading"]["bottom"] <= FOLD_PX and f["first"]["bottom"] <= FOLD_PX, (w, f["first"])
        # nothing in them scrolls sideways, and they fit the window
        assert f["scrollers"] == 0, w
        assert f["verdict"]["right"] <= w and f["fix"]["right"] <= w, (w, f["verdict"], f["fix"])
        # one group per planted flaw, no more, no fewer: each flaw in exactly one group, one flaw per group
        groups = f["groups"]
        assert len(groups) == len(planted), (w, [g["text"].splitlines()[1] for g in groups], sorted(planted))
        for cls, cid in planted:
            hits = [g for g in groups if cls in g["classes"] and cid in g["checks"]]
            assert len(hits) == 1, (cls, cid, [(g["classes"], g["checks"]) for g in groups])
        # no ring green beside FAIL: a failing check's ring is drawn in the fail colour
        for r in f["rings"]:
            assert r["badge"] == (r["status"] if r["status"] != "none" else "no findings")
            if r["status"] == "fail":
                assert _rgb(r["stroke"]) == _rgb(f["fail"]) != _rgb(f["pass"]), r
    # the screenshots are the page (not blank) and show the red FAIL badge
    for w, p in shots.items():
        img = np.asarray(Image.open(p).convert("RGB"))
        assert img.shape[:2] == (FOLD_PX, w)
        fail = np.all(np.abs(img.astype(int) - (0xC5, 0x22, 0x1F)) <= 6, axis=2)
        assert fail.sum() > 500, w
