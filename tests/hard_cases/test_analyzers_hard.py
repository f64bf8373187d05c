"""Hard cases for every analyzer at once: the shared hard frames (assets.HARD_FRAMES: black,
white, grey, HDR, NaN pixels, one pixel, nothing covered, two rows tall, one pixel wide),
arbitrary frames from hypothesis, identical teams, a roster of one class, no frames at all.
Each finding is a finite value with a score in [0, 100], or "incomplete" with a reason; details
are strict JSON; nothing raises.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from assets import FLAT, HARD_FRAMES, assert_finding_contract, nonempty
from readkit.analyzers import all_analyzers
from readkit.analyzers.base import Frame, Inputs
from readkit.analyzers.silhouette import silhouette_distance

ANALYZERS = nonempty(all_analyzers(), "registered analyzers")
ROLES = {"feet": ["feet"], "legs": ["legs"], "waist": ["waist"], "chest": ["chest"], "weapon": ["weapon"],
         "head": ["head"]}
NAMES = ["feet", "legs", "waist", "chest", "weapon", "head"]


def run_all(inputs: Inputs):
    out = {}
    for cid, a in ANALYZERS.items():
        res = a.run(inputs, a.thresholds)
        assert_finding_contract(res)
        out[cid] = res
    return out


def figure_frame(h, w, rgb, alpha_mask, labels=True, source="image"):
    """A frame: rgb (3,) or (h,w,3); alpha 1 inside alpha_mask; labels in height bands top->bottom
    head, chest, waist, legs, feet (weapon = the rightmost column of the chest band)."""
    rgb = np.broadcast_to(np.asarray(rgb, np.float32), (h, w, 3)).copy()
    alpha = alpha_mask.astype(np.float32)
    lab = None
    if labels:
        rows = np.linspace(0, 5, h, endpoint=False).astype(int)     # 0 head .. 4 feet
        order = [NAMES.index(n) for n in ("head", "chest", "waist", "legs", "feet")]
        lab = np.tile(np.array(order)[rows][:, None], (1, w))
        lab[rows == 1, -1] = NAMES.index("weapon")
        lab = np.where(alpha_mask, lab, -1)
    return Frame(rgb=rgb, alpha=alpha, labels=lab, label_names=list(NAMES) if labels else [],
                 roles=dict(ROLES) if labels else {}, source=source)


def inputs_of(frames_by_class_team, sizes=(32,), teams=("red", "blu")):
    frames = {(c, t, "front"): f for (c, t), f in frames_by_class_team.items()}
    sil = {}
    for (c, t), f in frames_by_class_team.items():
        if t == teams[0]:
            for s in sizes:
                sil[(c, "front", s)] = np.asarray(f.alpha) >= 0.5
    return Inputs(frames=frames, silhouettes=sil, teams=list(teams), settings={"colour_space": "cam16ucs"})


colour = st.tuples(*[st.floats(0.0, 10.0, allow_nan=False)] * 3)     # HDR up to 10


@st.composite
def frames(draw):
    h = draw(st.integers(1, 24))
    w = draw(st.integers(1, 24))
    kind = draw(st.sampled_from(["full", "empty", "one_pixel", "random", "two_rows"]))
    if kind == "full":
        m = np.ones((h, w), bool)
    elif kind == "empty":
        m = np.zeros((h, w), bool)
    elif kind == "one_pixel":
        m = np.zeros((h, w), bool)
        m[draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))] = True
    elif kind == "two_rows":
        m = np.zeros((h, w), bool)
        m[: min(2, h), :] = True
    else:
        seed = draw(st.integers(0, 2 ** 16))
        m = np.random.default_rng(seed).random((h, w)) < 0.5
    rgb = draw(st.one_of(st.sampled_from([(0, 0, 0), (1, 1, 1), (0.2, 0.2, 0.2), (5.0, 5.0, 5.0)]), colour))
    f = figure_frame(h, w, rgb, m, labels=draw(st.booleans()))
    if draw(st.booleans()) and m.any():         # a NaN pixel inside
        ys, xs = np.nonzero(m)
        f.rgb[ys[0], xs[0]] = np.nan
    return f


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(a_red=frames(), a_blu=frames(), b_red=frames(), same_b=st.booleans())
def test_every_analyzer_on_arbitrary_frames(a_red, a_blu, b_red, same_b):
    """Two classes x two teams of arbitrary frames (any size 1..24 px, empty, one pixel, two rows
    tall, black/white/grey/HDR, NaN pixels, with and without labels): the finding contract holds."""
    b_blu = b_red if same_b else a_blu
    run_all(inputs_of({("a", "red"): a_red, ("a", "blu"): a_blu, ("b", "red"): b_red, ("b", "blu"): b_blu}))


@pytest.mark.parametrize("name", sorted(HARD_FRAMES))
def test_every_analyzer_on_the_hard_frames(name):
    """Each shared hard frame on both teams of one class: the finding contract holds for every
    analyzer; for a flat achromatic figure (black, white, grey, HDR) team separation is exactly 0
    (fail) or incomplete."""
    f = HARD_FRAMES[name]()
    res = run_all(inputs_of({("a", "red"): f, ("a", "blu"): f}))
    if name in FLAT:
        main = [x for x in res["team_separation"] if x.subject == "a" and x.team == "red|blu"]
        assert main and all(x.status == "incomplete" or (x.value == pytest.approx(0.0, abs=1e-9) and x.status == "fail")
                            for x in main)


def test_identical_teams_fail_team_separation():
    """Identical team colours (a saturated red on both): delta E exactly 0, status fail."""
    m = np.zeros((32, 16), bool)
    m[2:30, 4:12] = True
    f = figure_frame(32, 16, (0.5, 0.05, 0.04), m)
    res = run_all(inputs_of({("a", "red"): f, ("a", "blu"): f}))
    main = [x for x in res["team_separation"] if x.subject == "a" and x.team == "red|blu"][0]
    assert main.value == pytest.approx(0.0, abs=1e-9) and main.status == "fail"


def test_roster_of_one_class():
    """One class: the pairwise silhouette check has no pair -> incomplete with a reason (not a pass)."""
    m = np.zeros((32, 16), bool)
    m[2:30, 4:12] = True
    res = run_all(inputs_of({("a", "red"): figure_frame(32, 16, (0.5, 0.1, 0.1), m),
                             ("a", "blu"): figure_frame(32, 16, (0.1, 0.1, 0.5), m)}))
    sil = nonempty(res["silhouette_distinctiveness"], "silhouette findings")
    assert all(x.status == "incomplete" and x.reason for x in sil)


def test_one_pixel_and_empty_silhouettes_distance():
    """silhouette_distance: one pixel vs itself 0, one pixel vs a bar finite in [0, 1]; empty raises
    a ValueError with a message (documented contract, ANALYZERS.md §2)."""
    one = np.zeros((8, 8), bool)
    one[3, 3] = True
    bar = np.zeros((8, 8), bool)
    bar[:, 3] = True
    assert silhouette_distance(one, one) == pytest.approx(0.0, abs=1e-9)
    d = silhouette_distance(one, bar)
    assert np.isfinite(d) and 0.0 <= d <= 1.0
    with pytest.raises(ValueError, match=r"\S"):
        silhouette_distance(np.zeros((8, 8), bool), bar)


def test_no_frames_at_all():
    """An audit where every class failed to render: no analyzer raises; what they return is
    incomplete (per-class analyzers return nothing: the audit adds the classes' error findings)."""
    found = 0
    for cid, a in ANALYZERS.items():
        res = a.run(Inputs(), a.thresholds)
        assert_finding_contract(res, allow_none=True)
        assert all(m.status == "incomplete" for m in res), cid
        found += len(res)
    assert found, "no analyzer said anything about the empty audit: the statuses above were never checked"
