"""A new analyzer is one module plus one registration line: nothing else in readkit knows its id.

The analyzer below is defined here, registered through the registry's MODULES (the `use_analyzers`
fixture, tests/conftest.py, does what the one line in readkit/analyzers/__init__.py does), and then
must be accepted in a roster's `checks` and `[thresholds]`, run by `readkit audit`, graded with a
class override, shown in the HTML with its evidence and valid against the report schema.
"""
from __future__ import annotations

import json

import numpy as np

from readkit.analyzers import all_analyzers
from readkit.analyzers.base import Analyzer, Grading, Inputs, Metric, Threshold, measure
from readkit.analyzers.evidence import Picture
from readkit.cli import main
from readkit.report.json_report import validate_report
from readkit.testing import reduced_roster
from reference_shading.plan import Needs

from assets import EXAMPLE

ID = "figure_height_share"          # appears in no file of the package
METRICS = {"share": Metric("fraction of the frame height", Threshold(good=0.6, poor=0.3),
                           "rows the figure covers / rows of the frame")}


def run(inputs: Inputs, thresholds) -> list:
    grading = Grading.of(thresholds, {k: m.threshold for k, m in METRICS.items()})
    out = []
    for (cls, team, view), frame in sorted(inputs.frames.items()):
        rows = frame.mask.any(axis=1)
        share = rows.mean()
        out.append(measure(ID, cls, team, view, share, METRICS["share"].unit,
                           grading.for_subject(cls)["share"],
                           reason_if_bad=f"{cls} covers {share:.2f} of the frame height",
                           details={"rows": int(rows.sum())},
                           evidence=[Picture(np.repeat(rows[:, None], 8, axis=1), "rows the figure covers (white)")]))
    return out


ANALYZER = Analyzer(
    id=ID, title="The figure fills its frame", failure_title="The figure is lost in its frame",
    label="height", explanation="How much of the frame height the figure covers.",
    needs=Needs(shading=True, aovs=frozenset({"coverage"})), metrics=METRICS, run=run,
    evidence=frozenset({Picture.KIND}),
)


def test_a_check_defined_in_a_test_runs_end_to_end(tmp_path, use_analyzers, capsys):
    use_analyzers(*all_analyzers().values(), ANALYZER)

    def edit(doc):
        doc["checks"] = [ID, "value_gradient"]
        doc["thresholds"] = {ID: {"share": {"good": 0.5, "poor": 0.2}}}
        doc["classes"]["scout"]["thresholds"] = {ID: {"good": 2.0, "poor": 1.5}}    # flat: its one metric
    roster = reduced_roster(EXAMPLE, tmp_path / "roster", classes=["scout", "heavy"], views=["front"],
                            silhouette_sizes=[32], height_px=48, spp=1, thumbnail_px=24, edit=edit)
    out = tmp_path / "report"
    code = main(["audit", str(roster), "--out", str(out), "--no-accuracy"])
    assert code == 1, capsys.readouterr().err                     # scout's own threshold fails it

    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    validate_report(report)
    mine = {(c["subject"], c["team"]): c for c in report["checks"] if c["id"] == ID}
    assert set(mine) == {(c, t) for c in ("scout", "heavy") for t in ("red", "blu")}
    for (cls, team), c in mine.items():
        assert c["metric"] == "share" and c["unit"] == "fraction of the frame height"
        assert 0.5 < c["value"] <= 1.0 and c["details"]["rows"] == round(c["value"] * 48)
        if cls == "scout":
            assert c["threshold"]["good"] == 2.0 and c["status"] == "fail"
            assert "scout covers" in c["reason"] and "scout's own thresholds" in c["reason"]
        else:
            assert c["threshold"]["good"] == 0.5 and c["status"] == "pass"
    assert mine[("scout", "red")]["value"] == mine[("scout", "blu")]["value"]   # coverage: team-blind
    assert report["settings"]["checks"] == ["value_gradient", ID]           # registry order

    page = (out / "index.html").read_text(encoding="utf-8")
    assert "The figure is lost in its frame" in page and "How much of the frame height" in page
    assert "rows the figure covers (white)" in page                # the failing finding's evidence
