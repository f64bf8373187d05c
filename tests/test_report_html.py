"""The HTML report (readkit.report.html_report.render_html): every check id appears, roster
names are escaped, nothing external is referenced, images are data URIs, output is deterministic."""
from __future__ import annotations

import base64
import html
import io
import re
from pathlib import Path

import markupsafe
import numpy as np
import pytest
from PIL import Image

from readkit.analyzers import all_analyzers
from readkit.analyzers import silhouette
from readkit.analyzers.base import Frame, Inputs, Measurement, Threshold
from readkit.analyzers.evidence import ImageGrid, MaskSheet, Picture, PictureRow, PlotSeries
from readkit.audit.result import AuditResult
from readkit.report.json_report import SCHEMA
from readkit.report.plots import (image_uri, plot_model, plot_uri, scalar_map_rgb, series_plot_uri,
                                  to_uint8_image)
from readkit.report.html_report import (build_context, expected_text, format_number, render_html,
                                 score_band)

CHECK_IDS = tuple(all_analyzers())
EVIL = "<script>alert(1)</script>"
TEAM_COLOURS = {"red": (0.55, 0.06, 0.05), "blu": (0.10, 0.22, 0.42)}


# --------------------------------------------------------------------------------------------------
# a small synthetic roster, measured by the real analyzers
# --------------------------------------------------------------------------------------------------

def figure_mask(kind: int, height: int) -> np.ndarray:
    """A standing figure `height` px tall: head, torso (width by kind), two legs, a weapon bar."""
    H, W = height, height
    m = np.zeros((H, W), bool)
    half = [0.12, 0.22, 0.16][kind % 3] * H
    cx = W / 2
    yy, xx = np.mgrid[0:H, 0:W]
    m |= (yy - 0.12 * H) ** 2 + (xx - cx) ** 2 <= (0.09 * H) ** 2               # head
    m |= (yy >= 0.2 * H) & (yy < 0.6 * H) & (abs(xx - cx) <= half)              # torso
    m |= (yy >= 0.6 * H) & (yy < 0.98 * H) & (abs(xx - cx) <= half) & (abs(xx - cx) >= 0.02 * H)
    if kind % 3 == 1:                                                           # a long weapon
        m |= (yy >= 0.38 * H) & (yy < 0.44 * H) & (xx >= cx) & (xx < 0.95 * W)
    return m


def character_frame(kind: int, team: str, height: int = 48, flat_feet: bool = False) -> Frame:
    """Shaded-looking frame: team colour lit from the left, darker toward the feet, part labels by height."""
    m = figure_mask(kind, height)
    H, W = m.shape
    yy, xx = np.mgrid[0:H, 0:W]
    frac = 1.0 - yy / (H - 1)                                   # 0 feet .. 1 head
    ndl = np.clip(1.0 - xx / (W - 1) * 1.6, -1.0, 1.0)
    albedo = np.broadcast_to(np.asarray(TEAM_COLOURS[team]), (H, W, 3)).copy()
    value = 0.35 + (0.0 if flat_feet else 0.65) * frac
    shade = 0.25 + 0.75 * np.clip(ndl, 0, 1)
    rgb = albedo * (value * shade)[..., None]
    rgb[..., 2] += 0.04 * (1.0 - np.clip(ndl, 0, 1))           # cool shadows
    labels = np.select([frac < 0.12, frac < 0.4, frac < 0.5, frac < 0.8], [0, 1, 2, 3], 5)
    labels = np.where(m, labels, -1)
    return Frame(rgb=np.where(m[..., None], rgb, 0.0), alpha=m.astype(float), labels=labels,
                 label_names=["feet", "legs", "waist", "chest", "weapon", "head"],
                 aovs={"ndotl": np.where(m, ndl, 0.0)[..., None], "albedo": np.where(m[..., None], albedo, 0.0)})


def srgb8(frame: Frame) -> np.ndarray:
    rgb = np.clip(frame.rgb, 0, 1)
    s = np.where(rgb <= 0.0031308, 12.92 * rgb, 1.055 * rgb ** (1 / 2.4) - 0.055)
    out = np.zeros(rgb.shape[:2] + (4,), np.uint8)
    out[..., :3] = np.round(s * 255).astype(np.uint8)
    out[..., 3] = np.round(np.clip(frame.alpha, 0, 1) * 255).astype(np.uint8)
    return out


def check_dict(m: Measurement) -> dict:
    """The report.json entry of a Measurement, as the contract lists it (ARCHITECTURE.md)."""
    d = {"id": m.check, "subject": m.subject, "team": m.team, "view": m.view, "value": m.value,
         "unit": m.unit, "threshold": m.threshold.to_dict() if m.threshold else None,
         "status": m.status, "score": m.score}
    if m.status != "pass":
        d["accuracy"] = m.accuracy
        d["reason"] = m.reason
    return d


def overall(checks) -> str:
    st = {c["status"] for c in checks}
    return "error" if "error" in st else "fail" if "fail" in st else "warn" if st & {"warn", "incomplete"} else "pass"


def sample_environments() -> dict:
    """Two small worlds for the environment checks: a warm one of slanted planks, a cool one of squares."""
    from readkit.inputs.environments import Environment

    yy, xx = np.mgrid[:60, :100]
    warm = np.where(((xx + yy) // 6 % 2 == 0)[..., None], (0.45, 0.2, 0.08), (0.3, 0.12, 0.05))
    cool = np.where(((xx // 8 + yy // 8) % 2 == 0)[..., None], (0.12, 0.18, 0.3), (0.2, 0.26, 0.38))
    return {name: Environment(name=name, team=team, source="image", path=Path(f"{name}.png"), where=name,
                              positions=((0.3, 0.95), (0.7, 0.95)), rgb=rgb)
            for name, team, rgb in (("barn", "red", warm), ("block", "blu", cool))}


def sample_result(classes=("scout", "heavy", "sniper"), views=("front",), height=48) -> AuditResult:
    """An AuditResult from the real analyzers over small synthetic frames (one class with flat feet)."""
    frames, thumbs, sils, renders = {}, {}, {}, {}
    for k, cls in enumerate(classes):
        for view in views:
            for s in (height, height // 2):
                sils[(cls, view, s)] = figure_mask(k, s)
            for team in ("red", "blu"):
                f = character_frame(k, team, height, flat_feet=(k == 0))
                frames[(cls, team, view)] = f
                renders[(cls, team, view)] = srgb8(f)
                thumbs[(cls, team, view)] = character_frame(k, team, height // 2)
    inputs = Inputs(frames=frames, silhouettes=sils, thumbnails=thumbs, settings={"colour_space": "oklab"},
                    environments=sample_environments())
    analyzers = all_analyzers()
    ms = [m for a in analyzers.values() for m in a.run(inputs, a.thresholds)]
    checks = [check_dict(m) for m in ms]
    report = {"schema": SCHEMA, "roster": "synthetic", "status": overall(checks), "checks": checks,
              "timings": {"render": 1.25, "analyse": 0.5}, "settings": {"colour_space": "oklab", "height_px": height}}
    return AuditResult(report=report, measurements=ms, renders=renders, analyzers=analyzers)


def fake_result(class_name: str = "scout", team: str = "red") -> AuditResult:
    """A hand-made AuditResult: one failing and one passing finding, no analyzers, a named class."""
    th = Threshold(good=10.0, poor=2.0)
    img = np.zeros((8, 8, 3), np.uint8)
    img[2:6, 2:6] = (200, 40, 40)
    fail = Measurement("team_separation", class_name, f"{team}|blu", "front", 1.0, "ΔE Oklab", th, "fail",
                       reason=f"{class_name} is too close", details={"note": class_name},
                       evidence=[Picture(img, f"swatches of {class_name}")])
    ok = Measurement("rim_highlight", class_name, team, "front", 0.5, "fraction", Threshold(0.25, 0.05), "pass")
    checks = [check_dict(fail), check_dict(ok)]
    report = {"schema": SCHEMA, "roster": f"roster of {class_name}", "status": "fail", "checks": checks,
              "timings": {}, "settings": {}}
    return AuditResult(report=report, measurements=[fail, ok], renders={(class_name, team, "front"): np.dstack([img, np.full((8, 8), 255, np.uint8)])})


@pytest.fixture(scope="module")
def sample():
    return sample_result()


def roster_evidence(result: AuditResult, check: str, kind: type) -> list:
    """The evidence of one kind on a check's roster-level findings."""
    found = [m for m in result.measurements if m.check == check and m.subject == "roster"]
    assert found, f"no roster-level finding of {check}"
    return [e for m in found for e in m.evidence if isinstance(e, kind)]


def roster_block(context: dict, check: str, kind: str, title_start: str = "") -> dict:
    """The first model of one kind among a section's roster evidence (optionally by title)."""
    (sec,) = [s for s in context["sections"] if s["id"] == check]
    return next(b for b in sec["roster_blocks"] if b["kind"] == kind and b.get("title", "").startswith(title_start))


@pytest.fixture(scope="module")
def sample_html(sample):
    return render_html(sample)


@pytest.fixture(scope="module")
def sample_context(sample):
    return build_context(sample)


IMG_SRC = re.compile(r'<img\b[^>]*\bsrc="([^"]*)"')
ATTR_URL = re.compile(r'\b(?:src|href|action|poster|data)\s*=\s*["\']?([^"\'\s>]*)', re.I)


def decode_any(uri: str) -> np.ndarray:
    """A data: URI image (PNG or WebP) as an array."""
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))))


def decode_png(uri: str) -> np.ndarray:
    assert uri.startswith("data:image/png;base64,"), uri[:40]
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))))


# --------------------------------------------------------------------------------------------------
# the page as a whole
# --------------------------------------------------------------------------------------------------

def test_every_check_id_appears_in_the_verdict_and_as_a_section(sample, sample_html):
    assert {c["id"] for c in sample.report["checks"]} == set(CHECK_IDS)
    verdict = sample_html[:sample_html.index('id="renders"')]
    for cid in CHECK_IDS:
        assert f"<code>{cid}</code>" in verdict
        assert re.search(rf'<details class="card check" id="check-{cid}"( open)?>', sample_html)
        assert f'href="#check-{cid}"' in verdict


def test_verdict_comes_before_the_evidence(sample_html):
    badge = sample_html.index('class="badge st-fail big">fail</span>')
    assert badge < sample_html.index('id="verdict"') < sample_html.index('id="renders"') \
        < sample_html.index('id="check-team_separation"')


def test_nothing_external_no_script_and_the_csp(sample_html):
    # the page's policy, written out here: nothing but inline styles and data: images
    assert ('<meta http-equiv="Content-Security-Policy" content="default-src \'none\'; img-src data:; '
            'style-src \'unsafe-inline\'">') in sample_html
    low = sample_html.lower()
    for bad in ("http://", "https://", "<script", "<link", "@import", "url(", "<iframe", "<object", "javascript:"):
        assert bad not in low, bad
    urls = ATTR_URL.findall(sample_html)
    assert urls, "expected some src/href attributes"
    for u in urls:
        assert u.startswith(("data:image/png;base64,", "data:image/webp;base64,", "#")), u[:60]


def test_images_are_png_or_webp_data_uris_that_decode(sample, sample_html):
    srcs = IMG_SRC.findall(sample_html)
    # at least: every render, every gameplay thumbnail (6), every mask of the silhouette sheet (3 classes x 2 sizes)
    (sheet,) = roster_evidence(sample, "silhouette_distinctiveness", MaskSheet)
    assert len(sheet.masks) == 6
    assert len(srcs) >= len(sample.renders) + 6 + len(sheet.masks)
    for s in set(srcs):
        a = decode_any(s)
        assert a.ndim in (2, 3) and a.shape[0] > 0 and a.shape[1] > 0


def test_renders_and_thumbnails_are_embedded_pixel_exact(sample, sample_html):
    srcs = {s for s in IMG_SRC.findall(sample_html) if s.startswith("data:image/png;")}   # the exact-pixel ones
    decoded = [decode_png(s) for s in srcs]
    for k, key in [(1, ("heavy", "red", "front")), (2, ("sniper", "blu", "front"))]:
        want = srgb8(character_frame(k, key[1], 24))               # 24 px: embedded as is, never resampled
        assert any(d.shape == want.shape and np.array_equal(d, want) for d in decoded), key
        want = sample.renders[key]                                 # 48 px, below RENDER_PX: as is
        assert any(d.shape == want.shape and np.array_equal(d, want) for d in decoded), key


def test_deterministic_for_the_same_result_and_for_a_rebuilt_one(sample, sample_html):
    assert render_html(sample) == sample_html
    small = dict(classes=("scout", "heavy"), height=32)
    assert render_html(sample_result(**small)) == render_html(sample_result(**small))


def _entry(cid, subject, status, team="red", score=None):
    return {"id": cid, "subject": subject, "team": team, "view": "front", "value": 1.0, "unit": "u",
            "threshold": {"good": 2.0, "poor": 0.0, "direction": "higher_is_better"}, "status": status,
            "score": score, "reason": "" if status == "pass" else f"{subject} {status}"}


def test_class_rows_show_each_classes_statuses_and_failures_come_first():
    checks = [_entry("team_separation", "scout", "pass"), _entry("team_separation", "scout", "fail"),
              _entry("team_separation", "heavy", "warn"), _entry("silhouette_distinctiveness", "scout|heavy", "fail"),
              _entry("silhouette_distinctiveness", "roster", "pass"), _entry("rim_highlight", "heavy", "incomplete")]
    r = AuditResult(report={"schema": SCHEMA, "roster": "r", "status": "fail", "checks": checks}, measurements=[])
    ctx = build_context(r)
    assert ctx["check_ids"] == ["team_separation", "silhouette_distinctiveness", "rim_highlight"]
    rows = {row["name"]: row for row in ctx["class_rows"]}
    assert list(rows) == ["scout", "heavy"]                     # report order; "roster" is not a class
    cells = {n: [(c["status"], c["counts"]) for c in row["cells"]] for n, row in rows.items()}
    assert cells["scout"] == [("fail", "1 pass, 1 fail"), ("fail", "1 fail"), (None, "")]
    assert cells["heavy"] == [("warn", "1 warn"), ("fail", "1 fail"), ("incomplete", "1 incomplete")]
    assert rows["scout"]["status"] == rows["heavy"]["status"] == "fail"
    team = ctx["sections"][0]
    assert [f["status"] for f in team["findings"]] == ["fail", "warn", "pass"]
    assert [f["status"] for f in team["acting"]] == ["fail", "warn"]
    assert [f["subject"] for f in team["passing"]] == ["scout"]


# --------------------------------------------------------------------------------------------------
# escaping: everything from the roster is text
# --------------------------------------------------------------------------------------------------

def test_markup_in_a_class_name_is_shown_as_text():
    page = render_html(fake_result(class_name=EVIL))
    assert "<script" not in page.lower()
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert page.count("&lt;script&gt;") >= 4          # roster name, verdict class row, finding, reason, alt text


def test_markup_in_team_reason_unit_and_path_is_escaped():
    r = fake_result(class_name="scout", team='"><img src=x onerror=alert(1)>')
    r.report["checks"][0]["unit"] = "<b>ΔE</b>"
    r.report["roster"] = {"name": "<i>r</i>", "path": "rosters/<evil>.toml"}
    page = render_html(r)
    assert "<img src=x" not in page and "onerror=alert(1)>" not in page
    assert "&#34;&gt;&lt;img src=x onerror=alert(1)&gt;" in page
    assert "&lt;b&gt;ΔE&lt;/b&gt;" in page and "<b>ΔE" not in page
    assert "rosters/&lt;evil&gt;.toml" in page                   # the path as given, relative
    assert "<i>r</i>" not in page


class _Tags(__import__("html.parser").parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, tuple(sorted(k for k, _ in attrs))))


def _tag_structure(page: str) -> list:
    p = _Tags()
    p.feed(page)
    return p.tags


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


PLAIN_TAGS = []


@settings(max_examples=20, deadline=None)
@given(name=st.text(alphabet=st.sampled_from(list("<>&\"'=/ ab;sc-ript!")), min_size=1, max_size=24))
def test_any_class_name_leaves_the_tag_structure_unchanged(name):
    """Property: whatever characters a class name holds, the page parses to the same tags and
    attributes as with a plain name, and the name's escaped form is on the page."""
    if not PLAIN_TAGS:
        PLAIN_TAGS.append(_tag_structure(render_html(fake_result(class_name="plain"))))
    page = render_html(fake_result(class_name=name))
    assert _tag_structure(page) == PLAIN_TAGS[0]
    shown = str(markupsafe.escape(name))
    assert html.unescape(shown) == name and not set(shown) & set("<>\"'")
    assert f"<strong>{shown}</strong>" in page


# --------------------------------------------------------------------------------------------------
# scores, expectations and the per-check evidence
# --------------------------------------------------------------------------------------------------

def test_ring_shows_the_share_of_passing_findings_in_the_colour_of_the_status():
    r = fake_result()
    th = Threshold(good=10.0, poor=2.0)
    extra = [Measurement("team_separation", c, "red|blu", "front", v, "ΔE Oklab", th, st, reason="close")
             for c, v, st in (("heavy", 8.0, "warn"), ("spy", 12.0, "pass"), ("pyro", 11.0, "pass"))]
    r.measurements.extend(extra)
    r.report["checks"].extend(check_dict(m) for m in extra)
    rows = {row["id"]: row for row in build_context(r)["check_rows"]}
    # team: 2 of its 4 findings pass (fail, warn, pass, pass) -> 50, drawn in the fail colour
    assert rows["team_separation"]["ring"] == {"score": 50, "arc": 50.0, "status": "fail"}
    assert rows["team_separation"]["title"] == "team_separation"                   # no Analyzer given
    assert dict(rows["team_separation"]["counts"]) == {"fail": 1, "warn": 1, "pass": 2}
    assert rows["rim_highlight"]["ring"] == {"score": 100, "arc": 100.0, "status": "pass"}
    page = render_html(r)
    assert '<svg class="gauge ring-fail"' in page and 'stroke-dasharray="50.0 100"' in page


def test_failing_finding_says_what_shows_what_to_do_and_the_numbers():
    page = render_html(fake_result(class_name="scout"))
    sec = page[page.index('id="check-team_separation"'):]
    sentence = sec.index('<p class="sentence">scout, front view, RED vs BLU: scout is too close.</p>')
    picture, numbers = sec.index("swatches of scout"), sec.index('<summary>numbers</summary>')
    assert sentence < picture < numbers
    assert '<dt>Measured</dt><dd>1 <span class="unit">(ΔE Oklab)</span></dd>' in sec
    assert "<dt>Expected</dt><dd>pass at ≥ 10, fail below 2</dd>" in sec
    assert "<dt>Reason</dt><dd>scout is too close</dd>" in sec


def test_failing_title_when_a_check_fails_and_title_when_it_passes(sample, sample_context):
    ctx = sample_context
    a = sample.analyzers
    for row in ctx["check_rows"]:
        statuses = {c["status"] for c in sample.report["checks"] if c["id"] == row["id"]}
        want = a[row["id"]].failure_title if statuses & {"fail", "error"} else a[row["id"]].title
        assert row["title"] == want


def test_confusion_matrix_cells_are_shaded_by_count():
    """The silhouette analyzer's confusion matrix, drawn by the report's generic matrix renderer."""
    th = Threshold(good=1.0, poor=0.8)
    dmat = np.array([[np.nan, 0.0412], [0.0412, np.nan]])
    matrices = silhouette._matrices(["a", "b"], np.array([[1, 1], [0, 2]]), dmat, 32, Threshold(0.15, 0.06))
    pair = PictureRow("Most confusable pair: a and b", (Picture(np.zeros((10, 20, 3), np.uint8), "a (left) vs b (right)"),),
                      note="Silhouette distance 0.0412 in the side view at 32 px.")
    m = Measurement("check_x", "roster", None, None, 0.75, "accuracy", th, "fail", reason="a taken for b",
                    evidence=[pair, *matrices])
    r = AuditResult(report={"schema": SCHEMA, "roster": "x", "status": "fail", "checks": [check_dict(m)]},
                    measurements=[m])
    page = render_html(r)
    # off-diagonal count 1 of a maximum of 2 → alpha 0.85 * 1/2 = 0.425; count 0 → 0
    assert 'style="background: rgba(214, 39, 40, 0.425)">1</td>' in page
    assert 'style="background: rgba(214, 39, 40, 0.0)">0</td>' in page
    assert '<td class="diag">2</td>' in page and '<td class="diag">1</td>' in page   # the diagonal unshaded
    assert "<h3>Confusion matrix (32 px, same view)</h3>" in page
    # the distance matrix is folded; 0.0412 is below the margin's fail point 0.06: full red
    assert "<details><summary>Silhouette distance matrix (32 px" in page
    assert 'style="background: rgba(214, 39, 40, 0.85)">0.0412</td>' in page and '<td class="diag">–</td>' in page
    assert "<h3>Most confusable pair: a and b</h3>" in page and "distance 0.0412 in the side view at 32 px" in page
    assert "a (left) vs b (right)" in page


def test_team_matrix_is_shaded_by_the_delta_e_threshold(sample, sample_context):
    tab = roster_block(sample_context, "team_separation", "matrix")
    th = sample.analyzers["team_separation"].thresholds["delta_e"]
    roster = next(m for m in sample.measurements if m.check == "team_separation" and m.subject == "roster")
    v = roster.details["matrix"][0][1]
    alpha = round(0.85 * min(1.0, max(0.0, (th.good - v) / (th.good - th.poor))), 3)
    assert tab["rows"][0]["cells"][1]["style"] == f"background: rgba(214, 39, 40, {alpha})"


def test_a_check_with_no_measurement_or_no_value_still_renders():
    checks = [{"id": "chest_contrast", "subject": "pyro", "team": "red", "view": "side", "value": None,
               "unit": "ratio", "threshold": None, "status": "error", "reason": "mesh pyro.glb: could not be read"},
              {"id": "other_check", "subject": "roster", "team": None, "view": None, "value": 3.0,
               "unit": "", "threshold": {"good": 1.0, "poor": 5.0, "direction": "lower_is_better"},
               "status": "warn", "score": 70.0, "reason": "odd", "baseline": "new"}]
    page = render_html(AuditResult(report={"schema": SCHEMA, "roster": "r", "status": "error", "checks": checks},
                                   measurements=[]))
    assert "mesh pyro.glb: could not be read" in page and "<code>other_check</code>" in page
    assert "no threshold (informative only)" in page
    assert "pass at ≤ 1, fail above 5" in page
    assert '<span class="baseline">new</span>' in page
    assert 'class="badge st-error big">error</span>' in page


def test_timings_are_shown_and_are_the_only_clock(sample_html):
    assert "Timings (s): render 1.25; analyse 0.5" in sample_html


# --------------------------------------------------------------------------------------------------
# helpers: formatting and pictures
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("v,text", [(None, "–"), (float("nan"), "–"), (0.012345, "0.0123"), (1.0, "1"),
                                    (9.876, "9.88"), (42.37, "42.4"), (-13.66, "-13.7"), (25.0, "25"), (123.6, "124")])
def test_format_number(v, text):
    assert format_number(v) == text


def test_expected_text_and_score_band():
    assert expected_text(Threshold(good=25.0, poor=12.0)) == "pass at ≥ 25, fail below 12"
    assert expected_text({"good": 0.1, "poor": 0.3, "direction": "lower_is_better"}) == "pass at ≤ 0.1, fail above 0.3"
    assert expected_text(None) == "no threshold (informative only)"
    assert [score_band(s) for s in (None, 0, 49.9, 50, 89.9, 90, 100)] == \
        ["none", "fail", "fail", "warn", "warn", "pass", "pass"]


def test_image_uri_round_trips_uint8_and_encodes_bool_masks():
    rgba = np.zeros((5, 7, 4), np.uint8)
    rgba[1:3, 2:6] = (10, 200, 30, 255)
    assert np.array_equal(decode_png(image_uri(rgba)), rgba)
    mask = np.zeros((4, 4), bool)
    mask[1, 2] = True
    out = decode_png(image_uri(mask))
    assert out[1, 2] == 255 and out.sum() == 255
    small = decode_png(image_uri(np.zeros((300, 150, 3), np.uint8), max_px=100))
    assert small.shape == (100, 50, 3)


def test_scalar_maps_signed_diverge_about_zero_and_positive_start_black():
    import matplotlib
    signed = scalar_map_rgb(np.array([[-2.0, 0.0, 2.0, np.nan]]))
    berlin = matplotlib.colormaps["berlin"]
    for i, t in enumerate((0.0, 0.5, 1.0)):                     # −max → 0, 0 → middle, +max → 1
        assert np.array_equal(signed[0, i], np.round(np.asarray(berlin(t)[:3]) * 255).astype(np.uint8))
    assert signed[0, 1].max() < 40                              # 0 is dark: a mostly-zero map stays visible
    assert tuple(signed[0, 3]) == (128, 128, 128)
    pos = scalar_map_rgb(np.array([[0.0, 4.0]]))
    magma = matplotlib.colormaps["magma"]
    assert np.array_equal(pos[0, 0], np.round(np.asarray(magma(0.0)[:3]) * 255).astype(np.uint8))
    assert np.array_equal(pos[0, 1], np.round(np.asarray(magma(1.0)[:3]) * 255).astype(np.uint8))
    assert np.array_equal(to_uint8_image(np.array([[0.0, 4.0]])), pos)


def test_plots_are_fixed_size_deterministic_and_skip_empty_data():
    p = {"x": [0.0, 0.5, 1.0], "y": [30.0, None, 42.0], "xlabel": "height", "ylabel": "J'"}
    a, b = plot_uri(p), plot_uri(dict(p))
    assert a == b and a.startswith("data:image/webp;base64,")    # lossless WebP
    assert decode_any(a).shape[:2] == (416, 640)                 # 4.0 x 2.6 in at 80 dpi, 2 px per CSS px
    assert {k: v for k, v in plot_model(p).items() if k != "uri"} == {"w": 320, "h": 208}
    assert plot_uri({"x": ["a", "b"], "y": [None, float("nan")]}) is None
    assert plot_uri({"x": [], "y": []}) is None
    bars = plot_uri({"x": ["normal", "deutan"], "y": [10.0, 3.0], "kind": "bar", "y2": [1.0, 2.0]})
    assert decode_any(bars).shape[:2] == (416, 640)
    lines = series_plot_uri([("red front", [0, 1], [1.0, 2.0], {"color": "#d62728"}),
                             ("blu front", ["a", "b"], [None, None])], "x", "y")
    assert lines is not None and series_plot_uri([("x", [0], [None])], "x", "y") is None
    assert b"Software" not in base64.b64decode(a.split(",", 1)[1])   # no tool/date metadata in the PNG


def test_baseline_marks_and_roster_file_are_shown():
    checks = [dict(_entry("team_separation", "scout", "fail"), baseline="new"),
              dict(_entry("team_separation", "heavy", "pass"), baseline="fixed"),
              dict(_entry("rim_highlight", "heavy", "pass"), baseline="unchanged"),
              dict(_entry("rim_highlight", "scout", "pass"), baseline="unchanged")]
    report = {"schema": SCHEMA, "roster": "tf2", "roster_file": "examples/tf2/roster.toml", "status": "fail",
              "checks": checks, "baseline_removed": ["a::-::-::rim_highlight"]}
    ctx = build_context(AuditResult(report=report, measurements=[]))
    assert ctx["baseline_counts"] == [("new", 1), ("fixed", 1), ("unchanged", 2)]
    assert ctx["baseline_removed"] == 1 and ctx["roster_path"] == "examples/tf2/roster.toml"
    page = render_html(AuditResult(report=report, measurements=[]))
    assert "<span>1 new</span><span>1 fixed</span><span>2 unchanged</span><span>1 gone</span>" in page
    assert "Roster <code>examples/tf2/roster.toml</code>" in page


def test_previews_compare_teams_side_by_side_per_class(sample, sample_context):
    comp = roster_block(sample_context, "team_separation", "image_grid", "Colour-blind and value previews")
    assert comp["title"] == "Colour-blind and value previews (front view)"
    assert comp["cols"] == [[name, "red · blu"] for name in
                            ("as rendered", "cvd:protan", "cvd:deutan", "cvd:tritan", "grayscale")]
    assert [r["name"] for r in comp["rows"]] == ["scout", "heavy", "sniper"]
    assert all(len(cell) == 2 for r in comp["rows"] for cell in r["cells"])
    # heavy as rendered is its render; in grayscale it is grey with the same coverage (48 px tall: below
    # COMPARE_PX, not resampled)
    heavy = comp["rows"][1]["cells"]
    assert np.array_equal(decode_png(heavy[0][1]["uri"]), sample.renders[("heavy", "blu", "front")])
    grey = decode_png(heavy[4][1]["uri"])
    assert (grey[..., 0] == grey[..., 1]).all() and (grey[..., 1] == grey[..., 2]).all()
    assert np.array_equal(grey[..., 3], sample.renders[("heavy", "blu", "front")][..., 3])
    assert heavy[4][1]["alt"] == "heavy blu front, grayscale"
    # every way of seeing also has its folded grid of every class, team and view
    grids = [g for g in roster_evidence(sample, "team_separation", ImageGrid) if g.folded]
    assert [g.title for g in grids] == [f"Preview {n}: every class, team and view"
                                        for n in ("cvd:protan", "cvd:deutan", "cvd:tritan", "grayscale")]


def test_findings_that_need_action_carry_their_renders_and_plots_follow_roster_order(sample, sample_context):
    ctx = sample_context
    rim = ctx["sections"][CHECK_IDS.index("rim_highlight")]
    # overview plots: the subjects that warn (a failing one has a plot per finding in its card instead)
    statuses = {s: {f["status"] for f in rim["findings"] if f["subject"] == s} for s in ("scout", "heavy", "sniper")}
    warn_only = [s for s, st in statuses.items() if st & {"warn", "incomplete"} and "fail" not in st]
    assert [p["subject"] for p in rim["class_plots"]] == warn_only
    # a failing finding with plot series has one small plot of its own; nothing else has one
    series = {m.key: any(isinstance(e, PlotSeries) for e in m.evidence) for m in sample.measurements}
    plotted = [(f["key"], len(f["plots"])) for sec in ctx["sections"] for f in sec["acting"]]
    assert plotted and any(n for _, n in plotted)
    assert plotted == [(f["key"], int(f["status"] == "fail" and f["subject"] != "roster" and series[f["key"]]))
                       for sec in ctx["sections"] for f in sec["acting"]]
    f = rim["acting"][0]
    assert len(f["renders"]) == 1
    want = sample.renders[(f["subject"], f["team"], f["view"])]
    assert np.array_equal(decode_png(f["renders"][0]["uri"]), want)
    team = ctx["sections"][0]
    pair = next(f for f in team["acting"] if f["team"] == "red|blu")     # both teams' renders
    assert [r["alt"] for r in pair["renders"]] == [f"{pair['subject']} red front", f"{pair['subject']} blu front"]
    assert all(f["renders"] == [] for s in ctx["sections"] for f in s["passing"])


def test_repeated_keys_find_their_own_measurements():
    """report_json marks a repeated key "#2": each entry still gets its own evidence."""
    th = Threshold(good=10.0, poor=2.0)
    a = Measurement("rim_highlight", "pyro", "red", "front", 1.0, "f", th, "fail", reason="reason-one",
                    evidence=[Picture(np.zeros((4, 4), bool), "evidence A")])
    b = Measurement("rim_highlight", "pyro", "red", "front", 1.5, "f", th, "fail", reason="reason-two",
                    evidence=[Picture(np.ones((4, 4), bool), "evidence B")])
    ca, cb = check_dict(a), check_dict(b)
    ca["key"], cb["key"] = a.key, a.key + "#2"
    page = render_html(AuditResult(report={"schema": SCHEMA, "roster": "r", "status": "fail", "checks": [ca, cb]},
                                   measurements=[a, b]))
    first, second = page.index("reason-one"), page.index("reason-two")
    assert first < page.index("evidence A") < second < page.index("evidence B")


def test_headline_counts_checks_by_their_worst_status():
    from readkit.report.html_report import headline
    rows = [{"status": s} for s in ("fail", "pass", "fail", "warn", "pass", "pass")]
    assert headline(rows) == "6 checks: 2 fail, 1 warns, 3 pass."
    assert headline([{"status": "pass"}]) == "1 check: 1 passes."
    assert headline([{"status": "error"}, {"status": None}]) == \
        "2 checks: 1 could not be fully audited, 1 has no findings."
    assert headline([]) == "No check was run."
