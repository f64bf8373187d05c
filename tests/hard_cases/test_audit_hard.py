"""Audit-level hard cases and "nothing lost": characters two pixels tall, identical teams, a
roster of one class; a 0.1 degree light turn and a 1e-6 mesh move move every finding by a tiny
amount; a broken class becomes error findings while the others are audited and
reported (exit 2); Ctrl-C leaves the previous report and says so.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from assets import EXAMPLE, ROSTER, SCENE, nonempty, png_bytes, run_cli, write_roster
from readkit.analyzers import all_analyzers
from readkit.audit import run_audit
from readkit.report.json_report import validate_report
from readkit.testing import reduced_roster

CHECK_IDS = nonempty(list(all_analyzers()), "registered analyzers")
SMALL = dict(classes=["scout", "heavy", "spy"], views=["front", "side"], silhouette_sizes=[64, 32],
             height_px=64, spp=1, thumbnail_px=32)


def assert_findings_clean(report):
    """Every finding: a finite value and a score in [0, 100], or incomplete/error with a reason."""
    validate_report(report)
    for c in nonempty(report["checks"], "findings"):
        if c["status"] in ("incomplete", "error"):
            assert c["value"] is None and c["reason"].strip(), c
        else:
            assert math.isfinite(c["value"]), c
            if c.get("score") is not None:
                assert 0 <= c["score"] <= 100


@pytest.mark.parametrize("height", [2, 3])
def test_characters_two_and_three_pixels_tall(tmp_path, height):
    text = ROSTER.replace("height_px = 32", f"height_px = {height}").replace("thumbnail_px = 16",
                                                                            f"thumbnail_px = {height}")
    text = text.replace("silhouette_sizes = [32]", f"silhouette_sizes = [{height}]")
    text = text.replace("[classes.box]", '[classes.box2]\nmesh = "box.glb"\nlabels = "node"\nmaterial = "cloth"\n'
                                         "scale = 1.5\n[classes.box]")
    text = 'environments = "worlds.toml"\n' + text                 # so that every check runs
    (tmp_path / "worlds.toml").write_text('[[environments]]\nname = "w"\nteam = "red"\nimage = "w.png"\n'
                                          '[[environments]]\nname = "v"\nteam = "blu"\nimage = "w.png"\n',
                                          encoding="utf-8")
    (tmp_path / "w.png").write_bytes(png_bytes(40, 24, 8, 2, np.full((24, 40, 3), 90)))
    rep = run_audit(write_roster(tmp_path, text), accuracy=False).report
    assert_findings_clean(rep)
    assert {c["id"] for c in rep["checks"]} == set(CHECK_IDS)


def test_identical_teams_and_one_class(tmp_path):
    """Both teams the same colour: team separation is 0 and fails; one class: the silhouette check
    cannot compare classes and says so (incomplete, not pass)."""
    text = ROSTER.replace('cloth = { albedo = "#5885A2" }', 'cloth = { albedo = "#B8383B" }')
    rep = run_audit(write_roster(tmp_path, text), only="team_separation,silhouette_distinctiveness", accuracy=False).report
    assert_findings_clean(rep)
    main = [c for c in rep["checks"] if c["id"] == "team_separation" and c["subject"] == "box"
            and c["team"] == "red|blu"]
    assert main and all(c["value"] == pytest.approx(0.0, abs=1e-6) and c["status"] == "fail" for c in main)
    sil = [c for c in rep["checks"] if c["id"] == "silhouette_distinctiveness"]
    assert sil and all(c["status"] == "incomplete" and c["reason"] for c in sil)


# ------------------------------------------------------------------------------ continuity

def _turn_lights(doc, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    for light in doc["rig"]["lights"]:
        x, y, z = light["direction"]
        light["direction"] = [c * x + s * z, y, -s * x + c * z]


def _values(report):
    return {c["key"]: c for c in report["checks"]}


def _assert_tiny_changes(a, b):
    """Each finding keeps its status class and moves by at most 1% of its threshold span |good - poor|;
    rim_highlight (a fraction of the band_px edge pixels) by at most 2 pixels: 2 / band_px;
    shadow_hue_shift (a mean over the n pixels of its shadow pool) by at most 2 pixels' share of its
    value, 2/n |value|, beyond that 1% (at the 64 px of this test a pool holds ~35 pixels, and a 0.1°
    turn moves one pixel across the pool's n·l boundary; a pool switching to its fallback would not
    pass)."""
    va, vb = _values(a), _values(b)
    assert va.keys() == vb.keys()
    compared = 0
    for key, x in va.items():
        y = vb[key]
        if x["value"] is None or y["value"] is None:
            assert x["value"] is None and y["value"] is None, key
            continue
        d = abs(x["value"] - y["value"])
        if x["id"] == "rim_highlight":
            assert d <= 2.0 / x["details"]["band_px"] + 1e-9, (key, d)
        elif x["threshold"]:
            span = abs(x["threshold"]["good"] - x["threshold"]["poor"])
            allowed = 0.01 * span
            if x["id"] == "shadow_hue_shift":
                assert x["details"]["pools"] == y["details"]["pools"], key
                allowed += 2.0 / x["details"]["shadow"]["n"] * abs(x["value"])
            assert d <= allowed, (key, x["value"], y["value"], span)
        compared += 1
    assert compared >= 30


@pytest.fixture(scope="module")
def baseline_report(tmp_path_factory):
    path = reduced_roster(EXAMPLE, tmp_path_factory.mktemp("base"), **SMALL)
    return run_audit(path, accuracy=False).report


def test_light_turned_a_tenth_of_a_degree_moves_findings_a_little(tmp_path, baseline_report):
    path = reduced_roster(EXAMPLE, tmp_path, **SMALL, edit=lambda d: _turn_lights(d, 0.1))
    turned = run_audit(path, accuracy=False).report
    _assert_tiny_changes(baseline_report, turned)
    assert any(abs(x["value"] - y["value"]) > 0 for x, y in zip(baseline_report["checks"], turned["checks"])
               if x["value"] is not None)          # the light did move


def _translate_glb(path, fraction):
    """Move every node of the GLB by `fraction` of the scene's size along x (node names kept)."""
    scene = trimesh.load(path, force="scene")
    size = float(np.ptp(scene.bounds, axis=0).max())
    scene.apply_translation((fraction * size, 0.0, 0.0))
    path.write_bytes(scene.export(file_type="glb"))


def test_mesh_moved_by_a_millionth_of_its_size_moves_findings_a_little(tmp_path, baseline_report):
    path = reduced_roster(EXAMPLE, tmp_path, **SMALL)
    for mesh in (tmp_path / "meshes").glob("*.glb"):
        _translate_glb(mesh, 1e-6)
    _assert_tiny_changes(baseline_report, run_audit(path, accuracy=False).report)


# ------------------------------------------------------------------------------ nothing lost

@pytest.mark.parametrize("how", ["deleted", "directory", "garbage"])
def test_one_broken_class_is_errors_and_the_rest_is_audited(tmp_path, capsys, how):
    """End to end through the CLI: spy's mesh deleted, replaced by a directory, or garbage; exit 2,
    report.json and index.html written, every check has an error finding for spy naming
    classes.spy.mesh and the mesh relative to the roster, scout and heavy are audited."""
    path = reduced_roster(EXAMPLE, tmp_path / "r", **SMALL)
    spy = tmp_path / "r" / "meshes" / "spy.glb"
    spy.unlink()
    if how == "directory":
        spy.mkdir()
    elif how == "garbage":
        spy.write_bytes(b"glTF" + bytes(40))
    out = tmp_path / "out"
    code, stdout, err = run_cli(capsys, "audit", path, "--out", out, "--no-accuracy")
    assert code == 2
    rep = json.loads((out / "report.json").read_text())
    validate_report(rep)
    assert (out / "index.html").is_file()
    errors = [c for c in rep["checks"] if c["status"] == "error"]
    assert {c["subject"] for c in errors} == {"spy"} and {c["id"] for c in errors} == set(CHECK_IDS)
    for c in errors:
        assert c["reason"].startswith("roster.toml: classes.spy.mesh: ") and "meshes/spy.glb" in c["reason"]
        assert str(tmp_path) not in c["reason"]
    audited = {c["subject"] for c in rep["checks"] if c["id"] == "value_gradient" and c["status"] != "error"}
    assert audited == {"scout", "heavy"}
    lines = [ln for ln in err.splitlines() if ln.startswith("readkit: error:")]
    assert len(lines) == 1 and "classes.spy.mesh" in lines[0] and "Traceback" not in err


def test_missing_mesh_still_stops_a_plain_load(tmp_path):
    """load_roster's default stays strict (check_meshes=True); check_meshes=False defers the error
    to Roster.geometry(class) for that class only."""
    from readkit.inputs.roster import load_roster

    path = reduced_roster(EXAMPLE, tmp_path, classes=["scout", "spy"], views=["front"])
    (tmp_path / "meshes" / "spy.glb").unlink()
    with pytest.raises(ValueError, match=r"roster.toml: classes.spy.mesh: file not found: .*spy.glb$"):
        load_roster(path)
    roster = load_roster(path, check_meshes=False)
    assert roster.geometry("scout").faces.shape[0] > 0
    with pytest.raises(ValueError, match=r"roster.toml: classes.spy.mesh: file not found: .*spy.glb$"):
        roster.geometry("spy")
    with pytest.raises(ValueError, match=r"classes.spy.mesh: file not found"):
        roster.scene("spy", "red", "front")


def test_missing_sidecar_and_team_mesh_are_deferred_too(tmp_path):
    from readkit.inputs.roster import load_roster

    text = ROSTER.replace('labels = "node"', 'labels = "sidecar"\nsidecar = "nope.json"')
    text += '[classes.other]\nmesh = "box.glb"\nlabels = "node"\nmaterial = "cloth"\n' \
            '[classes.other.teams.blu]\nmesh = "gone.glb"\n[classes.fine]\nmesh = "box.glb"\nmaterial = "cloth"\n'
    p = write_roster(tmp_path, text)
    with pytest.raises(ValueError, match=r"classes.box.sidecar: file not found: .*nope.json"):
        load_roster(p)
    r = load_roster(p, check_meshes=False)
    with pytest.raises(ValueError, match=r"classes.box.sidecar: file not found"):
        r.geometry("box")
    with pytest.raises(ValueError, match=r"classes.other.teams.blu.mesh: file not found: .*gone.glb"):
        r.geometry("other", "red")
    assert r.geometry("fine").faces.shape[0] > 0


def test_interrupted_audit_cli_keeps_the_old_report_and_says_so(tmp_path, capsys, monkeypatch):
    """Ctrl-C during rendering: exit 130, "interrupted" on stderr, both old files byte-identical,
    no temporary file left in the output folder."""
    import reference_shading.render as render_mod

    path = write_roster(tmp_path)
    out = tmp_path / "out"
    assert run_cli(capsys, "audit", path, "--out", out, "--only", "value_gradient", "--no-accuracy")[0] in (0, 1)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def interrupt(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(render_mod, "render", interrupt)
    code, _, err = run_cli(capsys, "audit", path, "--out", out, "--only", "value_gradient", "--no-accuracy")
    assert code == 130 and "interrupted" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_interrupted_render_cli_keeps_the_old_files(tmp_path, capsys, monkeypatch):
    """readkit render: every file is written to a temporary and replaced only when all are
    written, so Ctrl-C while writing leaves the previous output whole."""
    import reference_shading.aov_io as aov_io

    scene = tmp_path / "s.toml"
    scene.write_text(SCENE + '[output]\naovs = ["normal", "ndotl"]\n')
    out = tmp_path / "out"
    assert run_cli(capsys, "render", scene, "--out", out)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert len(before) >= 4
    calls = {"n": 0}
    real = aov_io._save_png

    def save_then_interrupt(path, array):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        real(path, array)
    monkeypatch.setattr(aov_io, "_save_png", save_then_interrupt)
    scene.write_text(SCENE.replace("#808080", "#FF0000") + '[output]\naovs = ["normal", "ndotl"]\n')
    code, _, err = run_cli(capsys, "render", scene, "--out", out)
    assert code == 130 and "interrupted" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
