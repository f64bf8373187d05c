"""Writing tiny Source-format files (SMD, DMX, VMT, VTF) for the example items and the tests, with
srctools' own writers (SMD as the text format it is)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def write_smd(path, vertices, faces, material: str = "item", normals=None, uv=None) -> Path:
    """A reference SMD: one bone, every triangle with `material`, positions as given."""
    V = np.asarray(vertices, float)
    N = np.zeros_like(V) if normals is None else np.asarray(normals, float)
    T = np.zeros((len(V), 2)) if uv is None else np.asarray(uv, float)
    lines = ["version 1", "nodes", '0 "root" -1', "end", "skeleton", "time 0", "0 0 0 0 0 0 0", "end",
             "triangles"]
    for f in np.asarray(faces, int):
        lines.append(material)
        for i in f:
            p, n, t = V[i], N[i], T[i]
            lines.append(f"0 {p[0]:.6f} {p[1]:.6f} {p[2]:.6f} {n[0]:.6f} {n[1]:.6f} {n[2]:.6f} {t[0]:.6f} {t[1]:.6f}")
    lines.append("end")
    path = Path(path)
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path


def write_dmx(path, vertices, faces, material: str = "item") -> Path:
    """A binary DMX model: DmeModel -> DmeMesh (bindState DmeVertexData) -> one DmeFaceSet."""
    from srctools import dmx
    from srctools.math import Vec

    root = dmx.Element("item", "DmeModel")
    mesh = dmx.Element("item", "DmeMesh")
    state = dmx.Element("bind", "DmeVertexData")
    V = np.asarray(vertices, float)
    state["positions"] = dmx.Attribute.array("positions", dmx.ValueType.VEC3, [Vec(*map(float, v)) for v in V])
    state["positionsIndices"] = dmx.Attribute.array("positionsIndices", dmx.ValueType.INT, list(range(len(V))))
    mat = dmx.Element(material, "DmeMaterial")
    mat["mtlName"] = material
    fs = dmx.Element("faces", "DmeFaceSet")
    fs["material"] = mat
    fs["faces"] = dmx.Attribute.array("faces", dmx.ValueType.INT,
                                      [int(i) for f in np.asarray(faces, int) for i in (*f, -1)])
    mesh["bindState"] = state
    mesh["faceSets"] = dmx.Attribute.array("faceSets", dmx.ValueType.ELEMENT, [fs])
    root["mesh"] = mesh
    path = Path(path)
    with path.open("wb") as f:
        root.export_binary(f, fmt_name="model", fmt_ver=1)
    return path


def write_vmt(path, basetexture: str, shader: str = "VertexLitGeneric", color2=None) -> Path:
    """A VMT naming $basetexture (relative to the item's folder), optionally $color2 (paint tint)."""
    from srctools import vmt

    params = {"$basetexture": basetexture}
    if color2 is not None:
        params["$color2"] = "[" + " ".join(f"{c:g}" for c in color2) + "]"
    path = Path(path)
    with path.open("w", encoding="utf-8") as f:
        vmt.Material(shader, params).export(f)
    return path


def write_vtf(path, rgb8: np.ndarray) -> Path:
    """An RGBA8888 VTF (srctools) of an (H,W,3) uint8 sRGB image, without mipmaps."""
    from srctools import vtf

    rgb8 = np.asarray(rgb8, np.uint8)
    h, w = rgb8.shape[:2]
    rgba = np.concatenate([rgb8, np.full((h, w, 1), 255, np.uint8)], axis=2)
    tex = vtf.VTF(w, h, fmt=vtf.ImageFormats.RGBA8888)
    tex.get().copy_from(rgba.tobytes(), vtf.ImageFormats.RGBA8888)
    tex.mipmap_count = 1
    path = Path(path)
    with path.open("wb") as f:
        tex.save(f)
    return path
