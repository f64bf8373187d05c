"""readkit bench: the sweep's pieces by hand, and a tiny real sweep (2 classes, 1 view, 24-32 px)."""
from __future__ import annotations

import json

import pytest

from assets import EXAMPLE, nonempty
from readkit.audit.bench import (Config, check_errors, pareto_front, pick_views, recommend,
                           reference_config, sizes_with_largest, sweep_plan, tolerance_of, within_tolerance)

VIEWS = ["front", "three_quarter", "side", "back"]


# ----------------------------------------------------------------------------------- hand values

def test_pick_views_spreads_over_the_list():
    assert pick_views(VIEWS, 1) == ["front"]
    assert pick_views(VIEWS, 2) == ["front", "side"]
    assert pick_views(VIEWS, 4) == VIEWS
    assert pick_views(VIEWS, 9) == VIEWS


def test_sizes_with_largest_keeps_the_small_sizes():
    assert sizes_with_largest([256, 64, 32], 512) == [512, 64, 32]
    assert sizes_with_largest([256, 64, 32], 128) == [128, 64, 32]
    assert sizes_with_largest([256, 64, 32], 64) == [64, 32]
    assert sizes_with_largest([256, 64, 32], 32) == [32]


def test_reference_takes_the_highest_of_every_numeric_axis():
    base = Config(256, 4, 256, 4, "oklab", 1)
    levels = {"height_px": [64, 512], "spp": [1, 16], "views": [1, 2], "colour_space": ["cielab"]}
    assert reference_config(base, levels) == Config(512, 16, 256, 4, "oklab", 0)


def test_sweep_plan_changes_one_axis_at_a_time():
    base = Config(64, 4, 64, 2, "cam16ucs", 0)
    plan = sweep_plan(base, {"spp": [1, 16], "threads": [1]})
    assert [(s, v) for s, v, _ in plan] == [("reference", "highest"), ("default", "roster"), ("spp", 1),
                                            ("spp", 16), ("threads", 1)]
    assert plan[2][2] == Config(64, 1, 64, 2, "cam16ucs", 0)
    assert plan[4][2] == Config(64, 4, 64, 2, "cam16ucs", 1)
    assert plan[0][2] == Config(64, 16, 64, 2, "cam16ucs", 0)


def test_tolerance_is_a_tenth_of_good_minus_poor():
    assert tolerance_of({"threshold": {"good": 0.15, "poor": 0.05}}) == pytest.approx(0.01)
    assert tolerance_of({"threshold": {"good": 2.0, "poor": 10.0}}) == pytest.approx(0.8)
    assert tolerance_of({"threshold": None}) is None


def _f(key, cid, value, good=1.0, poor=0.0, score=None, status="pass"):
    return {"key": key, "id": cid, "value": value, "threshold": {"good": good, "poor": poor},
            "score": score, "status": status}


def test_check_errors_by_hand():
    ref = {"checks": [_f("a::x", "x", 1.0, score=90.0), _f("b::x", "x", 2.0, score=100.0), _f("c::x", "x", 3.0),
                      _f("a::y", "y", 10.0, good=20.0, poor=0.0, score=70.0, status="warn"), _f("z::y", "y", None)]}
    now = {"checks": [_f("a::x", "x", 1.05, score=92.0), _f("b::x", "x", 1.8, score=100.0, status="warn"),
                      _f("a::y", "y", 13.0, good=20.0, poor=0.0, score=76.0, status="warn"), _f("new::x", "x", 9.0)]}
    errors, coverage = check_errors(now, ref)
    assert coverage == pytest.approx(3 / 4)                       # c::x was not measured
    assert errors["x"]["n"] == 2
    assert errors["x"]["mean_abs"] == pytest.approx((0.05 + 0.2) / 2)
    assert errors["x"]["max_abs"] == pytest.approx(0.2)
    assert errors["x"]["max_over_tolerance"] == pytest.approx(0.2 / 0.1)
    assert errors["y"]["max_over_tolerance"] == pytest.approx(3.0 / 2.0)
    assert errors["x"]["max_score_error"] == pytest.approx(2.0)
    assert errors["x"]["mean_score_error"] == pytest.approx(1.0)
    assert errors["y"]["max_score_error"] == pytest.approx(6.0)
    assert errors["x"]["status_changes"] == 1 and errors["y"]["status_changes"] == 0
    same, cov = check_errors(ref, ref)
    assert cov == 1.0 and all(e["max_abs"] == 0 for e in nonempty(same.values(), "checks compared"))


def _row(t, ratios, coverage=1.0):
    """A row whose checks have these value ratios (error / tolerance) and 4x them in score points."""
    row = {"time_s": t, "coverage": coverage,
           "errors": {k: {"n": 1, "max_over_tolerance": r, "max_score_error": 4.0 * r} for k, r in ratios.items()}}
    row["within_tolerance"] = within_tolerance(row)
    return row


def test_recommend_fastest_in_tolerance_and_most_accurate_within_4x():
    rows = [_row(40.0, {"a": 0.0, "b": 0.0}),        # reference: too slow for review (> 4 x 8 s)
            _row(8.0, {"a": 0.9, "b": 0.2}),         # ci
            _row(5.0, {"a": 1.5, "b": 0.1}),         # faster, out of tolerance
            _row(3.0, {"a": 0.1, "b": 0.1}, 0.5),    # fastest, but measured half the findings
            _row(20.0, {"a": 0.3, "b": 0.4}),        # review: most accurate within 32 s
            _row(30.0, {"a": 0.5, "b": 0.5})]
    assert [r["within_tolerance"] for r in rows] == [True, True, False, False, True, True]
    assert recommend(rows) == {"ci": 1, "review": 4}
    assert recommend([_row(1.0, {"a": 2.0})]) == {"ci": None, "review": None}


def test_another_colour_space_is_never_recommended():
    rows = [_row(40.0, {"a": 0.0}), _row(8.0, {"a": 0.5}), _row(2.0, {"a": 0.1})]
    for r, space in zip(rows, ("cam16ucs", "cam16ucs", "cielab")):
        r["config"] = {"colour_space": space}
    assert recommend(rows)["ci"] == 2                  # without the rule the cheap CIELAB run would win
    assert recommend(rows, "cam16ucs") == {"ci": 1, "review": 1}


def test_pareto_front_by_hand():
    pts = [(1.0, 5.0), (2.0, 1.0), (3.0, 1.0), (0.5, 9.0), (2.5, 4.0), (4.0, 0.0)]
    assert pareto_front(pts) == [3, 0, 1, 5]


# ----------------------------------------------------------------------------------- a real sweep

@pytest.fixture(scope="module")
def tiny_bench(tmp_path_factory):
    from readkit.audit.bench import run_bench

    out = tmp_path_factory.mktemp("bench")
    levels = {"height_px": [24, 32], "spp": [1, 2], "colour_space": ["cam16ucs", "oklab"], "threads": [1]}
    doc = run_bench(EXAMPLE, out, levels=levels, classes=["scout", "heavy"],
                    base={"height_px": 24, "spp": 1, "views": 1, "silhouette_sizes": 32})
    return doc, out


def test_bench_json_has_a_row_per_setting_with_time_and_errors(tiny_bench):
    doc, out = tiny_bench
    on_disk = json.loads((out / "bench.json").read_text(encoding="utf-8"))
    assert on_disk == doc
    settings = [(r["setting"], r["value"]) for r in doc["rows"]]
    assert settings[:9] == [("reference", "highest"), ("default", "roster"), ("height_px", 24), ("height_px", 32),
                            ("spp", 1), ("spp", 2), ("colour_space", "cam16ucs"), ("colour_space", "oklab"),
                            ("threads", 1)]
    assert doc["reference"] == {"height_px": 32, "spp": 2, "silhouette_sizes": 32, "views": 1,
                                "colour_space": "cam16ucs", "threads": 0}
    checks = set(doc["tolerance"]["per_check"])
    assert {"team_separation", "value_gradient", "chest_contrast", "rim_highlight", "shadow_hue_shift"} <= checks
    for r in doc["rows"]:
        assert r["time_s"] > 0 and r["stages"]["total"] > 0
        assert set(r["errors"]) >= checks
        for e in r["errors"].values():
            assert e["n"] > 0 and e["mean_abs"] >= 0 and e["max_abs"] >= e["mean_abs"] - 1e-12


def test_reference_row_has_zero_error(tiny_bench):
    doc, _ = tiny_bench
    ref = doc["rows"][0]
    assert ref["coverage"] == 1.0 and ref["within_tolerance"]
    for e in nonempty(ref["errors"].values(), "checks compared"):
        assert e["mean_abs"] == 0 and e["max_abs"] == 0


def test_row_errors_match_the_kept_reports(tiny_bench):
    """mean |Δ| recomputed from the two report.json files the sweep kept, with a plain loop."""
    doc, out = tiny_bench
    row = doc["rows"][1]                                        # default: 24 px, 1 spp
    slug = lambda c: f"h{c['height_px']}_s{c['spp']}_g{c['silhouette_sizes']}_v{c['views']}_{c['colour_space']}_t{c['threads']}"  # noqa: E731
    ref = json.loads((out / "rosters" / slug(doc["reference"]) / "report.json").read_text())
    now = json.loads((out / "rosters" / slug(row["config"]) / "report.json").read_text())
    ref_v = {c["key"]: c["value"] for c in ref["checks"] if c["value"] is not None}
    now_v = {c["key"]: c["value"] for c in now["checks"] if c["value"] is not None}
    for cid in ("value_gradient", "team_separation"):
        d = [abs(now_v[k] - v) for k, v in ref_v.items() if k.endswith("::" + cid) and k in now_v]
        assert row["errors"][cid]["mean_abs"] == pytest.approx(sum(d) / len(d), rel=1e-5, abs=1e-9)
        assert row["errors"][cid]["max_abs"] == pytest.approx(max(d), rel=1e-5, abs=1e-9)
    assert any(row["errors"][c]["max_abs"] > 0 for c in row["errors"])   # 24 px / 1 spp differs from 32 px / 2 spp


def test_threads_and_duplicates_do_not_change_values(tiny_bench):
    doc, _ = tiny_bench
    rows = {(r["setting"], r["value"]): r for r in doc["rows"]}
    default = rows[("default", "roster")]["errors"]
    for key in (("threads", 1), ("height_px", 24), ("spp", 1), ("colour_space", "cam16ucs")):
        assert rows[key]["errors"] == default, key
    assert rows[("colour_space", "oklab")]["errors"] != default


def test_bench_html_has_plots_and_recommendations(tiny_bench):
    doc, out = tiny_bench
    page = (out / "index.html").read_text(encoding="utf-8")
    assert page.count("data:image/png;base64,") == len(doc["tolerance"]["per_check"])
    assert "Recommended" in page and "<b>ci</b>" in page and "<b>review</b>" in page


def test_plot_points_one_per_run(tiny_bench):
    from readkit.audit.bench import plot_points

    doc, _ = tiny_bench
    pts = plot_points(doc, "value_gradient")
    runs = {json.dumps(r["config"], sort_keys=True) for r in doc["rows"]}
    assert len(pts) == len(runs)                        # rows sharing a run share a point
    assert [p["label"] for p in pts][:2] == ["reference", "default"]
    assert pts[0]["error"] == 0 and pts[0]["complete"]


def test_bench_command_usage_errors(tmp_path, capsys):
    from readkit.cli import main

    assert main(["bench", "--help"]) == 0
    assert "--quick" in capsys.readouterr().out
    assert main(["bench", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "missing.toml: roster file not found" in capsys.readouterr().err


def test_recommendation_note_when_only_the_reference_qualifies():
    from readkit.audit.bench import recommendation_note

    rows = [_row(100.0, {"a": 0.0, "b": 0.0}), _row(10.0, {"a": 3.0, "b": 0.5}),
            _row(30.0, {"a": 1.5, "b": 1.2}), _row(2.0, {"a": 0.0, "b": 0.0}, coverage=0.5)]
    for r, (setting, value) in zip(rows, [("reference", "highest"), ("spp", 1), ("height_px", 512), ("views", 1)]):
        r.update(setting=setting, value=value)
    assert recommend(rows)["ci"] == 0
    assert recommendation_note(rows, 0) == ("no run cheaper than the reference is within tolerance; the closest, "
                                            "height_px = 512 (30.0 s), is off by 6.0 score points on a")
    assert recommendation_note(rows, 1) == ""


def test_a_quick_run_says_so_and_never_calls_its_base_the_roster_defaults(tiny_bench):
    from readkit.audit.bench import bench_html, table

    doc, _ = tiny_bench
    full_text, full_page = table(doc), bench_html(doc)
    assert "QUICK RUN" not in full_text and "the roster's defaults" in full_page
    quick = {**doc, "quick": True}
    text, page = table(quick), bench_html(quick)
    first = text.splitlines()[0]
    assert first.startswith("QUICK RUN") and "classes scout, heavy" in first and "quick run only" in first
    assert all(line.endswith("[quick run only]") for line in text.splitlines()
               if line.startswith("recommended for") and "none within" not in line)
    assert "(quick run)</h1>" in page and "Recommended for this quick run only" in page
    assert "the roster's defaults" not in page and "the quick run's reduced base" in page
