"""The example environments (examples/environment/): RED's and BLU's bases pass team_bases and keep
an analogous palette; BLU's base painted warm fails the warmth comparison only; the grey busy world
fails the palette. (figure_ground's planted flaw — the grey BLU scout lost in the grey busy world —
needs the flawed roster's characters: tests/test_audit.py.)"""
from __future__ import annotations

import numpy as np
import pytest

from readkit.analyzers.analogous_palette import ANALYZER as PALETTE
from readkit.analyzers.base import Frame, Inputs
from readkit.analyzers.team_bases import ANALYZER as TEAM_BASES
from readkit.audit.analyze import run_analyzer
from readkit.inputs.environments import load_manifest, loaded
from reference_shading.colour import hex_to_linear

from assets import EXAMPLES

HERE = EXAMPLES / "environment"
TEAMS = ["red", "blu"]
TEAM_COLOURS = {"red": hex_to_linear("#B8383B"), "blu": hex_to_linear("#5885A2")}   # the roster's team colours


@pytest.fixture(scope="module")
def worlds():
    good = loaded(load_manifest(HERE / "environments.toml", TEAMS, "test"))
    flawed = loaded(load_manifest(HERE / "flawed.toml", TEAMS, "test"))
    assert all(e.error == "" and e.rgb.shape == (180, 320, 3) for e in [*good.values(), *flawed.values()])
    return good, flawed


def statuses(found):
    return {(m.team, m.view): m.status for m in found}


def test_the_good_bases_pass_team_bases(worlds):
    good, _ = worlds
    found = run_analyzer(TEAM_BASES, Inputs(environments=good, teams=TEAMS))
    assert statuses(found) == {("red|blu", None): "pass", ("red|blu:orthogonal", None): "pass"}
    per = found[0].details["environments"]
    assert per["red_base"]["warmth"] > 0 > per["blu_base"]["warmth"]
    assert per["blu_base"]["orthogonal"] > per["red_base"]["orthogonal"]


def test_blus_base_painted_warm_fails_the_warmth_and_keeps_its_orthogonal_forms(worlds):
    _, flawed = worlds
    found = run_analyzer(TEAM_BASES, Inputs(environments=flawed, teams=TEAMS))
    assert statuses(found) == {("red|blu", None): "fail", ("red|blu:orthogonal", None): "pass"}
    assert found[0].details["bases"] == {"red": ["red_base"], "blu": ["blu_warm"]}   # neutral: not a base


def test_only_the_grey_busy_world_scatters_the_palette(worlds):
    good, flawed = worlds
    skin = np.broadcast_to(hex_to_linear("#E0AC8A"), (32, 12, 3)).copy()   # a stand-in character: the
    figure = {("stand_in", "red", "front"): Frame(rgb=skin, alpha=np.ones((32, 12)))}   # examples' skin
    found = run_analyzer(PALETTE, Inputs(environments={**good, **flawed}, thumbnails=figure, teams=TEAMS,
                                         settings={"team_colours": TEAM_COLOURS}))
    assert statuses(found) == {("red", "red_base"): "pass", ("blu", "blu_base"): "pass",
                               ("blu", "blu_warm"): "pass", ("neutral", "grey_busy"): "fail"}
