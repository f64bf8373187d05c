"""readkit.testing: assert_reads messages and selection, the fixtures, reduced_roster."""
from __future__ import annotations

import pytest

from assets import EXAMPLE
from readkit.audit.result import AuditResult
from readkit.report.json_report import write_report
from readkit.inputs.roster import load_roster
from readkit.testing import assert_reads, cached_audit, describe_finding, failing_findings, reduced_roster

pytest_plugins = ["pytester"]



def _check(cid, subject, status, value, score, team="red|blu", view="front", good=25.0, poor=12.0,
           unit="ΔE CAM16-UCS", reason=""):
    thr = {"good": good, "poor": poor, "direction": "higher_is_better" if good > poor else "lower_is_better"}
    return {"key": f"{subject}::{team or '-'}::{view or '-'}::{cid}", "id": cid, "subject": subject, "team": team,
            "view": view, "value": value, "unit": unit, "threshold": thr, "status": status, "score": score,
            "accuracy": None, "accuracy_method": "", "reason": reason, "details": {}}


def _report(*checks):
    return {"schema": "readkit.report/1", "roster": "studio", "status": "fail", "checks": list(checks),
            "timings": {}, "settings": {}}


REPORT = _report(
    _check("team_separation", "scout", "pass", 31.0, 97.1),
    _check("team_separation", "pyro", "fail", 9.5, 42.3, view="side", reason="BLU pyro looks RED"),
    _check("value_gradient", "heavy", "warn", 6.0, 85.0, team="blu", good=8.0, poor=0.0, unit="J' CAM16-UCS"),
    _check("silhouette_distinctiveness", "spy", "incomplete", None, None, team=None, view=None, good=0.15,
           poor=0.06, unit="distance", reason="no outline"))


def test_failure_message_names_check_subject_team_view_value_threshold_score():
    with pytest.raises(AssertionError) as info:
        assert_reads(REPORT, ids=["team_separation"])
    msg = str(info.value)
    assert msg.splitlines()[0] == "studio: 1 of 2 findings do not read (status in ('pass', 'warn')):"
    line = msg.splitlines()[1].strip()
    assert line == ("team_separation: pyro team red|blu view side: 9.5 ΔE CAM16-UCS "
                    "(threshold good ≥ 25, poor 12; score 42) is fail: BLU pyro looks RED")


def test_statuses_ids_and_min_score():
    assert_reads(REPORT, ids="value_gradient")                       # warn is allowed by default
    with pytest.raises(AssertionError, match=r"value_gradient: heavy team blu view front: 6 J' CAM16-UCS"):
        assert_reads(REPORT, ids="value_gradient", statuses=("pass",))
    with pytest.raises(AssertionError, match="score 85, below min_score 90"):
        assert_reads(REPORT, ids=["value_gradient"], min_score=90)
    assert_reads(REPORT, ids=["value_gradient"], min_score=85)       # 85 >= 85
    with pytest.raises(AssertionError, match="spy: no value .*incomplete: no outline"):
        assert_reads(REPORT, ids=["silhouette_distinctiveness"])
    with pytest.raises(AssertionError, match="rim_highlight: no findings"):
        assert_reads(REPORT, ids=["rim_highlight"])
    bad = failing_findings(REPORT)                                   # every check: pyro fail, spy incomplete
    assert [c["subject"] for c in bad] == ["pyro", "spy"]
    assert [c["subject"] for c in failing_findings(REPORT, min_score=90)] == ["pyro", "heavy", "spy"]


def test_lower_is_better_threshold_is_written_with_le():
    c = _check("rim_highlight", "medic", "fail", 0.4, 10.0, team=None, view=None, good=0.1, poor=0.3, unit="fraction")
    assert describe_finding(c) == "rim_highlight: medic: 0.4 fraction (threshold good ≤ 0.1, poor 0.3; score 10) is fail"


def test_accepts_result_dict_and_report_path(tmp_path):
    passing = _report(_check("team_separation", "scout", "pass", 31.0, 97.1))
    path = write_report(passing, tmp_path)
    for form in (passing, path, str(path), AuditResult(report=passing, measurements=[])):
        assert assert_reads(form)["roster"] == "studio"
    with pytest.raises(ValueError):
        assert_reads({"not": "a report"})


def test_roster_path_is_audited_once(tmp_path):
    path = reduced_roster(EXAMPLE, tmp_path, classes=["scout", "spy"], views=["front"], silhouette_sizes=[32],
                          height_px=64, spp=1, thumbnail_px=24)
    rep = assert_reads(path, ids=["value_gradient", "team_separation"])
    assert rep is cached_audit(path).report                         # the same cached run
    assert {c["subject"] for c in rep["checks"] if c["id"] == "value_gradient"} == {"scout", "spy"}


def test_documented_fixtures_in_a_studio_test_suite(pytester, tmp_path):
    """docs/testing.md: pytest_plugins = ["readkit.testing"], audit_fixture and roster_audit."""
    roster = reduced_roster(EXAMPLE, tmp_path / "roster", classes=["heavy", "medic"], views=["front"],
                            silhouette_sizes=[32], height_px=64, spp=1, thumbnail_px=24)
    pytester.makeconftest('pytest_plugins = ["readkit.testing"]\n')
    pytester.makepyfile(test_studio=f'''
from readkit.testing import assert_reads, audit_fixture

ROSTER = {str(roster)!r}
roster = audit_fixture(ROSTER)

def test_teams_read(roster):
    assert_reads(roster, ids=["team_separation"], min_score=50)

def test_factory_caches(roster_audit, roster):
    a = roster_audit(ROSTER)
    assert a is roster_audit(ROSTER)
    assert a.report["checks"] == roster.report["checks"]

def test_impossible_score_fails(roster):
    assert_reads(roster, ids=["value_gradient"], min_score=101)
''')
    result = pytester.runpytest_inprocess("-q", "-p", "no:cacheprovider", "-W", "ignore::pytest.PytestAssertRewriteWarning")
    result.assert_outcomes(passed=2, failed=1)
    result.stdout.fnmatch_lines(["*value_gradient: heavy team red view front: * CAM16-UCS (threshold good ≥ *; score 100, below min_score 101) is pass"])


# ----------------------------------------------------------------------------------- reduced_roster

def test_reduced_roster_keeps_what_was_asked(tmp_path):
    path = reduced_roster(EXAMPLE, tmp_path, classes=["spy", "scout"], views=["side"], silhouette_sizes=[48],
                          height_px=80, spp=2, thumbnail_px=20, name="quick")
    r = load_roster(path)
    full = load_roster(EXAMPLE)
    assert r.name == "quick" and r.class_names == ["scout", "spy"]              # the roster's order
    assert r.views == ["side"] and r.silhouette_sizes == [48]
    assert (r.quality.height_px, r.quality.spp, r.quality.thumbnail_px) == (80, 2, 20)
    assert r.classes["spy"].mesh == tmp_path / "meshes" / "spy.glb"
    assert r.classes["spy"].mesh.read_bytes() == full.classes["spy"].mesh.read_bytes()
    assert r.classes["spy"].roles == full.classes["spy"].roles
    assert r.teams["blu"].material_tables == full.teams["blu"].material_tables
    assert repr(r.rig) == repr(full.rig) and r.thresholds == full.thresholds
    with pytest.raises(ValueError, match="classes.bogus"):
        reduced_roster(EXAMPLE, tmp_path / "x", classes=["bogus"])


def test_reduced_roster_keeps_a_warp_ramp_image_readable(tmp_path):
    """A warp ramp given as an image path relative to the roster still loads from the reduced copy."""
    import numpy as np
    from PIL import Image

    from readkit.inputs.roster import load_roster
    from readkit.testing import reduced_roster

    load_roster(EXAMPLE)                                   # builds the example meshes if missing
    src = tmp_path / "src"
    src.mkdir()
    ramp = np.zeros((1, 8, 3), np.uint8)
    ramp[0, :, 2] = np.arange(8) * 30
    Image.fromarray(ramp).save(src / "ramp.png")
    text = EXAMPLE.read_text().replace('"_build/', f'"{(EXAMPLE.parent / "_build").as_posix()}/')
    text = text.replace('"../environment/', f'"{(EXAMPLE.parent.parent / "environment").as_posix()}/')
    stops = next(line for line in text.splitlines() if line.startswith("warp = [["))
    (src / "roster.toml").write_text(text.replace(stops, 'warp = "ramp.png"', 1))
    path = reduced_roster(src / "roster.toml", tmp_path / "small", classes=["scout"], views=["front"])
    skin = load_roster(path).teams["red"].materials["skin"]
    assert skin.warp.shape[1] == 3 and skin.warp[-1, 2] == pytest.approx(210 / 255, abs=1e-6)  # last texel, linear
