"""Colour measured under stated viewing conditions (readkit.colour.ViewingConditions, the roster's
[viewing] table): the conditions reach CAM16-UCS, the team pair RED #B8383B / BLU #5885A2 matches an
independent colour-science computation under the same conditions, and the threshold scale factor
the docstring states is what the conditions do."""
import pickle

import numpy as np
import pytest
from cam16_reference import AVERAGE, DIM, cam16ucs, srgb8_to_linear

from readkit.analyzers.base import Inputs
from readkit.colour import DEFAULT_VIEWING, Space, ViewingConditions, delta_e, space_key, to_perceptual
from readkit.inputs.roster import load_roster
from assets import mini_roster, write_roster

RED, BLU = srgb8_to_linear("#B8383B"), srgb8_to_linear("#5885A2")


def test_default_conditions_are_a_dim_room_at_the_srgb_display():
    v = DEFAULT_VIEWING
    assert (v.white_cd_m2, v.background, v.surround) == (80.0, 20.0, "dim")
    assert v.adapting_cd_m2 == pytest.approx(16.0)          # L_A = L_W · Y_b / 100


def test_team_pair_against_colour_science_under_the_same_conditions():
    ref = cam16ucs(np.stack([RED, BLU]), L_A=16.0, Y_b=20.0, surround=DIM)
    ours = to_perceptual(np.stack([RED, BLU]))
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9)
    assert float(delta_e(ours[0], ours[1])) == pytest.approx(50.94, abs=0.01)
    # a bright monitor in a lit room, given explicitly, is another measurement
    bright = Space("cam16ucs", ViewingConditions(white_cd_m2=250.0, background=20.0, surround="average"))
    ref_b = cam16ucs(np.stack([RED, BLU]), L_A=50.0, Y_b=20.0, surround=AVERAGE)
    np.testing.assert_allclose(to_perceptual(np.stack([RED, BLU]), bright), ref_b, rtol=1e-9, atol=1e-9)
    assert abs(float(delta_e(ref_b[0], ref_b[1])) - 50.94) > 3.0


def test_threshold_scale_factor_against_the_old_conditions():
    # the ΔE and ΔJ' thresholds were scaled by 0.907 when the default moved from L_A 64 / average
    rng = np.random.default_rng(0)
    a = rng.random((20000, 3)) ** 2.2
    b = np.clip(a + rng.normal(0.0, 0.05, a.shape), 0.0, 1.0)
    new = delta_e(to_perceptual(a), to_perceptual(b))
    old = delta_e(cam16ucs(a, 64.0, 20.0, AVERAGE), cam16ucs(b, 64.0, 20.0, AVERAGE))
    ok = old > 1.0
    assert np.median(new[ok] / old[ok]) == pytest.approx(0.907, abs=0.002)


def test_space_is_its_name_and_keeps_its_conditions():
    v = ViewingConditions(white_cd_m2=200.0)
    s = Space("cam16ucs", v)
    assert s == "cam16ucs" and str(s) == "cam16ucs" and s.viewing is v
    assert space_key(s) != space_key("cam16ucs") and space_key(Space("oklab", v)) == space_key("oklab")
    back = pickle.loads(pickle.dumps(s))
    assert back.viewing == v and back == "cam16ucs"
    inputs = Inputs(settings={"colour_space": "cam16ucs", "viewing": v.to_dict()})
    assert inputs.colour_space.viewing == v


def with_viewing(folder, toml: str):
    return write_roster(folder, mini_roster(thresholds=f"[viewing]\n{toml}\n"))


@pytest.mark.parametrize("toml, key", [
    ("white_cd_m2 = -5", "viewing.white_cd_m2"), ("background = 0", "viewing.background"),
    ('surround = "bright"', "viewing.surround"), ("adapting = 16", "viewing"),
])
def test_bad_viewing_table_names_the_key(tmp_path, toml, key):
    path = with_viewing(tmp_path, toml)
    with pytest.raises(ValueError, match=r"roster\.toml: " + key.replace(".", r"\.")):
        load_roster(path)


def test_roster_viewing_reaches_the_report_settings(tmp_path):
    path = with_viewing(tmp_path, 'white_cd_m2 = 200\nsurround = "average"')
    roster = load_roster(path)
    assert roster.viewing == ViewingConditions(white_cd_m2=200.0, background=20.0, surround="average")
    assert roster.settings()["viewing"]["adapting_cd_m2"] == pytest.approx(40.0)
