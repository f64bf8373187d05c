"""Grading once (readkit.analyzers.base.Grading, Roster.grading, readkit.audit.analyze.run_analyzer):
each finding is graded by the analyzer with the thresholds of its own subject, and records the metric.

The two defects of the old second grading pass are caught here through the audit's own entry point
(run_analyzer with a loaded roster): a class with a looser threshold must not turn a forced "fail"
into "pass", and a class that overrides one metric must not have another metric graded with it.
"""
from __future__ import annotations

import pytest

from readkit.analyzers import all_analyzers
from readkit.analyzers.base import Grading, Inputs, Threshold
from readkit.audit.analyze import run_analyzer
from readkit.inputs.roster import load_roster

from test_analyzer_shadow_hue import frame as shaded_frame, lambert
from test_analyzer_team import TF2_BLU, TF2_RED, pair

ROSTER = """
name = "grading"
{top}
[materials.paint]
albedo = [0.5, 0.5, 0.5]
[teams.red]
[teams.blu]
[classes.medic]
mesh = "medic.obj"
parts = {{ body = "paint" }}
[classes.scout]
mesh = "scout.obj"
parts = {{ body = "paint" }}
{classes}
"""


def roster_with(tmp_path, top="", classes=""):
    path = tmp_path / "roster.toml"
    path.write_text(ROSTER.format(top=top, classes=classes), encoding="utf-8")
    return load_roster(path, check_meshes=False)    # the meshes are never read here


def by_subject(found):
    return {(m.subject, m.team): m for m in found}


def test_black_shadows_fail_whatever_a_class_threshold_says(tmp_path):
    roster = roster_with(tmp_path, classes="""
[classes.medic.thresholds.shadow_hue_shift.cool_shift]
good = -100.0
poor = -200.0
""")
    inputs = Inputs(frames={("medic", "red", "front"): shaded_frame(lambert()),
                            ("scout", "red", "front"): shaded_frame(lambert())})
    found = by_subject(run_analyzer(all_analyzers()["shadow_hue_shift"], inputs, roster))
    medic, scout = found[("medic", "red")], found[("scout", "red")]
    assert medic.value == pytest.approx(scout.value)          # Lambert under white light: no shift
    assert medic.threshold == Threshold(-100.0, -200.0)       # graded with medic's own threshold ...
    assert medic.threshold.score(medic.value) >= 90.0         # ... which the value would pass ...
    assert medic.status == "fail" and "black" in medic.reason  # ... yet black shadows fail
    assert scout.status == "fail" and scout.threshold == Threshold(2.7, 0.55)


def test_a_class_override_of_one_metric_leaves_the_others_at_roster_level(tmp_path):
    roster = roster_with(tmp_path, top="""
[thresholds.team_separation.delta_e]
good = 12.0
poor = 6.0
[thresholds.team_separation.delta_e_cvd]
good = 12.0
poor = 6.0
""", classes="""
[classes.scout.thresholds.team_separation.delta_e]
good = 90.0
poor = 80.0
""")
    frames = {**pair(TF2_RED, TF2_BLU, cls="scout"), **pair(TF2_RED, TF2_BLU, cls="medic")}
    found = by_subject(run_analyzer(all_analyzers()["team_separation"], Inputs(frames=frames), roster))
    assert found[("scout", "red|blu")].threshold == Threshold(90.0, 80.0)
    assert found[("scout", "red|blu")].metric == "delta_e"
    cvd = found[("scout", "red|blu:cvd")]
    assert cvd.threshold == Threshold(12.0, 6.0) and cvd.metric == "delta_e_cvd"
    assert found[("medic", "red|blu")].threshold == Threshold(12.0, 6.0)
    assert found[("scout", "red|blu:warm_cool")].metric == "warm_cool"


def test_every_graded_finding_names_a_declared_metric(tmp_path):
    frames = {**pair(TF2_RED, TF2_BLU, cls="scout"), **pair(TF2_RED, TF2_BLU, cls="medic")}
    inputs = Inputs(frames=frames)
    seen = 0
    for analyzer in all_analyzers().values():
        for m in run_analyzer(analyzer, inputs):
            if m.threshold is not None:
                assert m.metric in analyzer.metrics, (analyzer.id, m.key)
                seen += 1
    assert seen >= 10


def test_grading_for_subject_known_answer():
    roster_level = {"margin": Threshold(0.15, 0.06), "identification": Threshold(1.0, 0.8)}
    own = {"spy": {**roster_level, "margin": Threshold(0.05, 0.02)}}
    g = Grading(roster_level, own)
    assert g.for_subject("spy")["margin"] == Threshold(0.05, 0.02)
    assert g.for_subject("scout")["margin"] == Threshold(0.15, 0.06)
    assert g.for_subject("spy")["margin"].metric == "margin" and g["identification"].metric == "identification"
    assert dict(g) == roster_level and len(g) == 2
    # a plain mapping is roster level; the analyzer's defaults fill what it leaves out
    h = Grading.of({"margin": Threshold(0.2, 0.1)}, roster_level)
    assert h["margin"] == Threshold(0.2, 0.1) and h["identification"] == Threshold(1.0, 0.8)


@pytest.mark.parametrize("table, message", [
    ("[thresholds.team_separation]\ngood = 1.0\npoor = 0.0\n", "one [thresholds.team_separation.<metric>] table"),
    ("[thresholds.value_gradient.slope]\ngood = 1.0\npoor = 0.0\n", "thresholds.value_gradient.slope: unknown metric"),
    ("[thresholds.no_such_check]\ngood = 1.0\npoor = 0.0\n", "thresholds.no_such_check: unknown check id"),
])
def test_threshold_tables_are_checked_against_the_declared_metrics(tmp_path, table, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace(".", r"\.")):
        roster_with(tmp_path, top=table)


def test_a_flat_threshold_applies_to_the_one_metric(tmp_path):
    roster = roster_with(tmp_path, top="[thresholds.value_gradient]\ngood = 5.0\npoor = 1.0\n")
    assert dict(roster.grading(all_analyzers()["value_gradient"])) == {"chest_minus_feet": Threshold(5.0, 1.0)}


# ----------------------------------------------------------------- no verdict on noise (settle)

def test_a_fail_within_its_accuracy_of_the_fail_point_is_a_warning():
    from readkit.analyzers.base import measure, settle
    th = Threshold(good=1.15, poor=0.9, metric="chest_ratio")
    near = measure("c", "engineer", "red", "front", 0.88, "ratio", th, "flat chest", accuracy=0.05)
    assert near.status == "warn" and "not a verdict" in near.reason and "flat chest" in near.reason
    far = measure("c", "engineer", "red", "front", 0.80, "ratio", th, "flat chest", accuracy=0.05)
    assert far.status == "fail" and far.reason == "flat chest"
    unknown = measure("c", "engineer", "red", "front", 0.88, "ratio", th, "flat chest")
    assert unknown.status == "fail"                       # no accuracy: the threshold decides
    # on the fail point to rounding: the sign of a rounding error decides nothing
    sign = Threshold(good=0.5, poor=0.0)
    assert measure("c", "s", "t", "v", -1e-15, "", sign, "x").status == "warn"
    assert measure("c", "s", "t", "v", -1e-3, "", sign, "x").status == "fail"
    # report dicts (after the audit's coarse run) settle the same way; fails decided by an
    # analyzer on other grounds (the value passes its threshold) stay fails
    assert settle("fail", 0.88, 0.05, {"good": 1.15, "poor": 0.9}, "r")[0] == "warn"
    assert settle("fail", 1.2, 0.5, {"good": 1.15, "poor": 0.9}, "black shadows") == ("fail", "black shadows")
    assert settle("warn", 0.95, 0.5, th, "r") == ("warn", "r")


def test_the_audit_settles_after_the_coarse_accuracy(tmp_path):
    from readkit.audit.run import settle_report
    from readkit.analyzers.base import Measurement
    th = Threshold(good=8.0, poor=0.0)
    ms = [Measurement("value_gradient", "box", "red", "front", -0.4, "ΔJ'", th, "fail", reason="inverted"),
          Measurement("value_gradient", "box", "blu", "front", -3.0, "ΔJ'", th, "fail", reason="inverted")]
    report = {"status": "fail", "checks": [
        {"key": m.key, "status": m.status, "value": m.value, "accuracy": 0.5, "threshold": th.to_dict(),
         "reason": m.reason, "unit": m.unit} for m in ms]}
    settle_report(report, ms)
    assert [c["status"] for c in report["checks"]] == ["warn", "fail"] and report["status"] == "fail"
    assert ms[0].status == "warn" and "±0.5" in ms[0].reason and ms[1].status == "fail"
    report["checks"] = report["checks"][:1]
    settle_report(report, ms[:1])
    assert report["status"] == "warn"
