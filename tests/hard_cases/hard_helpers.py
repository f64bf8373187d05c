"""Shared helpers for the hard-case suite (imported by path: tests/hard_cases has no __init__.py)."""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import trimesh

from readkit.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "tf2_roster" / "roster.toml"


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


def box_glb(path: Path, feet_name: str = "feet", chest_name: str = "chest") -> Path:
    """Two-node GLB (feet box under a chest box); the node names are the part labels."""
    scene = trimesh.Scene()
    feet = trimesh.creation.box(extents=(0.4, 0.2, 0.4))
    feet.apply_translation((0, 0.1, 0))
    chest = trimesh.creation.box(extents=(0.4, 0.6, 0.3))
    chest.apply_translation((0, 0.5, 0))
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

ROSTER = """\
name = "mini"
views = ["front"]
silhouette_sizes = [32]
[quality]
height_px = 32
spp = 1
thumbnail_px = 16
[rig]
ambient = { uniform = "#404040" }
[[rig.lights]]
name = "key"
direction = [0.0, 0.0, 1.0]
[materials.cloth]
albedo = "#808080"
[materials.boots]
albedo = "#202020"
[teams.red]
colour = "#B8383B"
[teams.red.materials]
cloth = { albedo = "#B8383B" }
[teams.blu]
colour = "#5885A2"
[teams.blu.materials]
cloth = { albedo = "#5885A2" }
[classes.box]
mesh = "box.glb"
labels = "node"
material = "cloth"
parts = { feet = "boots" }
"""
