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

import dataclasses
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


# ------------------------------------------------------------------------------------------------
# loading files

_UP = {  # rotation taking the file's up axis to +Y (right-handed, rows act on column vectors)
    "+Y": np.eye(3),
    "+Z": np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float),    # (x, y, z) -> (x, z, -y): Source -Y front -> +Z
    "-Z": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float),    # (x, y, z) -> (x, -z, y)
    "-Y": np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], float),   # 180 degrees about X
    "+X": np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float),    # (x, y, z) -> (-y, x, z)
    "-X": np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float),    # (x, y, z) -> (y, -x, z)
}
LABEL_MODES = ("auto", "node", "material", "sidecar")


def up_rotation(up: str) -> np.ndarray:
    """The rotation (3x3, acting on column vectors) that load_geometry applies for a file's `up`."""
    return _UP[up].copy()


def orient_outward(geom: Geometry) -> Geometry:
    """The geometry with every connected body whose faces wind inward (negative signed volume about
    its centroid) flipped: its faces reversed and its vertices' normals negated. Bodies that already
    wind outward, and open pieces with no volume, are left as they are."""
    import trimesh

    faces = np.asarray(geom.faces)
    if not len(faces):
        return geom
    mesh = trimesh.Trimesh(geom.vertices, faces, process=False)
    body = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(faces))
    v = np.asarray(geom.vertices, np.float64)
    flip = np.zeros(len(faces), bool)
    for b in np.unique(body):
        f = faces[body == b]
        c = v[np.unique(f)].mean(axis=0)
        a, p, q = v[f[:, 0]] - c, v[f[:, 1]] - c, v[f[:, 2]] - c
        if np.einsum("ij,ij->i", a, np.cross(p, q)).sum() < 0:
            flip[body == b] = True
    if not flip.any():
        return geom
    new_faces = faces.copy()
    new_faces[flip] = faces[flip][:, ::-1]
    normals = np.array(geom.vertex_normals, copy=True)
    flipped_vertices = np.unique(faces[flip])
    normals[flipped_vertices] *= -1
    return dataclasses.replace(geom, faces=new_faces, vertex_normals=normals)


def _gltf_json(path: str) -> dict:
    """The JSON document of a .gltf/.glb file ({} if it cannot be read)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
        if data[:4] == b"glTF":                      # GLB: 12-byte header, then chunk 0 = JSON
            length = int.from_bytes(data[12:16], "little")
            return json.loads(data[20:20 + length].decode("utf-8"))
        return json.loads(data.decode("utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return {}


def _texture_linear(image) -> np.ndarray | None:
    """PIL image -> float32 (H,W,3) linear RGB (sRGB-decoded), or None."""
    if image is None:
        return None
    arr = np.asarray(image.convert("RGB"), dtype=np.float64) / 255.0
    return srgb_to_linear(arr).astype(np.float32)


def _material_entry(mat, gltf_factors: dict) -> tuple[str, dict | None]:
    """(name, {"albedo": linear RGB, "albedo_texture": array|None}) of a trimesh material."""
    if mat is None:
        return "default", None
    name = str(getattr(mat, "name", None) or "default")
    kind = type(mat).__name__
    if kind == "PBRMaterial":                          # glTF: baseColorFactor is linear already
        if name in gltf_factors:
            rgb = tuple(float(x) for x in gltf_factors[name][:3])
        else:                                          # trimesh keeps it as uint8 RGBA
            f = getattr(mat, "baseColorFactor", None)
            rgb = (1.0, 1.0, 1.0) if f is None else tuple(float(x) / 255.0 for x in np.asarray(f)[:3])
        return name, {"albedo": rgb, "albedo_texture": _texture_linear(getattr(mat, "baseColorTexture", None))}
    # SimpleMaterial (OBJ/MTL): Kd is a display colour, decoded as sRGB
    kd = (getattr(mat, "kwargs", None) or {}).get("kd")
    if kd is not None and len(kd) >= 3:
        srgb = np.asarray(kd[:3], dtype=np.float64)
    else:
        diffuse = getattr(mat, "diffuse", None)
        srgb = np.ones(3) if diffuse is None else np.asarray(diffuse, dtype=np.float64)[:3] / 255.0
    rgb = tuple(float(x) for x in srgb_to_linear(np.clip(srgb, 0.0, 1.0)))
    return name, {"albedo": rgb, "albedo_texture": _texture_linear(getattr(mat, "image", None))}


def _obj_part_name(geom_name: str, material: str) -> str:
    """trimesh names OBJ pieces '<object>_<group>_<material>' (+ '_N' for duplicates): drop the
    material suffix; a piece with no object/group name is labelled by its material."""
    m = re.fullmatch(rf"(.*)_{re.escape(material)}(_\d+)?", geom_name)
    if m and m.group(1):
        return m.group(1)
    if geom_name == material or re.fullmatch(rf"{re.escape(material)}(_\d+)?", geom_name):
        return material
    return geom_name


def _read_sidecar(path: str, n_faces: int, mesh_path: str) -> list[str]:
    """Per-face labels from {"faces": [...]} or {"ranges": [[label, start, end), ...]}."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read part sidecar ({exc})") from None
    if not isinstance(doc, dict) or not ({"faces", "ranges"} & set(doc)):
        raise ValueError(f"{path}: sidecar must be an object with 'faces' or 'ranges'")
    if "faces" in doc:
        faces = doc["faces"]
        if not isinstance(faces, list) or len(faces) != n_faces:
            got = len(faces) if isinstance(faces, list) else type(faces).__name__
            raise ValueError(f"{path}: 'faces' must list one label per face of {mesh_path} ({n_faces}), got {got}")
        return [str(x) for x in faces]
    labels: list[str | None] = [None] * n_faces
    ranges = doc["ranges"]
    if not isinstance(ranges, list):
        raise ValueError(f"{path}: 'ranges' must be a list of [label, start, end]")
    for i, item in enumerate(ranges):
        ok = (isinstance(item, list) and len(item) == 3 and isinstance(item[1], int) and isinstance(item[2], int))
        if not ok or not 0 <= item[1] <= item[2] <= n_faces:
            raise ValueError(f"{path}: ranges[{i}] must be [label, start, end] with 0 <= start <= end <= {n_faces}, got {item!r}")
        for f in range(item[1], item[2]):
            if labels[f] is not None:
                raise ValueError(f"{path}: ranges[{i}] overlaps an earlier range at face {f}")
            labels[f] = str(item[0])
    missing = [f for f, lab in enumerate(labels) if lab is None]
    if missing:
        raise ValueError(f"{path}: ranges leave {len(missing)} faces unlabelled (first: face {missing[0]})")
    return labels  # type: ignore[return-value]


def _index(labels: list[str]) -> tuple[np.ndarray, list[str]]:
    names: list[str] = []
    table: dict[str, int] = {}
    idx = np.empty(len(labels), np.int32)
    for i, lab in enumerate(labels):
        if lab not in table:
            table[lab] = len(names)
            names.append(lab)
        idx[i] = table[lab]
    return idx, names


def default_sidecar(mesh_path) -> str:
    """The part-label sidecar looked for next to a mesh: <mesh without extension>.parts.json."""
    return os.path.splitext(os.fspath(mesh_path))[0] + ".parts.json"


def load_geometry(path, *, labels: str = "auto", sidecar=None, up: str = "+Y", scale: float = 1.0) -> Geometry:
    """Load an OBJ (+MTL, textures), glTF/GLB (embedded textures) or PLY file as one Geometry.

    Every node of the file's scene graph is placed with its world transform and concatenated in
    `scene.graph.nodes_geometry` order (this is the face order a sidecar refers to).

    labels (part label per face):
      "node"     - the node name (glTF node names; OBJ: the object/group name, '<object>_<group>'
                   when the file has both, the material name for faces outside any group);
      "material" - the material name;
      "sidecar"  - a JSON file {"faces": [label per face]} or {"ranges": [[label, start, end], ...]}
                   (end exclusive, every face exactly once): `sidecar`, else `<mesh>.parts.json`;
      "auto"     - the sidecar if one exists, else node names if the file has more than one node,
                   else material names.
    up: the file's up axis ("+Y" glTF default, "+Z" Source/Blender-style, or -Y, -Z, +X, -X); the
      geometry is rotated so that up becomes +Y. A +Z-up asset facing -Y (Source) ends up facing +Z.
    scale: multiplies the coordinates (after the rotation), e.g. 0.0254 for inches -> metres.

    Result: vertex normals from the file when present, else trimesh's; uv (V,2) with trimesh's
    convention (v = 0 at the bottom row of the texture image) or None; material_names from the
    file's materials; file_materials name -> {"albedo": linear RGB, "albedo_texture": float32 (H,W,3)
    linear or None} (glTF baseColorFactor is linear as stored; MTL Kd is sRGB-decoded).
    Errors: ValueError("<path>: <what>").
    """
    import trimesh

    path = os.fspath(path)
    if labels not in LABEL_MODES:
        raise ValueError(f"{path}: labels must be one of {LABEL_MODES}, got {labels!r}")
    if up not in _UP:
        raise ValueError(f"{path}: up must be one of {sorted(_UP)}, got {up!r}")
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: scale must be a number, got {scale!r}") from None
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"{path}: scale must be finite and > 0, got {scale}")
    if not os.path.isfile(path):
        raise ValueError(f"{path}: cannot read mesh (no such file)")
    ext = os.path.splitext(path)[1].lower()
    kwargs = {"split_objects": True, "split_groups": True} if ext == ".obj" else {}
    if os.path.getsize(path) == 0:
        raise ValueError(f"{path}: cannot read mesh (empty file)")
    if ext == ".obj":
        try:
            with open(path, "rb") as fh:
                fh.read().decode("utf-8")
        except UnicodeDecodeError as exc:                 # trimesh would try (optional) charset detection
            raise ValueError(f"{path}: cannot read mesh (not UTF-8 text: byte {exc.start})") from None
    try:
        scene = trimesh.load(path, force="scene", process=False, **kwargs)
    except Exception as exc:                              # trimesh raises many kinds on garbage
        raise ValueError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    gltf_factors = {}
    if ext in (".glb", ".gltf"):
        for m in _gltf_json(path).get("materials", []) or []:
            f = (m.get("pbrMetallicRoughness") or {}).get("baseColorFactor")
            if m.get("name") and isinstance(f, list) and len(f) >= 3:
                gltf_factors[str(m["name"])] = f

    R = _UP[up]
    pieces, node_labels, files = [], [], {}
    for node in scene.graph.nodes_geometry:
        transform, gname = scene.graph[node]
        mesh = scene.geometry.get(gname)
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        mat = getattr(getattr(mesh, "visual", None), "material", None)
        mname, entry = _material_entry(mat, gltf_factors)
        if entry is not None:
            files.setdefault(mname, entry)
        part = _obj_part_name(str(gname), mname) if ext == ".obj" else str(node)
        V = np.asarray(mesh.vertices, dtype=np.float64)
        F = np.asarray(mesh.faces)
        if not np.all(np.isfinite(V)):
            raise ValueError(f"{path}: vertices of node {node!r} are not all finite")
        if F.size and (F.min() < 0 or F.max() >= len(V)):
            raise ValueError(f"{path}: face indices of node {node!r} out of range [0, {len(V)})")
        piece = geometry_from_trimesh(mesh, part=part, material=mname)
        M = np.asarray(transform, dtype=np.float64)
        A = R @ M[:3, :3]
        piece.vertices = (piece.vertices @ A.T + R @ M[:3, 3]) * scale
        Ninv = np.linalg.inv(M[:3, :3]).T if abs(np.linalg.det(M[:3, :3])) > 1e-300 else M[:3, :3]
        N = piece.vertex_normals @ (R @ Ninv).T
        ln = np.linalg.norm(N, axis=1, keepdims=True)
        piece.vertex_normals = np.divide(N, ln, out=np.zeros_like(N), where=ln > 0)
        if np.linalg.det(M[:3, :3]) < 0:                # mirrored node: keep faces counter-clockwise
            piece.faces = piece.faces[:, ::-1].copy()
        pieces.append(piece)
        node_labels.append(part)
    if not pieces:
        raise ValueError(f"{path}: mesh has no faces")
    geom = merge_geometries(pieces)
    geom.file_materials = files
    n_faces = len(geom.faces)

    side = os.fspath(sidecar) if sidecar is not None else default_sidecar(path)
    if labels == "sidecar" or (labels == "auto" and os.path.isfile(side)):
        if not os.path.isfile(side):
            raise ValueError(f"{path}: labels='sidecar' but no sidecar file {side}")
        face_labels = _read_sidecar(side, n_faces, path)
        geom.face_part, geom.part_names = _index(face_labels)
    elif labels == "node" or (labels == "auto" and len(set(node_labels)) > 1):
        pass                                             # merge_geometries indexed the node labels
    else:
        geom.face_part, geom.part_names = geom.face_material.copy(), list(geom.material_names)
    return geom
