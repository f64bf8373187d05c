"""The report is safe to open, end to end through `readkit audit`: roster-provided
strings full of markup (class, team, material, part/node, role names) come out as text in
index.html; no script, event handler or external resource; no absolute path in either file.
"""
from __future__ import annotations

import html.parser
import json
import re

import pytest

from assets import box_glb, nonempty

EVIL = '<script>alert(1)</script>'
EVIL_ATTR = '"><img src=x onerror=alert(2)>'


def evil_glb(path):
    """A GLB whose node names (the part labels) are markup."""
    box_glb(path, feet_name="<b>feet</b>", chest_name="<svg onload=alert(3)>")


def _toml_key(s):
    return json.dumps(s)        # a TOML basic string is JSON-compatible for these characters


ROSTER = f"""\
name = {_toml_key("<i>roster</i>")}
views = ["front", "side"]
silhouette_sizes = [32]
[quality]
height_px = 48
spp = 1
thumbnail_px = 16
[rig]
ambient = {{ uniform = "#404040" }}
[[rig.lights]]
name = {_toml_key("<u>key</u>")}
direction = [0.0, 0.3, 1.0]
[roles]
feet = ["<b>feet</b>"]
chest = ["<svg onload=alert(3)>"]
[materials.{_toml_key("<em>cloth</em>")}]
albedo = "#808080"
[teams.{_toml_key(EVIL_ATTR)}]
colour = "#B8383B"
[teams.{_toml_key(EVIL_ATTR)}.materials]
{_toml_key("<em>cloth</em>")} = {{ albedo = "#B8383B" }}
[teams.blu]
colour = "#5885A2"
[teams.blu.materials]
{_toml_key("<em>cloth</em>")} = {{ albedo = "#5885A2" }}
[classes.{_toml_key(EVIL)}]
mesh = "evil.glb"
labels = "node"
material = "<em>cloth</em>"
[classes.{_toml_key("a&b")}]
mesh = "missing.glb"
"""


class Tags(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


@pytest.fixture(scope="module")
def audited(tmp_path_factory):
    d = tmp_path_factory.mktemp("evil")
    evil_glb(d / "evil.glb")
    (d / "roster.toml").write_text(ROSTER, encoding="utf-8")
    import io
    import contextlib

    from readkit.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["audit", str(d / "roster.toml"), "--out", str(d / "out"), "--no-accuracy"])
    return d, code, err.getvalue()


def test_audit_ran_and_reported_the_broken_class(audited):
    d, code, err = audited
    assert code == 2                       # the "a&b" class has no mesh: error entries, rest audited
    rep = json.loads((d / "out" / "report.json").read_text())
    assert {c["subject"] for c in rep["checks"] if c["status"] == "error"} == {"a&b"}
    assert any(c["subject"] == EVIL and c["status"] != "error" for c in rep["checks"])


def test_no_markup_from_the_roster_becomes_a_tag(audited):
    d, _, _ = audited
    page = (d / "out" / "index.html").read_text(encoding="utf-8")
    p = Tags()
    p.feed(page)
    for tag, attrs in nonempty(p.tags, "tags in the page"):             # (inline <svg> score gauges are the report's own)
        assert tag not in ("script", "iframe", "object", "embed", "link", "base", "form", "foreignobject"), tag
        assert not any(k.lower().startswith("on") for k in attrs), (tag, attrs)
        if tag == "img":
            assert attrs.get("src", "").startswith("data:image/"), attrs
    for text in ("<script>alert(1)", "<img src=x", "<svg onload", "<b>feet</b>", "<em>cloth</em>", "<i>roster</i>",
                 "<u>key</u>"):
        assert text not in page, text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page          # the class name is shown, as text


def test_no_external_resource_and_no_absolute_path(audited):
    d, _, _ = audited
    page = (d / "out" / "index.html").read_text(encoding="utf-8")
    report = (d / "out" / "report.json").read_text(encoding="utf-8")
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//|file:)""", page, re.I)
    assert not re.search(r"url\(\s*['\"]?(https?:|//|file:)", page, re.I)
    assert "@import" not in page
    for text in (page, report, json.dumps(json.loads(report))):
        assert str(d) not in text and str(d.resolve()) not in text
    rep = json.loads(report)
    reasons = [c["reason"] for c in rep["checks"] if c["subject"] == "a&b"]
    assert reasons and all("missing.glb" in r and r.startswith("roster.toml: classes.a&b.mesh") for r in reasons)
