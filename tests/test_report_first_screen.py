"""What the first screen and report.json's summary are made of, on hand-made findings with known
answers: the summary and ring rule (readkit.report.summary), the root-cause grouping of "Fix these
first" (readkit.report.fix_first), plain sentences (readkit.report.plain), the lineup
(readkit.report.lineup), the history and trend (readkit.report.history), and the command line
around them (--json prints the summary, --history, --version)."""
from __future__ import annotations

import datetime
import json

import numpy as np
import pytest

from readkit.analyzers import all_analyzers
from readkit.audit.result import AuditResult
from readkit.report import fix_first, history, lineup, plain
from readkit.report.html_report import build_context, check_title, render_html, ring, trend_points
from readkit.report.json_report import SCHEMA, validate_report
from readkit.report.summary import build_summary, summarize, summary_document

TH = {"good": 10.0, "poor": 2.0, "direction": "higher_is_better"}


def entry(cid, subject, status, team=None, view=None, value=None, reason="", metric=None, score=None):
    key = f"{subject}::{team or '-'}::{view or '-'}::{cid}"
    if value is not None and score is None:
        score = max(0.0, min(100.0, 50 + 40 * (value - TH["poor"]) / (TH["good"] - TH["poor"])))
    return {"key": key, "id": cid, "subject": subject, "team": team, "view": view, "value": value, "unit": "u",
            "threshold": TH if value is not None else None, "metric": metric, "status": status, "score": score,
            "accuracy": None, "accuracy_method": "", "reason": reason, "details": {}}


# --------------------------------------------------------------------------------------------------
# summary and ring
# --------------------------------------------------------------------------------------------------

def test_summary_counts_statuses_and_scores_the_share_passing():
    checks = [entry("a", "x", "pass", value=12.0), entry("a", "y", "fail", value=1.0), entry("a", "z", "warn", value=6.0),
              entry("b", "x", "pass", value=10.0), entry("b", "y", "error")]
    s = summarize([c for c in checks if c["id"] == "a"])
    # 1 of 3 passes: 33.3 %; finding scores 100 (clipped 105), 45, 70 -> mean 71.7
    assert s == {"status": "fail", "score": 33.3, "mean_finding_score": 71.7, "findings": 3,
                 "counts": {"pass": 1, "warn": 1, "fail": 1, "incomplete": 0, "error": 0}}
    doc = build_summary(checks, "error", ids=("b", "a"))
    assert list(doc["checks"]) == ["b", "a"]
    assert doc["checks"]["b"]["status"] == "error" and doc["checks"]["b"]["score"] == 50.0
    assert doc["overall"]["status"] == "error" and doc["overall"]["score"] == 40.0 and doc["overall"]["findings"] == 5
    assert summarize([]) == {"status": None, "score": None, "mean_finding_score": None, "findings": 0,
                             "counts": {"pass": 0, "warn": 0, "fail": 0, "incomplete": 0, "error": 0}}


def test_ring_takes_the_status_colour_never_a_score_band():
    # 17 of 18 pass: 94 % — the ring says 94, drawn in the fail colour
    s = summarize([entry("a", f"c{i}", "pass", value=20.0) for i in range(17)] + [entry("a", "bad", "fail", value=0.0)])
    assert s["score"] == pytest.approx(94.4) and ring(s) == {"score": 94, "arc": 94.4, "status": "fail"}
    assert ring(summarize([])) == {"score": None, "arc": 0.0, "status": "none"}


def test_summary_is_in_report_json_and_valid_against_the_schema():
    from readkit.analyzers.base import Measurement, Threshold
    from readkit.report.json_report import build_report

    th = Threshold(10.0, 2.0)
    ms = [Measurement("team_separation", "scout", "red|blu", "front", 1.0, "ΔE", th, "fail", reason="close"),
          Measurement("team_separation", "heavy", "red|blu", "front", 12.0, "ΔE", th, "pass")]
    rep = build_report("r", "roster.toml", ms, {"render": 1.0}, {"checks": ["team_separation", "rim_highlight"]})
    validate_report(rep)
    assert rep["summary"]["checks"]["team_separation"]["score"] == 50.0
    assert rep["summary"]["checks"]["rim_highlight"]["findings"] == 0       # run, but no findings
    assert summary_document(rep) == {"schema": SCHEMA, "roster": "r", "status": "fail", "summary": rep["summary"]}


# --------------------------------------------------------------------------------------------------
# fix these first: root causes
# --------------------------------------------------------------------------------------------------

CLASSES = ["scout", "pyro", "heavy", "sniper", "spy"]


def test_one_flaw_across_views_teams_and_the_roster_is_one_group():
    checks = [entry("team", "pyro", "fail", "red|blu", v, value=3.0 + i, reason=f"pyro ({v}) too close")
              for i, v in enumerate(("front", "side", "back"))]
    checks += [entry("team", "pyro", "fail", "red|blu:warm_cool", "front", value=1.0, metric="warm_cool"),
               entry("team", "roster", "fail", "red|blu", value=4.0, reason="red scout and blu pyro are only 4 apart"),
               entry("team", "scout", "pass", "red|blu", "front", value=20.0)]
    (g,) = fix_first.root_causes(checks, CLASSES)
    assert g.classes == ("pyro",) and len(g.findings) == 5          # the roster's finding joined pyro's
    assert fix_first.extent(g.parts[0], checks) == "3 of 3 views"


def test_a_pair_named_in_reasons_is_one_group_and_checks_on_the_same_class_merge():
    checks = [entry("silh", "sniper", "fail", value=0.0, reason="sniper's silhouette is 0.000 from spy's"),
              entry("silh", "spy", "fail", value=0.0, reason="spy's silhouette is 0.000 from sniper's"),
              entry("silh", "roster", "fail", value=1.0, reason="confused: sniper→spy, spy→sniper"),
              entry("value", "heavy", "fail", "red", "front", value=-50.0),
              entry("chest", "heavy", "fail", "red", "front", value=1.0),
              entry("chest", "scout", "fail", "red", "front", value=1.5)]
    groups = fix_first.root_causes(checks, CLASSES)
    assert [(g.classes, [p.check_id for p in g.parts]) for g in groups] == [
        (("heavy",), ["value", "chest"]),         # unclipped score 50 + 40 * (-52) / 8 = -210: worst
        (("sniper", "spy"), ["silh"]),            # 50 + 40 * (-2) / 8 = 40 (both), the roster's 45 joins
        (("scout",), ["chest"])]                  # 50 + 40 * (-0.5) / 8 = 47.5
    assert len(groups[1].findings) == 3


def test_a_roster_finding_naming_no_failing_class_is_its_own_group_and_errors_are_apart():
    checks = [entry("silh", "roster", "fail", value=1.0, reason="identification 0.5"),
              entry("rim", "medic", "error", reason="medic.glb: cannot read"),
              entry("team", "medic", "error", reason="medic.glb: cannot read")]
    (g,) = fix_first.root_causes(checks, CLASSES)
    assert g.classes == () and g.label == "the roster"
    assert fix_first.error_groups(checks) == [{"subject": "medic", "label": "medic", "reasons": ["medic.glb: cannot read"],
                                               "checks": ["rim", "team"]}]


def test_two_problems_sharing_a_class_and_two_roster_wide_checks_are_four_groups():
    """A root cause is class × problem: scout's pose ≈ sniper and spy's mesh ≈ sniper are two groups
    (the same class set joins, a chain through sniper does not); roster-wide failures of two checks
    name no shared asset and stay apart."""
    checks = [entry("silh", "scout", "fail", value=0.0, reason="scout (taunt)'s silhouette is 0.000 from sniper's"),
              entry("silh", "sniper", "fail", value=0.0, reason="sniper's silhouette is 0.000 from spy's"),
              entry("silh", "spy", "fail", value=0.0, reason="spy's silhouette is 0.000 from sniper's"),
              entry("bases", "roster", "fail", value=1.0, reason="blu's base is warm"),
              entry("palette", "roster", "fail", value=2.0, reason="stray hues")]
    groups = fix_first.root_causes(checks, CLASSES)
    assert sorted((g.classes, tuple(p.check_id for p in g.parts), len(g.findings)) for g in groups) == [
        ((), ("bases",), 1), ((), ("palette",), 1),
        (("scout", "sniper"), ("silh",), 1), (("sniper", "spy"), ("silh",), 2)]


def test_class_names_match_whole_words_only():
    assert fix_first.mentioned("the spy's hat; a spyglass; not-spy", ["spy", "sniper"]) == ["spy"]
    assert fix_first.mentioned("scout-like sniper", ["scout", "sniper"]) == ["sniper"]


# --------------------------------------------------------------------------------------------------
# plain words and titles
# --------------------------------------------------------------------------------------------------

def test_reason_splits_into_statement_and_advice_outside_parentheses():
    reason = ("chest+weapon contrast is 0.88x the strongest other band (head; part labels); expected at least "
              "1.15x — look at the head band, which draws the eye first")
    assert plain.split_reason(reason) == ("chest+weapon contrast is 0.88x the strongest other band (head; part labels)",
                                          "look at the head band, which draws the eye first")
    c = entry("chest", "demoman", "fail", "blu", "three_quarter", value=0.88, reason=reason)
    assert plain.sentence(c) == "demoman, three quarter view, BLU: chest+weapon contrast is 0.88x the strongest other band."
    assert plain.advice(c) == "Look at the head band, which draws the eye first."
    assert plain.where(entry("team", "a|b", "fail", "red|blu:cvd", "front")) == "a and b, front view, RED vs BLU"


def test_an_analyzer_sentence_wins_and_a_broken_one_falls_back():
    class A:
        metrics = {}
        plain = staticmethod(lambda c: f"From the {c['view']}, {c['subject']} is fine")
    class Broken:
        metrics = {}
        plain = staticmethod(lambda c: c["no such field"])
    c = entry("x", "spy", "fail", None, "front", value=1.0, reason="spy is close (expected ≥ 10)")
    assert plain.sentence(c, A()) == "From the front, spy is fine."
    assert plain.sentence(c, Broken()) == "spy, front view: spy is close."


def test_failure_title_only_for_the_checks_own_failures_and_its_first_metric():
    a = all_analyzers()["team_separation"]
    first, other = list(a.metrics)[:2]
    assert check_title(a, a.id, [entry(a.id, "pyro", "error")]) == a.title          # an error is not a failure
    assert check_title(a, a.id, [entry(a.id, "pyro", "warn", metric=first)]) == a.title
    assert check_title(a, a.id, [entry(a.id, "pyro", "fail", metric=first)]) == a.failure_title
    t = check_title(a, a.id, [entry(a.id, "pyro", "fail", metric=other)])
    assert t.startswith(a.title) and a.metrics[other].description in t and t != a.failure_title


def test_fix_first_on_the_page_lists_groups_then_errors_then_the_table():
    checks = [entry("team_separation", "pyro", "fail", "red|blu", "front", value=3.0, reason="pyro too close; shift hues"),
              entry("rim_highlight", "medic", "error", reason="medic.glb: cannot read")]
    report = {"schema": SCHEMA, "roster": "r", "status": "error", "checks": checks, "settings": {
        "classes": ["pyro", "medic"], "notes": {"classes": {"pyro": {"team_separation": "planted flaw: red clothes"}}}}}
    result = AuditResult(report=report, measurements=[], analyzers=all_analyzers())
    ctx = build_context(result)
    (g,) = ctx["fix_groups"]
    assert (g["label"], g["classes"], g["checks"], g["advice"]) == ("pyro", "pyro", "team_separation", "Shift hues.")
    assert g["notes"] == ["planted flaw: red clothes"]
    page = render_html(result)
    assert page.index('id="fix-first"') < page.index("could not audit medic") < page.index('id="verdict"')
    rows = {r["id"]: r for r in ctx["check_rows"]}
    assert rows["rim_highlight"]["title"] == all_analyzers()["rim_highlight"].title      # the error is not a failure


# --------------------------------------------------------------------------------------------------
# the lineup
# --------------------------------------------------------------------------------------------------

def test_lineup_shrinks_by_area_average_and_composites_over_the_background():
    fig = np.zeros((8, 4, 4), np.uint8)
    fig[:, :, :3] = (200, 100, 0)
    fig[:, :, 3] = 255
    fig[:, 2:, 3] = 0                            # right half transparent: coverage box 8 x 2
    renders = {("a", "red", "front"): fig, ("b", "red", "front"): fig}
    img = lineup.lineup_image(renders, ["a", "b"], "red", "front", 4)
    # each figure: 8 x 2 -> 4 x 1 at full coverage; strip 4 + 2*4 tall, 1 + 1 + 3*4 wide
    assert img.shape == (4 + 2 * lineup.GAP_PX, 2 + 3 * lineup.GAP_PX, 3)
    assert (img[lineup.GAP_PX:-lineup.GAP_PX, lineup.GAP_PX] == (200, 100, 0)).all()
    assert (img[0, 0] == lineup.NEUTRAL).all()
    half = fig.copy()
    half[:, :2, 3] = 128                         # half coverage: halfway to the background colour
    bg = np.full((5, 5, 3), (0, 0, 255), np.uint8)
    mixed = lineup.lineup_image({("a", "red", "front"): half}, ["a"], "red", "front", 4, background=bg)
    np.testing.assert_allclose(mixed[lineup.GAP_PX + 1, lineup.GAP_PX], (100, 50, 127), atol=1.5)
    assert lineup.lineup_image(renders, ["c"], "red", "front", 4) is None
    # the report's lineups: the neutral one, then one per named environment (a screenshot: lossy WebP)
    models = lineup.lineups(renders, ["a", "b"], 4, {"blu base": bg})
    assert [(m["team"], m["on"]) for m in models] == [("red", ""), ("red", "blu base")]
    assert models[0]["uri"].startswith("data:image/webp") and models[1]["uri"].startswith("data:image/webp")
    import base64, io
    from PIL import Image
    exact = np.asarray(Image.open(io.BytesIO(base64.b64decode(models[0]["uri"].split(",", 1)[1]))).convert("RGB"))
    np.testing.assert_array_equal(exact, lineup.lineup_image(renders, ["a", "b"], "red", "front", 4))   # lossless
    assert "in blu base" in models[1]["alt"]


def test_the_report_stands_the_lineup_in_the_roster_environments(tmp_path):
    from readkit.audit.result import AuditResult
    from readkit.report.html_report import render_html

    fig = np.zeros((8, 4, 4), np.uint8)
    fig[..., :3], fig[..., 3] = (200, 100, 0), 255
    report = {"schema": SCHEMA, "roster": "r", "status": "pass", "checks": [], "settings": {"thumbnail_px": 8},
              "summary": build_summary([], "pass")}
    page = render_html(AuditResult(report=report, measurements=[], renders={("a", "red", "front"): fig},
                                   backgrounds={"the barn": np.full((6, 6, 3), 90, np.uint8)}))
    assert "red in the barn" in page and "red lineup in the barn" in page


# --------------------------------------------------------------------------------------------------
# history
# --------------------------------------------------------------------------------------------------

def test_history_keeps_one_summary_per_run_in_order_and_draws_the_trend(tmp_path):
    def report(score_fail):
        checks = [entry("a", "x", "pass", value=20.0)] + [entry("a", "y", "fail" if score_fail else "pass", value=20.0)]
        return {"schema": SCHEMA, "roster": "r", "status": "fail" if score_fail else "pass", "checks": checks,
                "summary": build_summary(checks, "fail" if score_fail else "pass")}
    when = datetime.datetime(2026, 1, 2, 3, 4, 5, tzinfo=datetime.timezone.utc)
    for fail in (True, False, True):
        history.record_run(tmp_path, report(fail), now=when)
    (tmp_path / "junk.json").write_text("{}")
    (tmp_path / "000009.json").write_text("not json")
    runs = history.load_history(tmp_path)
    assert [r["run"] for r in runs] == [1, 2, 3] and runs[0]["recorded"] == "2026-01-02T03:04:05+00:00"
    assert history.trends(runs)["a"] == [50.0, 100.0, 50.0]
    assert history.load_history(tmp_path, limit=2)[0]["run"] == 2 and history.load_history(tmp_path, "other") == []
    # SVG box 80 x 20: x from 2 to 78, y = 18 - score / 100 * 16
    assert trend_points([50.0, 100.0, None, 0.0]) == "2.0,10.0 27.3,2.0 78.0,18.0"
    assert trend_points([50.0]) is None


def test_cli_json_prints_the_summary_and_history_records_each_run(tmp_path, capsys):
    from assets import EXAMPLE, run_cli
    from readkit.testing import reduced_roster

    roster = reduced_roster(EXAMPLE, tmp_path / "r", classes=["scout"], views=["front"], silhouette_sizes=[32],
                            height_px=64, spp=1, thumbnail_px=24)
    out, hist = tmp_path / "out", tmp_path / "hist"
    for _ in range(2):
        code, stdout, err = run_cli(capsys, "audit", roster, "--out", out, "--only", "value_gradient",
                                    "--no-accuracy", "--json", "--history", hist)
        assert code == 0
    doc = json.loads(stdout)
    rep = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert doc == summary_document(rep) and "checks" not in doc
    assert [r["run"] for r in history.load_history(hist)] == [1, 2]
    assert not (out / "index.html").exists()                   # --json writes report.json alone
    code, _, _ = run_cli(capsys, "audit", roster, "--out", out, "--only", "value_gradient", "--no-accuracy",
                         "--history", hist)
    assert code == 0 and [r["run"] for r in history.load_history(hist)] == [1, 2, 3]
    assert "pass share over the last 3 runs" in (out / "index.html").read_text(encoding="utf-8")
    code, stdout, _ = run_cli(capsys, "--version")
    assert code == 0 and stdout.startswith("readkit ")


def test_band_spans_meet_halfway_between_band_medians():
    from readkit.analyzers.bands import band_spans

    frac = np.array([0.9, 0.7, 0.5, 0.3, 0.1])               # rows top to bottom
    masks = {name: np.zeros((5, 2), bool) for name in ("feet", "legs", "waist", "chest", "head")}
    masks["feet"][4] = True
    masks["legs"][3] = True
    masks["chest"][1:3] = True                                  # median of 0.7, 0.7, 0.5, 0.5 = 0.6
    masks["head"][0] = True
    assert band_spans(frac, masks) == ((0.0, 0.2, "feet"), (0.2, 0.45, "legs"), (0.45, 0.75, "chest"),
                                       (0.75, 1.0, "head"))      # waist: no pixels, left out
    assert band_spans(None, masks) == ()


def test_render_writes_under_the_git_ignored_reports_folder_by_default():
    import subprocess
    from pathlib import Path

    from readkit.commands import audit, render

    assert render.RENDERS.parts[0] == audit.REPORTS.name == "reports"
    root = Path(__file__).resolve().parents[1]
    probe = render.RENDERS / "scene" / "scene.png"
    res = subprocess.run(["git", "-C", str(root), "check-ignore", "-q", str(probe)], capture_output=True)
    if res.returncode == 128:
        pytest.skip("not a git work tree")
    assert res.returncode == 0, f"{probe} is not ignored by .gitignore"


def test_overlay_tints_regions_outlines_one_and_enlarges_by_a_whole_factor():
    from readkit.analyzers.evidence import Overlay
    from readkit.report import evidence_html as eh

    img = np.zeros((9, 9, 4), np.uint8)
    img[..., :3], img[..., 3] = 200, 255
    chest = np.zeros((9, 9), bool)
    chest[2:7, 2:7] = True
    out = eh.overlay_image(Overlay(img, (("chest", chest, ""),), "c", outline="chest"))
    k = round(eh.OVERLAY_PX * 2 / 9)
    assert out.shape[:2] == (9 * k, 9 * k)
    px = out[::k, ::k].astype(float)
    # outside: 0.35 grey + 0.35 * 128 + 0.3 colour = 0.35 * 200 + 44.8 + 60 = 174.8
    np.testing.assert_allclose(px[0, 0], 174.8, atol=0.6)
    assert (px[2, 2] == eh.OUTLINE_RGB).all() and (px[6, 4] == eh.OUTLINE_RGB).all()      # the edge
    tint = np.asarray(eh.OVERLAY_TINTS[0], float)
    np.testing.assert_allclose(px[4, 3], 0.55 * 174.8 + 0.45 * tint, atol=0.6)             # inside, off the label
