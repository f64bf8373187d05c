"""Meshes in: what artists export (OBJ+MTL, glTF/GLB, PLY) through trimesh, as one Geometry.

- `geometry_from_trimesh(mesh, part, material)`: one trimesh.Trimesh -> Geometry with one part/material.
- `merge_geometries(list)`: concatenate Geometries, re-indexing parts and materials by name.
- `load_geometry(path, labels=..., sidecar=..., up=..., scale=...)`: a file -> Geometry with a part
  label per face (node name, material name, or a JSON sidecar) and the file's materials.

Colour conventions (scene.py): `file_materials[name]["albedo"]` is linear RGB. glTF
baseColorFactor is already linear (glTF 2.0 spec) and is kept as is; an MTL `Kd` is written by
artists' tools as a display (sRGB-ish) colour and is decoded with srgb_to_linear. Colour textures
(glTF baseColorTexture, MTL map_Kd) are sRGB-decoded to float32 (H,W,3) linear.
"""
from __future__ import annotations

import json
import os
import re

import numpy as np

from .colour import srgb_to_linear
from .scene import Geometry

# ------------------------------------------------------------------------------------------------
# building and merging


def geometry_from_trimesh(mesh, part: str = "body", material: str = "default") -> Geometry:
    """One trimesh.Trimesh -> Geometry: every face labelled `part` and `material`.

    Vertex normals: trimesh's (area-weighted unless the mesh carries its own); uv from
    mesh.visual.uv when present (V,2), else None.
    """
    V = np.asarray(mesh.vertices, dtype=np.float64)
    F = np.asarray(mesh.faces, dtype=np.int64)
    if len(F) == 0:
        raise ValueError(f"mesh {part!r}: mesh has no faces")
    N = np.asarray(mesh.vertex_normals, dtype=np.float64) if len(V) else np.zeros((0, 3))
    uv = getattr(getattr(mesh, "visual", None), "uv", None)
    uv = None if uv is None or len(uv) != len(V) else np.asarray(uv, dtype=np.float64)[:, :2].copy()
    return Geometry(vertices=V.copy(), faces=F.copy(), vertex_normals=N.copy(), uv=uv,
                    face_part=np.zeros(len(F), np.int32), part_names=[str(part)],
                    face_material=np.zeros(len(F), np.int32), material_names=[str(material)],
                    file_materials={})


def _remap(index: np.ndarray, names: list[str], table: dict[str, int], out: list[str]) -> np.ndarray:
    lut = np.empty(max(len(names), 1), np.int32)
    for i, nm in enumerate(names):
        if nm not in table:
            table[nm] = len(out)
            out.append(nm)
        lut[i] = table[nm]
    return lut[np.asarray(index, dtype=np.int64)] if len(names) else np.asarray(index, np.int32)


def merge_geometries(geometries: list[Geometry]) -> Geometry:
    """Concatenate Geometries into one; parts and materials with the same name share an index
    (first-seen order). uv: kept if every input has uv, else uv of inputs without it are zeros
    (None only if no input has uv). file_materials are merged (earlier entries win)."""
    geometries = list(geometries)
    if not geometries:
        raise ValueError("merge_geometries: expected at least one Geometry")
    verts, faces, norms, uvs, fparts, fmats = [], [], [], [], [], []
    part_names: list[str] = []
    mat_names: list[str] = []
    pt: dict[str, int] = {}
    mt: dict[str, int] = {}
    files: dict = {}
    any_uv = any(g.uv is not None for g in geometries)
    base = 0
    for g in geometries:
        V = np.asarray(g.vertices, dtype=np.float64)
        verts.append(V)
        faces.append(np.asarray(g.faces, dtype=np.int64) + base)
        norms.append(np.asarray(g.vertex_normals, dtype=np.float64))
        if any_uv:
            uvs.append(np.zeros((len(V), 2)) if g.uv is None else np.asarray(g.uv, dtype=np.float64))
        fparts.append(_remap(g.face_part, list(g.part_names), pt, part_names))
        mnames = list(g.material_names) or ["default"]
        fmats.append(_remap(g.face_material, mnames, mt, mat_names))
        for k, v in g.file_materials.items():
            files.setdefault(k, v)
        base += len(V)
    return Geometry(vertices=np.concatenate(verts), faces=np.concatenate(faces),
                    vertex_normals=np.concatenate(norms), uv=np.concatenate(uvs) if any_uv else None,
                    face_part=np.concatenate(fparts).astype(np.int32), part_names=part_names,
                    face_material=np.concatenate(fmats).astype(np.int32), material_names=mat_names,
                    file_materials=files)
