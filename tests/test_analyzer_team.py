"""team_separation (ANALYZERS.md §1): expected colours computed here with colour-science directly."""
from __future__ import annotations

import colour
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assets import FLAT, HARD_FRAMES, assert_finding_contract, srgb_hex
from cam16_reference import cam16ucs                   # the independent CAM16-UCS path
from readkit.analyzers.base import Frame, Inputs
from readkit.analyzers.team import ANALYZER, downsample_frame

# sRGB (IEC 61966-2-1) linear RGB -> XYZ, the 4-decimal matrix; white = its row sums.
M = np.array([[0.4124, 0.3576, 0.1805],
              [0.2126, 0.7152, 0.0722],
              [0.0193, 0.1192, 0.9505]])
TF2_RED, TF2_BLU = "#B8383B", "#5885A2"
DEUTAN_RED, DEUTAN_GREEN = "#D0442C", "#5C9018"     # found by search: ΔE ≈ 89 normally, ≈ 0.1 for deutans


def lin(hex_colour: str) -> np.ndarray:
    return np.array(srgb_hex(hex_colour))


def de_cam16(a_lin, b_lin) -> float:
    return float(np.linalg.norm(cam16ucs(a_lin) - cam16ucs(b_lin)))


def machado(rgb_lin, name, severity):
    return np.clip(colour.matrix_cvd_Machado2009(name, severity) @ np.asarray(rgb_lin, float), 0.0, 1.0)


def flat(rgb_lin, n=12, alpha=None) -> Frame:
    rgb = np.broadcast_to(np.asarray(rgb_lin, float), (n, n, 3)).copy()
    return Frame(rgb=rgb, alpha=np.ones((n, n)) if alpha is None else alpha)


def run(frames, **kw):
    res = ANALYZER.run(Inputs(frames=frames, **kw), ANALYZER.thresholds)
    return {(m.subject, m.team, m.view): m for m in res}


def pair(a_hex, b_hex, cls="scout", view="front"):
    return {(cls, "red", view): flat(lin(a_hex)), (cls, "blu", view): flat(lin(b_hex))}


def test_known_delta_e_of_two_flat_frames():
    a, b = "#C86432", "#3C6EA0"
    expected = de_cam16(lin(a), lin(b))
    by = run(pair(a, b))
    m = by[("scout", "red|blu", "front")]
    assert m.check == "team_separation"
    assert m.value == pytest.approx(expected, rel=1e-6)
    assert m.details["per_pixel"]["mean"] == pytest.approx(expected, rel=1e-6)
    assert m.unit == "ΔE CAM16-UCS"
    assert m.status == "pass"
    # grayscale: J' of the luminance-only colours, Y = second row of M
    ja = cam16ucs(M[1] @ lin(a) * np.ones(3))[0]
    jb = cam16ucs(M[1] @ lin(b) * np.ones(3))[0]
    assert m.details["grayscale_delta_j"] == pytest.approx(abs(ja - jb), abs=1e-5)
    # flat frames: half resolution changes nothing
    assert m.accuracy == pytest.approx(0.0, abs=1e-6)


def test_identical_teams_fail():
    by = run(pair(TF2_RED, TF2_RED))
    m = by[("scout", "red|blu", "front")]
    assert m.value == 0.0 and m.status == "fail"
    assert "whole character" in m.details["region"]
    assert m.reason
    assert by[("scout", "red|blu:cvd", "front")].status == "fail"
    assert by[("scout", "red|blu:warm_cool", "front")].status != "pass"


def test_red_green_pair_passes_normally_and_fails_for_deuteranopes():
    r, g = lin(DEUTAN_RED), lin(DEUTAN_GREEN)
    normal = de_cam16(r, g)
    deutan = de_cam16(machado(r, "Deuteranomaly", 1.0), machado(g, "Deuteranomaly", 1.0))
    assert normal > 16 and deutan < 4                       # the pair is what the test claims
    by = run(pair(DEUTAN_RED, DEUTAN_GREEN))
    main = by[("scout", "red|blu", "front")]
    cvd = by[("scout", "red|blu:cvd", "front")]
    assert main.status == "pass" and main.value == pytest.approx(normal, rel=1e-6)
    assert main.details["cvd_delta_e"]["deutan_1.0"] == pytest.approx(deutan, abs=1e-5)
    assert cvd.status == "fail"
    assert cvd.value == pytest.approx(deutan, abs=1e-6)
    assert cvd.details["cvd_worst"] == "deutan_1.0"
    assert "deutan" in cvd.reason
    partial = de_cam16(machado(r, "Deuteranomaly", 0.6), machado(g, "Deuteranomaly", 0.6))
    assert main.details["cvd_delta_e"]["deutan_0.6"] == pytest.approx(partial, abs=1e-5)


def test_tf2_red_and_blu_pass_with_red_warm():
    by = run(pair(TF2_RED, TF2_BLU))
    main = by[("scout", "red|blu", "front")]
    wc = by[("scout", "red|blu:warm_cool", "front")]
    assert main.status == "pass"
    assert main.value == pytest.approx(de_cam16(lin(TF2_RED), lin(TF2_BLU)), rel=1e-6)
    assert by[("scout", "red|blu:cvd", "front")].status == "pass"
    assert wc.status == "pass" and wc.value > 0.5
    assert main.details["warm_reads_warm"] is True and main.details["cool_reads_cool"] is True
    # hue angles from the direct conversion
    for team, hx in (("red", TF2_RED), ("blu", TF2_BLU)):
        jab = cam16ucs(lin(hx))
        h = np.degrees(np.arctan2(jab[2], jab[1])) % 360
        assert main.details["hue_deg"][team] == pytest.approx(h, abs=1e-4)
    assert main.details["hue_deg"]["red"] < 60 and 180 < main.details["hue_deg"]["blu"] < 270
    gap = abs((main.details["hue_deg"]["red"] - main.details["hue_deg"]["blu"] + 180) % 360 - 180)
    assert main.details["hue_gap_deg"] == pytest.approx(gap, abs=1e-4)
    assert main.details["mean_colour_srgb"] == {"red": TF2_RED, "blu": TF2_BLU}


DECLARED = {"team_colours": {"red": list(srgb_hex(TF2_RED)), "blu": list(srgb_hex(TF2_BLU))}}


def test_swapped_teams_fail_warm_cool_against_their_declared_colours():
    by = run(pair(TF2_BLU, TF2_RED), settings=DECLARED)
    wc = by[("scout", "red|blu:warm_cool", "front")]
    assert wc.status == "fail" and wc.value < 0
    assert "warmer" in wc.reason
    assert by[("scout", "red|blu", "front")].status == "pass"       # still far apart
    roster = by[("roster", "red|blu", None)]
    assert roster.details["warm_cool_from"] == "declared team colours"
    # each team is 180°-ish of hue away from the colour it declares
    for team in ("red", "blu"):
        d = by[("roster", f"{team}:declared", None)]
        h_red = np.degrees(np.arctan2(*cam16ucs(lin(TF2_RED))[[2, 1]])) % 360
        h_blu = np.degrees(np.arctan2(*cam16ucs(lin(TF2_BLU))[[2, 1]])) % 360
        gap = abs((h_red - h_blu + 180) % 360 - 180)
        assert d.status == "fail" and d.value == pytest.approx(gap, abs=1e-4)


def test_warm_team_from_measured_hue_not_from_table_order():
    # no declared colours: the team wearing red is the warm one, whatever order the teams come in
    by = run(pair(TF2_BLU, TF2_RED))
    wc = by[("scout", "blu|red:warm_cool", "front")]
    assert wc.status == "pass" and wc.value > 0.5
    assert by[("roster", "blu|red", None)].details["warm_cool_from"] == "measured team hues"
    same = run(pair(TF2_RED, TF2_BLU), teams=["blu", "red"])
    assert ("scout", "red|blu:warm_cool", "front") in same
    assert not any(t.endswith(":declared") for _, t, _ in by if t)     # nothing declared, nothing compared


def test_declared_colours_matching_the_render_pass():
    by = run(pair(TF2_RED, TF2_BLU), settings=DECLARED)
    for team in ("red", "blu"):
        d = by[("roster", f"{team}:declared", None)]
        assert d.status == "pass" and d.value == pytest.approx(0.0, abs=1e-6)
        assert d.details["declared_srgb"] == d.details["rendered_srgb"]


def _half_skin(team_hex, skin_hex="#E0B090", n=16):
    rgb = np.zeros((n, n, 3))
    rgb[:, : n // 2] = lin(skin_hex)
    rgb[:, n // 2:] = lin(team_hex)
    labels = np.zeros((n, n), int)
    labels[:, n // 2:] = 1
    return Frame(rgb=rgb, alpha=np.ones((n, n)), labels=labels, label_names=["skin", "shirt"])


def test_team_region_excludes_shared_colours():
    expected = de_cam16(lin(TF2_RED), lin(TF2_BLU))
    frames = {("heavy", "red", "side"): _half_skin(TF2_RED), ("heavy", "blu", "side"): _half_skin(TF2_BLU)}
    m = run(frames)[("heavy", "red|blu", "side")]
    assert m.value == pytest.approx(expected, rel=1e-6)
    assert m.details["region_fraction"] == pytest.approx(0.5)
    assert m.details["per_pixel"]["mean"] == pytest.approx(expected / 2, rel=1e-6)
    assert m.details["per_pixel"]["median"] == pytest.approx(expected / 2, rel=1e-6)
    # with the role "team" on the skin label only, the region is the skin: ΔE 0
    for key in frames:
        frames[key].roles = {"team": ["skin"]}
    m = run(frames)[("heavy", "red|blu", "side")]
    assert m.details["region"] == "labels with role 'team'"
    assert m.value == pytest.approx(0.0, abs=1e-9) and m.status == "fail"


def test_thumbnails_are_used_when_given():
    frames = pair(TF2_RED, TF2_BLU)
    thumbs = {("scout", "red", "front"): flat(lin("#806060"), n=4), ("scout", "blu", "front"): flat(lin("#606080"), n=4)}
    m = run(frames, thumbnails=thumbs)[("scout", "red|blu", "front")]
    assert m.details["thumbnail"]["source"] == "Inputs.thumbnails"
    assert m.details["thumbnail"]["delta_e"] == pytest.approx(de_cam16(lin("#806060"), lin("#606080")), abs=1e-5)
    m = run(frames)[("scout", "red|blu", "front")]
    assert "downsample" in m.details["thumbnail"]["source"]
    assert m.details["thumbnail"]["size_px"] == [3, 3]


def test_malformed_thumbnail_does_not_void_the_finding():
    frames = pair(TF2_RED, TF2_BLU)
    bad = Frame(rgb=np.zeros((4, 4, 3)), alpha=np.ones((3, 3)))          # alpha does not match rgb
    thumbs = {("scout", "red", "front"): bad, ("scout", "blu", "front"): flat(lin(TF2_BLU), n=4)}
    m = run(frames, thumbnails=thumbs)[("scout", "red|blu", "front")]
    assert m.status == "pass" and m.details["thumbnail"]["delta_e"] is None


def test_downsample_frame_is_alpha_weighted():
    rgb = np.zeros((2, 2, 3))
    rgb[0, 0] = (1.0, 0.0, 0.0)
    rgb[0, 1] = (0.0, 1.0, 0.0)
    rgb[1, 0] = (0.0, 0.0, 1.0)
    rgb[1, 1] = np.nan
    alpha = np.array([[1.0, 0.5], [0.0, 1.0]])
    out = downsample_frame(Frame(rgb=rgb, alpha=alpha), 2)
    assert out.alpha.shape == (1, 1) and out.alpha[0, 0] == pytest.approx(1.5 / 4)
    assert np.allclose(out.rgb[0, 0], [1 / 1.5, 0.5 / 1.5, 0.0])


def test_roster_closest_cross_class_pair():
    frames = {}
    frames.update(pair(TF2_RED, TF2_BLU, cls="scout"))
    frames.update(pair("#C04020", "#3050C0", cls="heavy"))
    frames.update(pair("#A04060", "#B03C44", cls="spy"))     # spy's BLU is close to scout's RED
    by = run(frames)
    m = by[("roster", "red|blu", None)]
    cands = {}
    reds = {"scout": TF2_RED, "heavy": "#C04020", "spy": "#A04060"}
    blus = {"scout": TF2_BLU, "heavy": "#3050C0", "spy": "#B03C44"}
    for cr, hr in reds.items():
        for cb, hb in blus.items():
            if cr != cb:
                cands[(cr, cb)] = de_cam16(lin(hr), lin(hb))
    (cr, cb), d = min(cands.items(), key=lambda kv: kv[1])
    assert m.value == pytest.approx(d, rel=1e-6)
    assert m.details["closest_pair"]["red"] == cr and m.details["closest_pair"]["blu"] == cb
    assert m.status == "fail" and cr in m.reason and cb in m.reason
    # the spy's own pair is close too: between poor (8) and good (16) -> warn
    spy = by[("spy", "red|blu", "front")]
    assert spy.value == pytest.approx(de_cam16(lin("#A04060"), lin("#B03C44")), rel=1e-6)
    assert 8 < spy.value < 16 and spy.status == "warn"


def test_other_colour_space_is_named():
    res = ANALYZER.run(Inputs(frames=pair(TF2_RED, TF2_BLU), settings={"colour_space": "oklab"}),
                       ANALYZER.thresholds)
    main = [m for m in res if m.team == "red|blu" and m.subject == "scout"][0]
    assert main.unit == "ΔE Oklab×100"
    ok = colour.XYZ_to_Oklab(M @ lin(TF2_RED)) * 100 - colour.XYZ_to_Oklab(M @ lin(TF2_BLU)) * 100
    assert main.value == pytest.approx(float(np.linalg.norm(ok)), rel=1e-6)


@pytest.mark.parametrize("name", sorted(HARD_FRAMES))
def test_hard_frames_on_both_teams(name):
    """The same shared hard frame for both teams: the finding contract holds; identical teams are
    0 apart and fail (incomplete when nothing is covered); a flat achromatic figure has no warm or
    cool side; one class has no cross-class pair."""
    frames = {("scout", "red", "front"): HARD_FRAMES[name](), ("scout", "blu", "front"): HARD_FRAMES[name]()}
    res = assert_finding_contract(ANALYZER.run(Inputs(frames=frames), ANALYZER.thresholds))
    by = {(m.subject, m.team, m.view): m for m in res}
    main = by[("scout", "red|blu", "front")]
    if name == "transparent":
        assert main.status == "incomplete" and main.reason
    else:
        assert main.value == pytest.approx(0.0, abs=1e-9) and main.status == "fail"
    if name in FLAT:
        assert by[("scout", "red|blu:warm_cool", "front")].status == "incomplete"
    assert by[("roster", "red|blu", None)].status == "incomplete"


@pytest.mark.parametrize("case", ["gray", "one_pixel", "nan", "missing_team", "shape_mismatch"])
def test_hard_pairs(case):
    """Hard pairs of different frames: two greys, two one-pixel frames, NaN pixels, a missing team,
    frames of different sizes."""
    n = 8
    if case == "gray":
        a, b = flat(np.full(3, 0.2)), flat(np.full(3, 0.6))
    elif case == "one_pixel":
        a, b = flat(lin(TF2_RED), n=1), flat(lin(TF2_BLU), n=1)
    elif case == "nan":
        a, b = flat(lin(TF2_RED)), flat(lin(TF2_BLU))
        a.rgb[:3, :, 1] = np.nan
        b.alpha[5, 5] = np.nan
    elif case == "missing_team":
        a, b = flat(lin(TF2_RED)), None
    else:
        a, b = flat(lin(TF2_RED), n=12), flat(lin(TF2_BLU), n=n)
    frames = {("scout", "red", "front"): a}
    if b is not None:
        frames[("scout", "blu", "front")] = b
    res = assert_finding_contract(ANALYZER.run(Inputs(frames=frames), ANALYZER.thresholds))
    by = {(m.subject, m.team, m.view): m for m in res}
    main = by[("scout", "red|blu", "front")]
    if case == "gray":
        expected = de_cam16(np.full(3, 0.2), np.full(3, 0.6))
        assert main.value == pytest.approx(expected, rel=1e-6)
        assert by[("scout", "red|blu:warm_cool", "front")].status == "incomplete"
    elif case in ("one_pixel", "nan", "shape_mismatch"):
        assert main.value == pytest.approx(de_cam16(lin(TF2_RED), lin(TF2_BLU)), rel=1e-6)
        if case == "one_pixel":
            assert main.accuracy is None                                # cannot be halved: no estimate
        if case == "nan":
            assert main.details["aligned_px"] == 144 - 36 - 1
        if case == "shape_mismatch":
            assert main.details["per_pixel"] is None and "not aligned" in main.details["region"]
    else:
        assert main.status == "incomplete" and main.reason
    assert by[("roster", "red|blu", None)].status == "incomplete"    # one class: no cross-class pair


def test_no_frames_and_one_team():
    res = ANALYZER.run(Inputs(), ANALYZER.thresholds)
    assert len(res) == 1 and res[0].status == "incomplete" and res[0].subject == "roster"
    res = ANALYZER.run(Inputs(frames=pair(TF2_RED, TF2_BLU), teams=["red"]), ANALYZER.thresholds)
    assert len(res) == 1 and res[0].status == "incomplete" and "two teams" in res[0].reason


_rgb8 = st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))


@settings(max_examples=40, deadline=None)
@given(_rgb8, _rgb8)
def test_flat_pairs_match_direct_colour_science_and_swap_cleanly(c1, c2):
    h1, h2 = "#%02X%02X%02X" % c1, "#%02X%02X%02X" % c2
    frames = lambda x, y: {("a", "red", "v"): flat(lin(x), n=2), ("a", "blu", "v"): flat(lin(y), n=2)}
    fwd, rev = run(frames(h1, h2), settings=DECLARED), run(frames(h2, h1), settings=DECLARED)
    assert_finding_contract(fwd.values())
    expected = de_cam16(lin(h1), lin(h2))
    assert fwd[("a", "red|blu", "v")].value == pytest.approx(expected, rel=1e-6, abs=1e-9)
    assert rev[("a", "red|blu", "v")].value == pytest.approx(expected, rel=1e-6, abs=1e-9)
    wf, wr = fwd[("a", "red|blu:warm_cool", "v")], rev[("a", "red|blu:warm_cool", "v")]
    assert wf.status == "incomplete" or wf.value == pytest.approx(-wr.value, abs=1e-9)
    # undeclared: the warmer team leads whichever table it is in, so the two runs agree
    uf, ur = run(frames(h1, h2)), run(frames(h2, h1))
    pf = [t for _, t, _ in uf if t and t.endswith(":warm_cool")]
    pr = [t for _, t, _ in ur if t and t.endswith(":warm_cool")]
    if pf and uf[("a", pf[0], "v")].status != "incomplete":
        value = uf[("a", pf[0], "v")].value
        assert value == pytest.approx(ur[("a", pr[0], "v")].value, abs=1e-9) and value >= 0.0
        assert pf != pr or value == 0.0          # the same lead only on a tie (the given order then)


# ------------------------------------------------------------------------- the whole figure
SKIN, RED_SHIRT, RED_TROUSERS = "#E0AC8A", "#D8706A", "#5A2426"
BLU_SHIRT, BLU_TROUSERS = "#88B0CC", "#2A3A4C"


def _striped(rows, n=16, albedo=True) -> Frame:
    """A 16x16 figure of horizontal stripes: rows [(count, hex)], top to bottom; the albedo AOV equal
    to the colour (flat paint, no light) unless albedo=False (an image: the colours are all there is)."""
    rgb = np.concatenate([np.broadcast_to(lin(hx), (k, n, 3)) for k, hx in rows]).astype(float)
    return Frame(rgb=rgb, alpha=np.ones(rgb.shape[:2]), aovs={"albedo": rgb.copy()} if albedo else {})


@pytest.mark.parametrize("albedo", [True, False])
def test_blu_in_reds_shirt_is_crossed_on_that_share_of_its_figure(albedo):
    red = [(4, SKIN), (6, RED_SHIRT), (6, RED_TROUSERS)]
    blu = [(4, SKIN), (6, BLU_SHIRT), (6, BLU_TROUSERS)]
    blu_in_red_shirt = [(4, SKIN), (6, RED_SHIRT), (6, BLU_TROUSERS)]
    frames = {}
    for cls, b in (("a", blu), ("b", blu), ("c", blu_in_red_shirt)):
        frames[(cls, "red", "front")] = _striped(red, albedo=albedo)
        frames[(cls, "blu", "front")] = _striped(b, albedo=albedo)
    by = run(frames, settings=DECLARED)
    # two figures wear the salmon shirt for RED, one on both teams (c): 2 > 1.5 x 1, so c's BLU shirt
    # reads RED — 6 of its 16 rows; skin is worn on both teams by all three and reads as neither
    c = by[("c", "red|blu:crossed", "front")]
    assert c.value == pytest.approx(6 / 16) and c.status == "fail"
    assert c.details["crossed_share"] == {"red": 0.0, "blu": pytest.approx(6 / 16)}
    assert c.details["measured_on"] == ("albedo AOV" if albedo else "shaded colours")
    assert "blu c (front) wears red's colours on 38%" in c.reason
    for cls in ("a", "b"):
        assert by[(cls, "red|blu:crossed", "front")].value == 0.0
        assert by[(cls, "red|blu:crossed", "front")].status == "pass"
    # where the teams differ, c still differs a lot: ΔE alone would pass it
    assert by[("c", "red|blu", "front")].status == "pass"
    # the team share: the rows whose colour differs between the teams
    assert by[("a", "red|blu:share", "front")].value == pytest.approx(12 / 16)
    assert by[("c", "red|blu:share", "front")].value == pytest.approx(6 / 16)


def test_a_colour_both_teams_wear_reads_as_neither():
    # every class wears a green shirt on both teams (like skin or metal): it is nobody's team colour
    green = "#4C8C3C"
    frames = {}
    for cls in ("a", "b", "c"):
        frames[(cls, "red", "front")] = _striped([(4, SKIN), (6, green), (6, RED_TROUSERS)])
        frames[(cls, "blu", "front")] = _striped([(4, SKIN), (6, green), (6, BLU_TROUSERS)])
    by = run(frames, settings=DECLARED)
    for cls in ("a", "b", "c"):
        m = by[(cls, "red|blu:crossed", "front")]
        assert m.value == 0.0 and m.status == "pass"


def test_small_team_share_fails():
    # only the 2 bottom rows differ: 2/16 of the figure carries the team
    frames = {("a", "red", "front"): _striped([(14, SKIN), (2, RED_TROUSERS)]),
              ("a", "blu", "front"): _striped([(14, SKIN), (2, BLU_TROUSERS)])}
    m = run(frames, settings=DECLARED)[("a", "red|blu:share", "front")]
    assert m.value == pytest.approx(2 / 16) and m.status == "fail" and "only 12%" in m.reason


def test_identical_noisy_teams_get_the_same_warm_cool_status_in_every_view():
    # RED and BLU the same colour, each render with its own small noise: the warm/cool value is a
    # sign of noise, inside its accuracy, so no view fails it and every view says the same
    rng = np.random.default_rng(3)
    frames = {}
    for view in ("front", "three_quarter", "side", "back"):
        for team in ("red", "blu"):
            rgb = np.clip(lin(TF2_RED) + rng.normal(0.0, 0.004, (24, 24, 3)), 0.0, 1.0)
            frames[("scout", team, view)] = Frame(rgb=rgb, alpha=np.ones((24, 24)))
    by = run(frames, settings=DECLARED)
    wc = [by[("scout", "red|blu:warm_cool", v)] for v in ("front", "three_quarter", "side", "back")]
    assert {m.status for m in wc} == {"warn"}
    assert all(abs(m.value) <= m.accuracy for m in wc if m.value < 0)
    assert any(m.value < 0 for m in wc)               # the noise does flip the sign somewhere ...
    assert all("not a verdict" in m.reason for m in wc if m.value < 0)    # ... and it is said so
    assert all(by[("scout", "red|blu", v)].status == "fail" for v in ("front", "side"))
