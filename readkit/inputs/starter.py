"""`readkit init`: a starter roster (or image manifest) for real assets, to edit rather than write.

For meshes: RED and BLU teams, a key / fill / kicker rig and TF2 materials as in the example roster,
and one class per mesh with the up axis detected from its extents (a standing figure is tallest
along its up axis; a file longer along Z than along Y gets up = "+Z"). A mesh with no part labels
(one part) gets a height-band sidecar next to the roster, one label per face (feet, legs, waist,
chest, head by the face centre's height, readkit.analyzers.bands.HEIGHT_FRACTIONS), to refine by
hand or replace with real labels.

For images: an image manifest, one [[images]] entry per file (team from "red"/"blu" in the name,
else red); an image without alpha whose four corners share one colour gets `background` set to it.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import tomli_w

from readkit.analyzers.bands import BAND_ORDER, HEIGHT_FRACTIONS
from readkit.inputs.diagnostics import lying_axis

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".tga", ".bmp", ".webp"}
WARP = [[0.0, "#2C3C58"], [0.36, "#4A5C7A"], [0.5, "#A85444"], [0.62, "#C88A74"], [1.0, "#F6EEE2"]]
MATERIAL_DEFAULTS = {"model": "tf2", "specular_mask": 0.1, "exponent": 6.0, "phong_boost": 0.2, "rim_boost": 6.0,
                     "rim_exponent": 2.0, "warp": WARP}
MATERIALS = {"skin": {"albedo": "#E0AC8A", "specular_mask": 0.3, "exponent": 8.0},
             "shoes": {"albedo": "#2C2420", "specular_mask": 0.4, "exponent": 16.0},
             "trousers": {"albedo": "#4A4040"},
             "shirt": {"albedo": "#C0B0A0"}}
TEAMS = {"red": {"colour": "#B8383B", "materials": {"trousers": {"albedo": "#5A2426"}, "shirt": {"albedo": "#D8706A"}}},
         "blu": {"colour": "#5885A2", "materials": {"trousers": {"albedo": "#2A3A4C"}, "shirt": {"albedo": "#88B0CC"}}}}
BAND_MATERIAL = {"feet": "shoes", "legs": "trousers", "waist": "trousers", "chest": "shirt", "head": "skin"}
RIG = {"ambient": {"py": "#6A7488", "ny": "#3A302A", "px": "#4A5262", "nx": "#4A5262", "pz": "#505868", "nz": "#444C5C"},
       "lights": [{"name": "key", "direction": [-0.45, 0.75, 0.5], "colour": "#FFF0DC", "intensity": 0.75, "shadows": True},
                  {"name": "fill", "direction": [0.6, 0.25, -0.75], "colour": "#B8C8E8", "intensity": 0.6},
                  {"name": "kicker", "direction": [-0.6, 0.3, -0.75], "colour": "#D8DCE8", "intensity": 0.5}]}


def detect_up(geom) -> str:
    """"+Y" unless the (as loaded, +Y up) geometry lies along another axis (diagnostics.lying_axis):
    then that axis, positive (most files are +Y or +Z up)."""
    across = lying_axis(geom)
    return "+Y" if across is None else ("+X", "+Y", "+Z")[across]


def band_labels(geom) -> list[str]:
    """One band name per face, by the height fraction of the face centre between the lowest and
    highest vertex (HEIGHT_FRACTIONS; the top edge belongs to the head)."""
    v = np.asarray(geom.vertices, np.float64)
    y = v[np.asarray(geom.faces)][:, :, 1].mean(axis=1)
    lo, hi = geom.bounds[0][1], geom.bounds[1][1]
    frac = (y - lo) / max(hi - lo, 1e-12)
    tops = np.array([HEIGHT_FRACTIONS[b][1] for b in BAND_ORDER])
    index = np.minimum(np.searchsorted(tops, frac, side="right"), len(BAND_ORDER) - 1)
    return [BAND_ORDER[i] for i in index]


def _relative(path: Path, folder: Path) -> str:
    return Path(os.path.relpath(path.resolve(), folder.resolve())).as_posix()


def starter_roster(meshes: list[Path], folder: Path) -> dict:
    """The roster document for `meshes` (written into `folder`), writing a band sidecar per
    unlabelled mesh there; ValueError naming a mesh that cannot be read."""
    from reference_shading.meshio import load_geometry

    classes, used = {}, set()
    for mesh in meshes:
        name = _class_name(mesh.stem, used)
        geom = load_geometry(mesh)
        up = detect_up(geom)
        if up != "+Y":
            geom = load_geometry(mesh, up=up)
        entry = {"mesh": _relative(mesh, folder), "up": up}
        if len(geom.part_names) <= 1:
            sidecar = folder / f"{name}.parts.json"
            sidecar.write_text(json.dumps({"faces": band_labels(geom)}) + "\n", encoding="utf-8")
            entry.update(labels="sidecar", sidecar=sidecar.name, parts=dict(BAND_MATERIAL))
        else:
            entry.update(labels="auto", material="shirt")
        classes[name] = entry
    return {"name": folder.name or "roster", "views": ["front", "three_quarter", "side", "back"],
            "silhouette_sizes": [256, 64, 32], "quality": {"height_px": 128, "spp": 16},
            "rig": RIG, "material_defaults": MATERIAL_DEFAULTS, "materials": MATERIALS, "teams": TEAMS, "classes": classes}


def starter_manifest(images: list[Path], folder: Path) -> dict:
    """The image-manifest document for `images` (module docstring)."""
    from PIL import Image

    entries, seen = [], set()
    for image in images:
        low = image.stem.lower()
        team = "blu" if "blu" in low else "red"
        cls = low.replace("blu", "").replace("red", "").strip("_- ") or image.stem
        entry = {"class": cls, "team": team, "image": _relative(image, folder)}
        if (cls, team) in seen:
            entry["view"] = "three_quarter"
        seen.add((cls, team))
        with Image.open(image) as im:
            if im.mode not in ("RGBA", "LA", "PA") and "transparency" not in im.info:
                rgb = np.asarray(im.convert("RGB"))
                corners = {tuple(rgb[y, x]) for y in (0, -1) for x in (0, -1)}
                if len(corners) == 1:
                    entry["background"] = "#{:02X}{:02X}{:02X}".format(*next(iter(corners)))
        entries.append(entry)
    return {"name": folder.name or "images", "images": entries}


def _class_name(stem: str, used: set) -> str:
    base = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in stem) or "class"
    name, k = base, 2
    while name in used:
        name, k = f"{base}_{k}", k + 1
    used.add(name)
    return name


def write_starter(paths: list[Path], folder: Path) -> Path:
    """roster.toml (meshes) or manifest.toml (images) in `folder`; never overwrites one."""
    kinds = {p.suffix.lower() in IMAGE_SUFFIXES for p in paths}
    if len(kinds) != 1:
        raise ValueError("init: give meshes or images, not both")
    for p in paths:
        if not p.is_file():
            raise ValueError(f"{p}: file not found")
    images = kinds == {True}
    target = folder / ("manifest.toml" if images else "roster.toml")
    if target.exists():
        raise ValueError(f"{target}: already exists; choose another --out folder")
    folder.mkdir(parents=True, exist_ok=True)
    doc = starter_manifest(paths, folder) if images else starter_roster(paths, folder)
    target.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return target
