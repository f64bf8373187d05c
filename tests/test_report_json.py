"""report.json: cleaning, rounding, keys, status, baseline marks, schema, atomic writes (readkit.report.json_report)."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from readkit.analyzers.base import Measurement, Threshold
from readkit.files import write_atomic
from readkit.report.json_report import (apply_baseline, baseline_mark, build_report, dumps_report, finding_dict,
                                        json_clean, load_report, overall_status, round_significant,
                                        strip_timings, validate_report, write_report)


def _m(check="value_gradient", subject="scout", team="red", view="front", value=15.0, status=None,
       threshold=Threshold(20.0, 10.0), reason="", **kw):
    if status is None:
        status = threshold.status(value) if threshold is not None and value is not None else "pass"
    return Measurement(check, subject, team, view, value, "J' CAM16-UCS", threshold, status, reason=reason, **kw)


# ----------------------------------------------------------------------------------- rounding, cleaning

@pytest.mark.parametrize("x, expected", [
    (1.23456789, 1.23457), (123456789.0, 123457000.0), (0.000123456789, 0.000123457),
    (-2.5e-7, -2.5e-7), (1.0, 1.0), (0.0, 0.0), (-0.0, 0.0), (999999.7, 1000000.0)])
def test_round_significant_known_values(x, expected):
    assert round_significant(x) == expected


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e30, max_value=1e30))
def test_round_significant_is_close_and_idempotent(x):
    r = round_significant(x)
    assert abs(r - x) <= 5e-6 * abs(x) + 1e-300
    assert round_significant(r) == r


def test_json_clean_converts_numpy_nan_paths_and_sets():
    doc = {"a": np.float32(0.1), "b": np.int64(7), "c": float("nan"), "d": (1, np.inf), "e": np.arange(3),
           "f": Path("meshes/scout.glb"), "g": {3, 1, 2}, 4: np.bool_(True), "h": [np.float64(1 / 3)]}
    out = json_clean(doc)
    assert out == {"a": 0.1, "b": 7, "c": None, "d": [1, None], "e": [0, 1, 2], "f": "meshes/scout.glb",
                   "g": [1, 2, 3], "4": True, "h": [0.333333]}
    assert type(out["b"]) is int and type(out["a"]) is float
    json.dumps(out, allow_nan=False)       # strict JSON


# ----------------------------------------------------------------------------------- findings

def test_finding_dict_score_key_and_threshold_by_hand():
    # good 20 (score 90), poor 10 (score 50): value 15 scores 50 + 40 * (15 - 10) / (20 - 10) = 70 -> warn
    f = finding_dict(_m(value=15.0, reason="chest only a little lighter"))
    assert f["score"] == 70.0 and f["status"] == "warn"
    assert f["key"] == "scout::red::front::value_gradient"
    assert f["threshold"] == {"good": 20.0, "poor": 10.0, "direction": "higher_is_better"}
    assert f["unit"] == "J' CAM16-UCS" and f["reason"] == "chest only a little lighter"
    g = finding_dict(_m(check="silhouette_distinctiveness", subject="sniper|spy", team=None, view=None,
                        value=0.0, threshold=Threshold(0.15, 0.06)))
    assert g["key"] == "sniper|spy::-::-::silhouette_distinctiveness"
    assert g["team"] is None and g["view"] is None
    assert g["score"] == 23.3333 and g["status"] == "fail"    # 50 + 40 * (0 - 0.06) / 0.09 = 23.33 -> fail
    assert g["reason"]                                       # a default reason where not pass


def test_finding_dict_nan_value_and_error_have_no_score():
    f = finding_dict(_m(value=float("nan"), status="incomplete", reason="no pixels"))
    assert f["value"] is None and f["score"] is None
    e = finding_dict(Measurement("rim_highlight", "heavy", None, None, None, "", None, "error", reason="x"))
    assert e["score"] is None and e["threshold"] is None and e["key"] == "heavy::-::-::rim_highlight"


def test_finding_dict_rejects_unknown_status():
    with pytest.raises(ValueError, match="status"):
        finding_dict(_m(status="great"))


@pytest.mark.parametrize("statuses, expected", [
    ([], "pass"), (["pass"], "pass"), (["pass", "incomplete"], "warn"), (["warn", "pass"], "warn"),
    (["warn", "fail"], "fail"), (["fail", "error", "pass"], "error"), (["incomplete", "error"], "error")])
def test_overall_status(statuses, expected):
    assert overall_status([{"status": s} for s in statuses]) == expected


def test_build_report_sorted_valid_and_rounded():
    ms = [_m(subject="spy", value=25.123456789), _m(subject="heavy", value=5.0),
          _m(check="rim_highlight", subject="heavy", value=0.3, threshold=Threshold(0.25, 0.1),
             details={"nan": float("nan"), "arr": np.array([0.5, 1.0])})]
    rep = build_report("tf2", "roster.toml", ms, {"load": 0.5, "render": 1.25}, {"height_px": 96})
    keys = [c["key"] for c in rep["checks"]]
    assert keys == ["heavy::red::front::rim_highlight", "heavy::red::front::value_gradient",
                    "spy::red::front::value_gradient"]
    assert rep["status"] == "fail"                          # heavy value 5 is below poor 10
    assert rep["checks"][2]["value"] == 25.1235
    assert rep["checks"][0]["details"] == {"nan": None, "arr": [0.5, 1.0]}
    assert rep["schema"] == "readkit.report/1" and rep["roster"] == "tf2"
    validate_report(rep)
    json.loads(dumps_report(rep))


def test_duplicate_keys_get_a_suffix_in_order():
    rep = build_report("r", "r.toml", [_m(value=15.0), _m(value=25.0)], {}, {})
    assert sorted(c["key"] for c in rep["checks"]) == ["scout::red::front::value_gradient",
                                                       "scout::red::front::value_gradient#2"]


# ----------------------------------------------------------------------------------- schema

def _valid_report():
    return build_report("r", "roster.toml", [_m(value=25.0), _m(subject="spy", value=5.0, reason="dark chest")],
                        {"total": 1.0}, {"spp": 1})


@pytest.mark.parametrize("breakage, where", [
    (lambda r: r.update(status="great"), "status"),
    (lambda r: r["checks"][1].update(reason=""), "checks/1/reason"),     # spy fails with an empty reason
    (lambda r: r["checks"][0].pop("key"), "checks/0"),
    (lambda r: r["checks"][1].update(score=120.0), "checks/1/score"),
    (lambda r: r.update(schema="readkit.report/2"), "schema"),
    (lambda r: r["checks"][0].update(id="Bogus check"), "checks/0/id"),
])
def test_schema_rejects_broken_reports(breakage, where):
    rep = _valid_report()
    assert [c["subject"] for c in rep["checks"]] == ["scout", "spy"]
    validate_report(rep)
    breakage(rep)
    with pytest.raises(ValueError, match=f"report.json: {where}"):
        validate_report(rep)


# ----------------------------------------------------------------------------------- baselines

@pytest.mark.parametrize("now, before, mark", [
    ("fail", None, "new"), ("fail", "pass", "new"), ("fail", "warn", "new"), ("fail", "error", "new"),
    ("fail", "fail", "unchanged"), ("pass", "fail", "fixed"), ("warn", "fail", "fixed"),
    ("error", "fail", "unchanged"), ("incomplete", "fail", "unchanged"), ("pass", None, "unchanged"),
    ("warn", "pass", "unchanged")])
def test_baseline_mark_table(now, before, mark):
    assert baseline_mark(now, before) == mark


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(["pass", "warn", "fail", "incomplete", "error"]),
       st.one_of(st.none(), st.sampled_from(["pass", "warn", "fail", "incomplete", "error"])))
def test_baseline_mark_property(now, before):
    mark = baseline_mark(now, before)
    assert (mark == "new") == (now == "fail" and before != "fail")
    assert (mark == "fixed") == (before == "fail" and now in ("pass", "warn"))


def test_apply_baseline_marks_and_removed():
    old = {"schema": "readkit.report/1", "roster": "r", "checks": [
        {"key": "a::-::-::rim_highlight", "status": "fail"},
        {"key": "b::-::-::rim_highlight", "status": "pass"},
        {"key": "gone::-::-::rim_highlight", "status": "fail"}]}
    new = {"checks": [{"key": "a::-::-::rim_highlight", "status": "pass"},
                      {"key": "b::-::-::rim_highlight", "status": "fail"},
                      {"key": "c::-::-::rim_highlight", "status": "fail"},
                      {"key": "d::-::-::rim_highlight", "status": "warn"}]}
    apply_baseline(new, old)
    assert [c["baseline"] for c in new["checks"]] == ["fixed", "new", "new", "unchanged"]
    assert new["baseline_removed"] == ["gone::-::-::rim_highlight"]
    assert new["baseline"]["new"] == 2 and new["baseline"]["fixed"] == 1 and new["baseline"]["removed"] == 1


def test_baseline_of_itself_has_nothing_new():
    rep = _valid_report()
    again = build_report("r", "roster.toml", [_m(value=25.0), _m(subject="spy", value=5.0, reason="dark chest")],
                         {"total": 2.0}, {"spp": 1}, baseline=rep)
    assert {c["baseline"] for c in again["checks"]} == {"unchanged"}
    assert again["baseline_removed"] == []
    validate_report(again)
    assert [c["status"] for c in strip_timings(again)["checks"]] == ["pass", "fail"]


# ----------------------------------------------------------------------------------- reading, writing

def test_load_report_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json", encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.json: not valid JSON"):
        load_report(bad)
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"schema": "lighthouse/9", "checks": []}), encoding="utf-8")
    with pytest.raises(ValueError, match=r"other\.json: schema: expected 'readkit.report/1'"):
        load_report(other)
    with pytest.raises(ValueError, match=r"missing\.json: cannot read"):
        load_report(tmp_path / "missing.json")


def test_write_report_round_trips_and_is_strict_json(tmp_path):
    rep = _valid_report()
    path = write_report(rep, tmp_path / "out")
    assert load_report(path) == rep
    with pytest.raises(ValueError):
        dumps_report({"x": math.nan})


def test_write_atomic_failure_keeps_previous_file(tmp_path, monkeypatch):
    target = tmp_path / "report.json"
    write_atomic(target, "old\n")

    def boom(src, dst):
        raise KeyboardInterrupt
    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(target, "new\n")
    monkeypatch.undo()
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]    # no temporary left behind
    write_atomic(target, "new\n")
    assert target.read_text() == "new\n"
