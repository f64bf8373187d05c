"""readkit init MESH_OR_IMAGE... [--out DIR]: a starter roster (or image manifest) to edit."""
from __future__ import annotations

import sys
from pathlib import Path

from readkit.inputs.starter import write_starter

HELP = "write a starter roster (meshes) or image manifest (images) with sidecars for unlabelled meshes"


def add_arguments(p) -> None:
    p.add_argument("files", type=Path, nargs="+", metavar="MESH_OR_IMAGE", help="OBJ/GLB/glTF/PLY meshes, or images")
    p.add_argument("--out", type=Path, default=Path("."), help="folder for roster.toml / manifest.toml (default: here)")


def run(args) -> int:
    target = write_starter(list(args.files), args.out)
    sys.stdout.write(f"wrote {target}: edit it, then run: readkit audit {target}\n")
    return 0
