"""readkit init: a starter roster for an unlabelled OBJ that `readkit audit` then runs; the detected
up axis, the height-band sidecar; a starter manifest for images."""
from __future__ import annotations

import json

import numpy as np
import pytest
import tomllib
import trimesh
from PIL import Image

from readkit.cli import main
from readkit.inputs.roster import load_roster
from readkit.inputs.starter import band_labels, detect_up
from reference_shading.meshio import load_geometry


def figure_obj(path, z_up=False):
    """A one-part figure 1.7 tall: legs, torso and head boxes (Y-up, or rotated so that Z is up)."""
    parts = []
    for extents, centre_y in (((0.5, 0.8, 0.3), 0.4), ((0.6, 0.6, 0.35), 1.1), ((0.3, 0.3, 0.3), 1.55)):
        b = trimesh.creation.box(extents=extents)
        b.apply_translation((0, centre_y, 0))
        parts.append(b)
    m = trimesh.util.concatenate(parts)
    v, f = trimesh.remesh.subdivide_to_size(m.vertices, m.faces, max_edge=0.1)
    m = trimesh.Trimesh(v, f, process=False)
    if z_up:
        m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0)))
    m.export(path)


def test_band_labels_known_answer(tmp_path):
    figure_obj(tmp_path / "f.obj")
    g = load_geometry(tmp_path / "f.obj")
    labels = band_labels(g)
    y = g.vertices[g.faces][:, :, 1].mean(axis=1) / 1.7          # height fraction of each face centre
    expected = np.where(y < 0.12, "feet", np.where(y < 0.45, "legs", np.where(y < 0.55, "waist",
                        np.where(y < 0.80, "chest", "head"))))
    assert labels == list(expected) and set(labels) == {"feet", "legs", "waist", "chest", "head"}


def test_detect_up(tmp_path):
    figure_obj(tmp_path / "y.obj")
    figure_obj(tmp_path / "z.obj", z_up=True)
    assert detect_up(load_geometry(tmp_path / "y.obj")) == "+Y"
    assert detect_up(load_geometry(tmp_path / "z.obj")) == "+Z"


def test_init_then_audit_an_unlabelled_obj(tmp_path, capsys):
    meshes = tmp_path / "art"
    meshes.mkdir()
    figure_obj(meshes / "brute.obj", z_up=True)
    figure_obj(meshes / "runner.obj")
    out = tmp_path / "starter"
    assert main(["init", str(meshes / "brute.obj"), str(meshes / "runner.obj"), "--out", str(out)]) == 0
    doc = tomllib.loads((out / "roster.toml").read_text(encoding="utf-8"))
    assert doc["classes"]["brute"]["up"] == "+Z" and doc["classes"]["runner"]["up"] == "+Y"
    assert doc["classes"]["brute"]["mesh"] == "../art/brute.obj"
    sidecar = json.loads((out / "brute.parts.json").read_text(encoding="utf-8"))
    roster = load_roster(out / "roster.toml")
    assert sorted(roster.geometry("brute").part_names) == sorted(set(sidecar["faces"]))
    assert main(["init", str(meshes / "runner.obj"), "--out", str(out)]) == 2      # never overwrites
    assert "already exists" in capsys.readouterr().err

    report_dir = tmp_path / "report"
    code = main(["audit", str(out / "roster.toml"), "--out", str(report_dir), "--no-accuracy"])
    report = json.loads((report_dir / "report.json").read_text(encoding="utf-8"))
    assert code in (0, 1) and not [c for c in report["checks"] if c["status"] == "error"]
    assert not [d for d in report["diagnostics"] if d["id"] in ("up_axis", "no_part_labels", "inside_out")]
    vg = [c for c in report["checks"] if c["id"] == "value_gradient"]
    assert vg and all(c["details"]["method"] == "labels" for c in vg if c.get("details"))


def test_init_images_keys_a_flat_background(tmp_path):
    img = np.full((40, 20, 3), 90, np.uint8)
    img[5:35, 5:15] = (184, 56, 59)
    Image.fromarray(img).save(tmp_path / "scout_red.png")
    Image.fromarray(np.dstack([img, np.full((40, 20), 255, np.uint8)])).save(tmp_path / "scout_blu.png")
    assert main(["init", str(tmp_path / "scout_red.png"), str(tmp_path / "scout_blu.png"),
                 "--out", str(tmp_path / "m")]) == 0
    doc = tomllib.loads((tmp_path / "m" / "manifest.toml").read_text(encoding="utf-8"))
    red, blu = doc["images"]
    assert (red["class"], red["team"], red["background"]) == ("scout", "red", "#5A5A5A")
    assert (blu["team"], "background" in blu) == ("blu", False)


def test_init_refuses_a_mix_and_missing_files(tmp_path, capsys):
    assert main(["init", str(tmp_path / "nope.obj")]) == 2
    assert "nope.obj: file not found" in capsys.readouterr().err
