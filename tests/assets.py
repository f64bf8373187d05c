"""What the tests share: paths to the examples; inputs written by hand (a two-box GLB, a mini
roster, a scene, PNG bytes); a CLI runner; an sRGB decoder written out independently of the package.

Imported as `assets` from tests/ and tests/hard_cases/: pyproject's [tool.pytest.ini_options]
`pythonpath` puts tests/ on sys.path.
"""
from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import numpy as np
import trimesh

from readkit.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
EXAMPLE = EXAMPLES / "tf2_roster" / "roster.toml"
FLAWED = EXAMPLES / "tf2_roster_flawed" / "roster.toml"
SCREENSHOTS = EXAMPLES / "screenshots" / "manifest.toml"


# ------------------------------------------------------------------------------ the command line

def run_cli(capsys, *argv):
    """readkit.cli.main(argv) -> (exit code, stdout, stderr)."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_error_line(err: str, *needles: str) -> str:
    """stderr holds exactly one "readkit: error:" line, no traceback, and the line names every needle."""
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("readkit: error:")]
    assert len(lines) == 1, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# ------------------------------------------------------------------------------ files written by hand

def png_bytes(width: int, height: int, bit_depth: int, colour_type: int, rows: np.ndarray | None = None) -> bytes:
    """A PNG written by hand (ISO/IEC 15948: signature, IHDR, one zlib IDAT, IEND), filter 0 per row.
    colour_type 0 grey, 2 RGB, 3 palette (needs a PLTE: not written here), 4 grey+alpha, 6 RGBA."""
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour_type]
    if rows is None:
        rows = np.zeros((height, width, channels))
    dtype = ">u2" if bit_depth == 16 else "u1"
    raw = b"".join(b"\x00" + np.ascontiguousarray(rows[y], dtype=dtype).tobytes() for y in range(height))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def feet_and_chest():
    """The two boxes of the test figure: feet (0.4 x 0.2 x 0.4, y 0..0.2) under a chest
    (0.4 x 0.6 x 0.3, y 0.2..0.8); 12 triangles each."""
    feet = trimesh.creation.box(extents=(0.4, 0.2, 0.4))
    feet.apply_translation((0, 0.1, 0))
    chest = trimesh.creation.box(extents=(0.4, 0.6, 0.3))
    chest.apply_translation((0, 0.5, 0))
    return feet, chest


def box_glb(path: Path, feet_name: str = "feet", chest_name: str = "chest") -> Path:
    """Two-node GLB (feet box under a chest box); the node names are the part labels."""
    scene = trimesh.Scene()
    feet, chest = feet_and_chest()
    scene.add_geometry(feet, node_name=feet_name, geom_name="feet")
    scene.add_geometry(chest, node_name=chest_name, geom_name="chest")
    path.write_bytes(scene.export(file_type="glb"))
    return path


SCENE = """\
name = "s"
[mesh]
primitive = "sphere"
subdivisions = 2
material = "m"
[materials.m]
model = "tf2"
albedo = "#808080"
[[lights]]
direction = [0.3, 0.5, 0.8]
[camera]
height = 16
spp = 1
"""


# the two teams of the test rosters: red and blu, differing in their "cloth" material
TEAMS = """\
[teams.red]
colour = "#B8383B"
[teams.red.materials]
cloth = { albedo = "#B8383B" }
[teams.blu]
colour = "#5885A2"
[teams.blu.materials]
cloth = { albedo = "#5885A2" }
"""


def mini_roster(views=("front",), silhouette_sizes=(32,), height_px=32, spp=1, thumbnail_px: int | None = 16,
                thresholds: str = "") -> str:
    """The text of a roster of one class, "box" (box.glb, labels from node names, feet in "boots",
    the rest "cloth"), two teams red and blu that differ in cloth, one key light. `thresholds` is
    TOML put between [quality] and [rig]."""
    thumb = "" if thumbnail_px is None else f"thumbnail_px = {thumbnail_px}\n"
    return f"""\
name = "mini"
views = {json.dumps(list(views))}
silhouette_sizes = {json.dumps(list(silhouette_sizes))}
[quality]
height_px = {height_px}
spp = {spp}
{thumb}{thresholds}[rig]
ambient = {{ uniform = "#404040" }}
[[rig.lights]]
name = "key"
direction = [0.0, 0.0, 1.0]
[materials.cloth]
albedo = "#808080"
[materials.boots]
albedo = "#202020"
{TEAMS}[classes.box]
mesh = "box.glb"
labels = "node"
material = "cloth"
parts = {{ feet = "boots" }}
"""


ROSTER = mini_roster()       # 32 px, 1 spp, one view, one silhouette size: an audit in a second or two


def write_roster(folder: Path, text: str = ROSTER) -> Path:
    """folder/roster.toml holding `text`, with the box.glb it names beside it (written once)."""
    if not (folder / "box.glb").exists():
        box_glb(folder / "box.glb")
    path = folder / "roster.toml"
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------------------ colour, independently

def srgb_decode(c):
    """IEC 61966-2-1 sRGB EOTF of values in [0, 1], written out independently of the package."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def srgb_hex(h: str) -> tuple[float, float, float]:
    """Linear RGB of '#RRGGBB' by srgb_decode."""
    return tuple(float(x) for x in srgb_decode([int(h[i:i + 2], 16) / 255.0 for i in (1, 3, 5)]))
