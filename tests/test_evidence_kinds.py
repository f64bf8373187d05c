"""The evidence contract (readkit.analyzers.evidence): every analyzer's findings carry only the
evidence kinds it declares, and the report draws every kind, whichever analyzer emits it — a new
analyzer needs no change in readkit/report/."""
from __future__ import annotations

import base64
import io
import re

import numpy as np
import pytest
from PIL import Image

from test_report_html import EVIL, IMG_SRC, decode_png, sample_result

from readkit.analyzers import all_analyzers
from readkit.analyzers.base import Analyzer, Metric, Threshold, measure
from readkit.analyzers.evidence import (KINDS, ImageGrid, MaskSheet, Matrix, Picture, PictureRow, PlotSeries,
                                        Table)
from readkit.audit import run_audit
from readkit.report.html_report import render_html
from readkit.report.json_report import dumps_report
from reference_shading.plan import Needs


@pytest.fixture(scope="module")
def sample():
    return sample_result()


# --------------------------------------------------------------------------------------------------
# every registered analyzer keeps to its declaration
# --------------------------------------------------------------------------------------------------

def test_every_analyzer_emits_exactly_its_declared_kinds(sample):
    """On the synthetic roster (frames, thumbnails, silhouettes: everything an analyzer can show),
    each analyzer's evidence is made of kinds it declares, and it declares none it never emits."""
    for cid, analyzer in all_analyzers().items():
        emitted = [e for m in sample.measurements if m.check == cid for e in m.evidence]
        assert all(type(e) in KINDS.values() for e in emitted), (cid, {type(e) for e in emitted})
        assert {e.KIND for e in emitted} == set(analyzer.evidence), cid


def test_an_analyzer_declaring_an_unknown_kind_is_refused():
    with pytest.raises(ValueError, match=r"evidence \['hologram'\]: expected some of"):
        fake_analyzer(evidence=frozenset({"hologram"}))


# --------------------------------------------------------------------------------------------------
# every kind renders, from an analyzer the report has never heard of
# --------------------------------------------------------------------------------------------------

CHECK = "evidence_demo"
METRICS = {"score": Metric("points", Threshold(good=10.0, poor=5.0))}


def demo_evidence(frames: dict) -> list:
    """One of each kind, every label carrying markup (it must come out as text)."""
    rgba = next(iter(frames.values()))
    mask = np.zeros((32, 16), bool)
    mask[4:30, 4:12] = True
    return [
        Picture(np.linspace(-1.0, 2.0, 64).reshape(8, 8), f"demo scalar map {EVIL}"),
        PictureRow(f"demo pair {EVIL}", (Picture(mask, "left mask"), Picture(~mask, "right mask")), note="demo row note"),
        MaskSheet(f"demo sheet {EVIL}", {(c, "front", s): mask[::32 // s, ::32 // s] for c in ("scout", "heavy")
                                         for s in (32, 16)}),
        Matrix(f"demo matrix {EVIL}", ("scout", EVIL), ("scout", EVIL), ((1.0, 7.5), (None, 12.0)), "rows here",
               "cols here", (5.0, 10.0), higher_is_worse=False, note="demo matrix note"),
        PlotSeries((1, 2, 3), (4.0, 6.0, 9.0), "demo x", f"demo y {EVIL}", threshold=7.0),
        ImageGrid.by_class({k: rgba for k in frames}, f"demo grid {EVIL}", max_px=40, note="demo grid note"),
        Table(f"demo table {EVIL}", ("band", "value"), (("feet", "1.5"), (EVIL, "2.5"))),
    ]


def fake_analyzer(**kw) -> Analyzer:
    def run(inputs, grading):
        from readkit.colour import rgba8
        frames = {k: rgba8(f.rgb, f.alpha) for k, f in inputs.frames.items()}
        th = grading["score"]
        out = [measure(CHECK, "roster", None, None, 12.0, "points", th, evidence=demo_evidence(frames))]
        for (cls, team, view), f in inputs.frames.items():
            out.append(measure(CHECK, cls, team, view, 3.0, "points", th, reason_if_bad=f"{cls} {team} is low",
                               evidence=[Picture(f.alpha >= 0.5, f"finding mask {cls} {team}"),
                                         PlotSeries((0.0, 1.0), (2.0, 3.0), "finding x", "finding y", threshold=th.good),
                                         Table("finding table", ("k", "v"), ((cls, team),))]))
        return out
    return Analyzer(**{"id": CHECK, "title": "Demo evidence shows", "failure_title": "Demo evidence fails",
                       "label": "demo", "explanation": "Shows one of each evidence kind.", "needs": Needs(),
                       "metrics": METRICS, "run": run,
                       "evidence": frozenset(KINDS), **kw})


def tiny_manifest(folder) -> str:
    """Two classes, two teams, front view: 24 x 12 px figures on transparent PNGs."""
    folder.mkdir()
    lines = ['name = "demo"']
    for cls, width in (("scout", 4), ("heavy", 8)):
        for team, colour in (("red", (200, 40, 30)), ("blu", (40, 80, 200))):
            img = np.zeros((24, 12, 4), np.uint8)
            img[2:22, 6 - width // 2:6 + width // 2] = (*colour, 255)
            Image.fromarray(img).save(folder / f"{cls}_{team}.png")
            lines += ["[[images]]", f'class = "{cls}"', f'team = "{team}"', f'image = "{cls}_{team}.png"']
    path = folder / "manifest.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.fixture
def demo_page(tmp_path, use_analyzers):
    use_analyzers(fake_analyzer())
    result = run_audit(tiny_manifest(tmp_path / "shots"))
    assert {c["id"] for c in result.report["checks"]} == {CHECK}
    assert "demo pair" not in dumps_report(result.report)     # evidence is for the page, never report.json
    return render_html(result)


def _section(page: str) -> str:
    start = page.index(f'id="check-{CHECK}"')
    return page[start:page.index("<footer", start)]


def test_every_kind_is_drawn_in_the_section_of_an_unknown_analyzer(demo_page):
    sec = _section(demo_page)
    shown = f"{EVIL}".replace("<", "&lt;").replace(">", "&gt;")
    # roster-level evidence opens the section, each kind by its own renderer, markup as text
    for title in ("demo pair", "demo sheet", "demo matrix", "demo grid", "demo table"):
        assert f"<h3>{title} {shown}</h3>" in sec, title
    assert f"demo scalar map {shown} (colour scale: light blue −2 … black 0 … light red +2)" in sec    # picture + legend
    assert "demo row note" in sec and 'alt="left mask"' in sec and 'alt="right mask"' in sec   # picture row
    assert 'alt="heavy front 16 px"' in sec and "Sizes shown: 32, 16 px tall" in sec          # mask sheet
    # matrix: 7.5 is halfway from good 10 to poor 5 -> alpha 0.85 * 0.5; None is "–"; diagonal outlined
    assert 'style="background: rgba(214, 39, 40, 0.425)">7.5</td>' in sec and "<td>–</td>" in sec
    assert '<td style="background: rgba(214, 39, 40, 0.0)" class="diag">12</td>' in sec
    assert f"roster: demo y {shown} by demo x; dashed red line: threshold 7" in sec            # roster plot
    assert "demo grid note" in sec and "red<br>front" in sec and 'alt="heavy blu front"' in sec  # image grid
    assert f"<td>{shown}</td><td>2.5</td>" in sec                                              # table
    # the failing class findings: each its own plot with both threshold points, its pictures and tables
    assert ("scout, front view, RED: finding y by finding x; green dashed line: pass (10), red dashed line: "
            "fail (5)") in sec
    assert 'alt="finding mask heavy blu"' in sec and "<h3>finding table</h3>" in sec
    assert "<script" not in demo_page.lower()


def test_every_picture_of_every_kind_is_an_embedded_image(demo_page):
    srcs = IMG_SRC.findall(_section(demo_page))
    # 1 scalar map + 2 row + 4 sheet + 1 roster plot + 4 grid + per failing finding (4) a mask, the render
    # and its own plot
    assert len(srcs) == 1 + 2 + 4 + 1 + 4 + 4 * 3
    for s in srcs:
        if s.startswith("data:image/png;"):
            assert decode_png(s).size > 0
        else:                                          # the plots: lossless WebP
            assert s.startswith("data:image/webp;base64,")
            assert np.asarray(Image.open(io.BytesIO(base64.b64decode(s.split(",", 1)[1])))).size > 0
    assert not re.search(r'src="(?!data:image/(png|webp);base64,)', demo_page)
