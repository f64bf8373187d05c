"""Images without alpha (screenshots, concept art): the figure comes from a declared mask or a keyed
background colour, never the whole rectangle; without either its checks are incomplete."""
from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from readkit.audit import run_audit
from readkit.inputs.image_manifest import BACKGROUND_TOLERANCE, NoFigure, load_image_manifest
from readkit.report.json_report import validate_report

GREY = (128, 128, 128)


def figure(h=64, w=40, top=6, margin=8) -> np.ndarray:
    """A bool figure: a box body and a round head, away from the borders."""
    yy, xx = np.mgrid[:h, :w]
    body = (yy >= top + 14) & (yy < h - margin) & (xx >= 10) & (xx < w - 10)
    head = (yy - (top + 7)) ** 2 + (xx - w / 2) ** 2 <= 36
    return body | head


def rgb_image(path, fig, colour, background=GREY, noise=0):
    img = np.empty(fig.shape + (3,), np.uint8)
    img[:] = background
    img[fig] = colour
    if noise:
        rng = np.random.default_rng(0)
        img = np.clip(img.astype(int) + rng.integers(-noise, noise + 1, img.shape), 0, 255).astype(np.uint8)
    Image.fromarray(img, "RGB").save(path)


def manifest(tmp_path, extra_red="", extra_blu=""):
    fig = figure()
    rgb_image(tmp_path / "red.png", fig, (184, 56, 59), noise=3)
    rgb_image(tmp_path / "blu.png", fig, (88, 133, 162), noise=3)
    Image.fromarray(fig.astype(np.uint8) * 255, "L").save(tmp_path / "mask.png")
    path = tmp_path / "manifest.toml"
    path.write_text(f'name = "shots"\n[[images]]\nclass = "scout"\nteam = "red"\nimage = "red.png"\n{extra_red}\n'
                    f'[[images]]\nclass = "scout"\nteam = "blu"\nimage = "blu.png"\n{extra_blu}\n', encoding="utf-8")
    return path, fig


def test_an_rgb_image_without_mask_or_background_has_no_figure(tmp_path):
    path, _ = manifest(tmp_path)
    _, entries = load_image_manifest(path)
    with pytest.raises(NoFigure, match="no alpha channel"):
        entries[0].frame()
    report = run_audit(path).report
    validate_report(report)
    mine = [c for c in report["checks"] if c["subject"] == "scout"]
    assert mine and {c["status"] for c in mine} == {"incomplete"}
    assert all("no alpha channel" in c["reason"] for c in mine)
    assert {d["id"] for d in report["diagnostics"]} == {"no_alpha"}


def test_a_keyed_background_and_a_mask_give_the_drawn_figure(tmp_path):
    path, fig = manifest(tmp_path, 'background = "#808080"', 'mask = "mask.png"')
    _, (red, blu) = load_image_manifest(path)
    assert np.array_equal(red.frame().mask, fig)       # noise of ±3 levels stays inside the tolerance
    assert np.array_equal(blu.frame().mask, fig)
    assert BACKGROUND_TOLERANCE >= 3
    report = run_audit(path).report
    team = [c for c in report["checks"] if c["id"] == "team_separation" and c["subject"] == "scout"]
    assert team and all(c["status"] != "incomplete" for c in team if c["team"] == "red|blu")
    assert report["diagnostics"] == []


def test_a_figure_cut_by_the_border_is_a_warning(tmp_path):
    fig = figure(margin=0)                               # the body runs into the bottom edge
    rgb_image(tmp_path / "red.png", fig, (184, 56, 59))
    path = tmp_path / "manifest.toml"
    path.write_text('[[images]]\nclass = "scout"\nteam = "red"\nimage = "red.png"\nbackground = "#808080"\n',
                    encoding="utf-8")
    report = run_audit(path).report
    (d,) = report["diagnostics"]
    assert d["id"] == "figure_at_border" and d["evidence"]["edges"] == ["bottom"] and d["severity"] == "warning"


@pytest.mark.parametrize("extra, message", [
    ('mask = "nope.png"', r"images\[0\]\.mask: file not found"),
    ('background = "grey"', r"images\[0\]\.background: expected a colour"),
    ('background = [0.5, 0.5, 0.5]', r"images\[0\]\.background: expected \"#RRGGBB\""),
])
def test_bad_mask_and_background_keys_name_the_key(tmp_path, extra, message):
    path, _ = manifest(tmp_path, extra)
    with pytest.raises(ValueError, match=message):
        load_image_manifest(path)
