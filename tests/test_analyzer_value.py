"""value_gradient: known gradients give the expected sign, ordering and magnitude; hard inputs stay finite."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from assets import FLAT, HARD_FRAMES, NOTHING_TO_MEASURE, assert_finding_contract, hard_frame
from readkit.analyzers import value_gradient as vg
from readkit.analyzers.base import Frame, Inputs
from readkit.analyzers.bands import body_bands, height_bands

# sRGB matrix of readkit.colour's module doc (IEC 61966-2-1), written out here.


def cam16_J(rgb):
    """J' of a linear RGB colour by the independent CAM16-UCS path of tests/cam16_reference.py."""
    from cam16_reference import cam16ucs

    return float(cam16ucs(rgb)[0])


def figure(rows_grey, H=96, W=96, x0=38, x1=58):
    """A rectangle figure; rows_grey maps row -> linear grey level."""
    rgb = np.zeros((H, W, 3))
    alpha = np.zeros((H, W))
    for r, g in rows_grey.items():
        rgb[r, x0:x1] = g
        alpha[r, x0:x1] = 1.0
    return Frame(rgb=rgb, alpha=alpha, source="image")


# Figure on rows 8..87 (80 rows). Height fraction of row r: (87.5 - r) / 80, so by hand:
# feet rows 78..87, legs 52..77, waist 44..51, chest 24..43, head 8..23.
FEET, LEGS, WAIST, CHEST, HEAD = range(78, 88), range(52, 78), range(44, 52), range(24, 44), range(8, 24)


def banded(feet, legs, waist, chest, head, x1=58):
    d = {}
    for rows, g in ((FEET, feet), (LEGS, legs), (WAIST, waist), (CHEST, chest), (HEAD, head)):
        for r in rows:
            d[r] = g
    return figure(d, x1=x1)


def run1(frame, space="cam16ucs"):
    inp = Inputs(frames={("scout", "red", "front"): frame}, settings={"colour_space": space})
    (m,) = vg.run(inp, vg.THRESHOLDS)
    return m


def test_height_bands_match_hand_rows():
    f = banded(0.1, 0.2, 0.3, 0.4, 0.5)
    b = height_bands(f.mask)
    for name, rows in (("feet", FEET), ("legs", LEGS), ("waist", WAIST), ("chest", CHEST), ("head", HEAD)):
        got = sorted(set(np.nonzero(b[name])[0]))
        assert got == list(rows), name


def test_dark_feet_light_chest_passes_with_known_difference():
    f = banded(0.02, 0.06, 0.12, 0.35, 0.2)
    m = run1(f)
    expect = cam16_J([0.35] * 3) - cam16_J([0.02] * 3)
    assert m.value == pytest.approx(expect, abs=1e-6)
    assert m.status == "pass"
    assert m.unit == "ΔJ' CAM16-UCS"
    assert m.details["method"] == "height"
    # ties within bands: ρ = Pearson correlation of average ranks (second formula)
    from scipy.stats import rankdata
    rows = list(FEET) + list(LEGS) + list(WAIST) + list(CHEST)
    h = [(87.5 - r) / 80 for r in rows]
    g = [0.02] * 10 + [0.06] * 26 + [0.12] * 8 + [0.35] * 20
    assert m.details["spearman_rho"] == pytest.approx(np.corrcoef(rankdata(h), rankdata(g))[0, 1], abs=1e-9)
    assert m.details["spearman_rho"] > 0.9
    assert m.details["bands"]["legs"]["mean"] == pytest.approx(cam16_J([0.06] * 3), abs=1e-6)
    assert m.details["bands"]["chest"]["std"] == pytest.approx(0.0, abs=1e-9)
    assert m.accuracy == pytest.approx(0.0, abs=1e-9)
    plot, table, overlay = m.evidence
    x, y = plot.x, plot.y
    # the plot marks the bands feet to head, meeting halfway between their median heights
    assert [sp[2] for sp in plot.spans] == ["feet", "legs", "waist", "chest", "head"]
    assert plot.spans[0][0] == 0.0 and plot.spans[-1][1] == 1.0
    assert all(a[1] == b[0] for a, b in zip(plot.spans[:-1], plot.spans[1:]))
    # the overlay: each band's own pixels, written with its mean J', the chest outlined
    bands = height_bands(f.mask)
    assert overlay.outline == "chest" and [r[0] for r in overlay.regions] == [sp[2] for sp in plot.spans]
    for name, mask, text in overlay.regions:
        assert np.array_equal(mask, bands[name]) and text == f"{m.details['bands'][name]['mean']:.0f}"
    assert len(x) == 80 and x[0] < x[-1]                              # feet first
    assert y[0] == pytest.approx(cam16_J([0.02] * 3), abs=1e-6)
    legs = dict((r[0], r) for r in table.rows)["legs"]          # the per-band table says the same
    assert legs == ("legs", str(m.details["bands"]["legs"]["n"]), f"{cam16_J([0.06] * 3):.1f}", "0.0")


def test_strict_row_gradient_has_rho_one():
    f = figure({r: 0.5 * (88 - r) / 80 for r in range(8, 88)})   # darker with each row down
    m = run1(f)
    assert m.details["spearman_rho"] == pytest.approx(1.0, abs=1e-12)
    assert m.value > 8 and m.status == "pass"


def test_inverted_figure_fails_with_negative_sign():
    f = banded(0.35, 0.12, 0.06, 0.02, 0.2)
    m = run1(f)
    assert m.value == pytest.approx(cam16_J([0.02] * 3) - cam16_J([0.35] * 3), abs=1e-6)
    assert m.value < 0 and m.status == "fail"
    assert m.details["spearman_rho"] < -0.9
    assert "chest minus feet" in m.reason


def test_small_gradient_warns():
    # 0.10 vs 0.12 grey: a few J' apart, between poor 0 and good 8
    f = banded(0.10, 0.11, 0.11, 0.12, 0.1)
    m = run1(f)
    d = cam16_J([0.12] * 3) - cam16_J([0.10] * 3)
    assert 0 < d < 8
    assert m.value == pytest.approx(d, abs=1e-6) and m.status == "warn"


def test_labels_are_used_and_said():
    f = banded(0.02, 0.06, 0.12, 0.35, 0.2)
    labels = np.full(f.alpha.shape, -1)
    names = ["boot_l", "trousers", "belt", "shirt", "face"]
    for i, rows in enumerate((FEET, LEGS, WAIST, CHEST, HEAD)):
        for r in rows:
            labels[r, 38:58] = i
    # the labels put the belt colour into "chest" to prove the labels, not heights, decide
    roles = {"feet": ["boot_l"], "legs": ["trousers"], "waist": [], "chest": ["shirt", "belt"], "head": ["face"]}
    f.labels, f.label_names, f.roles = labels, names, roles
    m = run1(f)
    assert m.details["method"] == "labels"
    chest = (len(CHEST) * cam16_J([0.35] * 3) + len(WAIST) * cam16_J([0.12] * 3)) / (len(CHEST) + len(WAIST))
    assert m.value == pytest.approx(chest - cam16_J([0.02] * 3), abs=1e-6)
    assert m.details["bands"]["waist"]["n"] == 0


def test_labels_without_feet_fall_back_to_height():
    f = banded(0.02, 0.06, 0.12, 0.35, 0.2)
    f.labels = np.where(f.mask, 0, -1)
    f.label_names = ["body"]
    m = run1(f)
    assert m.details["method"] == "height" and "height bands" in m.details["note"]


def test_oklab_unit_names_space():
    m = run1(banded(0.02, 0.06, 0.12, 0.35, 0.2), "oklab")
    # Oklab L of a grey g is cbrt(g) (x100) for the D65 white: hand formula
    assert m.value == pytest.approx(100 * (0.35 ** (1 / 3) - 0.02 ** (1 / 3)), abs=0.05)
    assert "Oklab" in m.unit


@pytest.mark.parametrize("source", ["render", "image"])
@pytest.mark.parametrize("name", sorted(HARD_FRAMES))
def test_hard_frames(name, source):
    """The shared hard frames, with part labels and (image) with height bands: the finding
    contract holds; a flat figure has no gradient and no rank correlation; too little figure
    (or no feet band, two rows tall) is incomplete."""
    (m,) = assert_finding_contract([run1(hard_frame(name, source))])
    if name in FLAT:
        assert m.value == pytest.approx(0.0, abs=1e-9) and m.details["spearman_rho"] is None
    if name in NOTHING_TO_MEASURE + ("two_rows",):
        assert m.status == "incomplete"


def test_nan_pixels_are_left_out():
    """NaN colour inside the figure and a NaN coverage pixel outside: the rest gives the known value."""
    f = banded(0.02, 0.06, 0.12, 0.35, 0.2)
    f.rgb[30:40, 40:50] = np.nan
    f.alpha[0, 0] = np.nan
    (m,) = assert_finding_contract([run1(f)])
    assert m.value == pytest.approx(cam16_J([0.35] * 3) - cam16_J([0.02] * 3), abs=1e-6)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=5, max_size=5), st.integers(40, 90))
def test_property_scaling_order_and_sign(greys, x1):
    """Sign of chest minus feet follows the grey order; ρ in [-1,1]; the value does not depend on width."""
    f = banded(*greys)
    m = run1(f)
    assert math.isfinite(m.value)
    if greys[3] > greys[0] + 1e-6:
        assert m.value > 0
    elif greys[3] < greys[0] - 1e-6:
        assert m.value < 0
    rho = m.details["spearman_rho"]
    assert rho is None or -1.0 - 1e-9 <= rho <= 1.0 + 1e-9
    assert body_bands(f).method == "height"
    assert run1(banded(*greys, x1=x1)).value == pytest.approx(m.value, abs=1e-9)


def test_half_resolution_box_means_by_hand():
    from readkit.analyzers.bands import half_resolution

    rgb = np.arange(5 * 4 * 3, dtype=float).reshape(5, 4, 3)        # odd height: last row dropped
    labels = np.arange(20).reshape(5, 4)
    f = Frame(rgb=rgb, alpha=np.ones((5, 4)), labels=labels, label_names=[str(i) for i in range(20)],
              aovs={"ndotl": np.ones((5, 4, 1)) * 0.5})
    h = half_resolution(f)
    assert h.rgb.shape == (2, 2, 3) and h.labels.shape == (2, 2)
    # top-left block: pixels (0,0),(0,1),(1,0),(1,1) have red 0, 3, 12, 15 -> mean 7.5
    # block (1,1): rows 2-3, cols 2-3; blue = (4r + c) * 3 + 2 -> 32, 35, 44, 47 -> mean 39.5
    assert h.rgb[0, 0, 0] == 7.5 and h.rgb[1, 1, 2] == 39.5
    assert h.labels.tolist() == [[0, 2], [8, 10]]                 # nearest: the top-left pixel of each block
    assert h.aovs["ndotl"].shape == (2, 2, 1) and np.all(h.aovs["ndotl"] == 0.5)
    assert half_resolution(Frame(rgb=np.zeros((1, 5, 3)), alpha=np.ones((1, 5)))) is None


def test_weapon_joins_chest_when_asked():
    f = banded(0.02, 0.06, 0.12, 0.35, 0.2)
    labels = np.full(f.alpha.shape, -1)
    for i, rows in enumerate((FEET, LEGS, WAIST, CHEST, HEAD)):
        for r in rows:
            labels[r, 38:58] = i
    labels[60:70, 40:44] = 5                                        # a weapon held low, at the legs
    f.labels, f.label_names = labels, ["feet", "legs", "waist", "chest", "head", "rifle"]
    f.roles = {"weapon": ["rifle"]}
    plain, joined = body_bands(f), body_bands(f, chest_includes_weapon=True)
    assert plain.method == "labels" and plain.counts["chest"] == 20 * 20
    assert joined.counts["chest"] == 20 * 20 + 40 and joined.weapon.sum() == 40
    assert not np.any(plain.masks["legs"] & joined.weapon)          # the weapon label is not "legs"
