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

from . import geometry_cache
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


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Σ det(a − c, b − c, d − c) / 6 over the faces (c the centroid of the vertices they use): the
    enclosed volume, positive when the faces wind counter-clockwise seen from outside."""
    v = np.asarray(vertices, np.float64)
    c = v[np.unique(faces)].mean(axis=0)
    a, b, d = v[faces[:, 0]] - c, v[faces[:, 1]] - c, v[faces[:, 2]] - c
    return float(np.einsum("ij,ij->i", a, np.cross(b, d)).sum() / 6.0)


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
    flip = np.zeros(len(faces), bool)
    for b in np.unique(body):
        if signed_volume(geom.vertices, faces[body == b]) < 0:
            flip[body == b] = True
    if not flip.any():
        return geom
    new_faces = faces.copy()
    new_faces[flip] = faces[flip][:, ::-1]
    normals = np.array(geom.vertex_normals, copy=True)
    flipped_vertices = np.unique(faces[flip])
    normals[flipped_vertices] *= -1
    return dataclasses.replace(geom, faces=new_faces, vertex_normals=normals)


_FORMATS = {".obj": "OBJ", ".glb": "GLB", ".gltf": "glTF", ".ply": "PLY"}


def _gltf_json(data: bytes, kind: str) -> dict:
    """The JSON document of a glTF file or GLB container (glTF 2.0 spec, "Binary glTF Layout": a
    12-byte header magic/version/length, then chunk 0 = length, "JSON", the text); ValueError in
    words when the file is not one, or is cut short."""
    if kind == "GLB":
        if data[:4] != b"glTF":
            raise ValueError("not a GLB file (it does not start with 'glTF')")
        declared = int.from_bytes(data[8:12], "little")
        if len(data) < max(declared, 20):
            raise ValueError(f"truncated GLB ({len(data)} of the {max(declared, 20)} bytes its header declares)")
        length = int.from_bytes(data[12:16], "little")
        if data[16:20] != b"JSON" or 20 + length > len(data):
            raise ValueError("corrupt GLB (its first chunk is not a whole JSON chunk)")
        data = data[20:20 + length]
    try:
        doc = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"corrupt {kind} (its JSON is not UTF-8 text: byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"truncated or corrupt {kind} (invalid JSON at character {exc.pos}: {exc.msg})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"corrupt {kind} (its JSON is a {type(doc).__name__}, not an object)")
    return doc


def _ply_problem(data: bytes) -> str | None:
    """What is wrong with a PLY file that its header shows, in words (None: nothing found): not a
    PLY file, no end of header, an ASCII body with fewer lines than the header's element counts."""
    if not data.startswith((b"ply\n", b"ply\r\n")):
        return "not a PLY file (it does not start with a 'ply' line)"
    header, found, body = data.partition(b"end_header")
    if not found:
        return "truncated PLY (its header has no end_header line)"
    if b"format ascii" in header:
        words = [line.split() for line in header.splitlines()]
        declared = sum(int(w[2]) for w in words if len(w) == 3 and w[0] == b"element" and w[2].isdigit())
        rows = sum(1 for line in body.splitlines()[1:] if line.strip())
        if rows < declared:
            return f"truncated PLY ({rows} of the {declared} lines of data its header declares)"
    return None


def _obj_problem(text: str) -> str | None:
    """The first thing in an OBJ text that trimesh cannot take, in words: an entry that is not
    numbers, or a face that refers to a vertex, texture coordinate or normal that is not in the file
    (OBJ counts from 1; negative indices count back from the end). None: nothing found."""
    counts = {"v": 0, "vt": 0, "vn": 0}
    faces = []
    for number, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if fields and fields[0] in counts:
            try:
                [float(x) for x in fields[1:]]
            except ValueError:
                return f"line {number}: expected numbers after {fields[0]!r}, found {line.strip()!r}"
            counts[fields[0]] += 1
        elif fields and fields[0] == "f":
            faces.append((number, fields[1:]))
    for face, (number, refs) in enumerate(faces, 1):
        for ref in refs:
            for entry, what, index in zip(("v", "vt", "vn"), ("vertex", "texture coordinate", "normal"),
                                          ref.split("/")):
                if index and not (index.lstrip("-").isdigit() and 1 <= abs(int(index)) <= counts[entry]):
                    return f"face {face} (line {number}) refers to {what} {index} of {counts[entry]}"
    return None


def _load_problem(exc: Exception, ext: str, kind: str | None, text: str | None) -> str:
    """What trimesh's exception on a file means, in words."""
    if text is not None and (problem := _obj_problem(text)):
        return problem
    if isinstance(exc, KeyError) and exc.args:
        detail = f"{exc.args[0]!r} is missing"
    else:
        detail = " ".join(str(exc).split()).rstrip("!.") or type(exc).__name__
    if isinstance(exc, FileNotFoundError):
        return f"refers to a file that is not there ({detail})"
    if kind is None:
        return (f"cannot read {ext or 'a file without extension'} as a mesh ({detail}); "
                "readkit reads OBJ, glTF/GLB and PLY")
    return f"truncated or corrupt {kind} ({detail})"


def _read_scene(path: str):
    """(trimesh Scene, glTF JSON document or None) of a mesh file; ValueError("<path>: <what>") in
    words for a file that is empty, not of its format, cut short or damaged."""
    import trimesh

    ext = os.path.splitext(path)[1].lower()
    kind = _FORMATS.get(ext)
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})") from None
    if not data:
        raise ValueError(f"{path}: empty file")
    text = doc = None
    if kind == "OBJ":
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:                 # trimesh would try (optional) charset detection
            raise ValueError(f"{path}: not UTF-8 text (byte {exc.start}); an OBJ file is text") from None
    elif kind in ("GLB", "glTF"):
        try:
            doc = _gltf_json(data, kind)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    elif kind == "PLY" and (problem := _ply_problem(data)):
        raise ValueError(f"{path}: {problem}")
    kwargs = {"split_objects": True, "split_groups": True} if kind == "OBJ" else {}
    try:
        return trimesh.load(path, force="scene", process=False, **kwargs), doc
    except Exception as exc:                              # trimesh raises many kinds on garbage
        raise ValueError(f"{path}: {_load_problem(exc, ext, kind, text)}") from None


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


class SidecarError(ValueError):
    """A part-label sidecar that cannot be used (missing, not JSON, not one label per face); the
    message leads with the sidecar's path."""


def _read_sidecar(path: str, n_faces: int, mesh_path: str) -> list[str]:
    """Per-face labels from {"faces": [...]} or {"ranges": [[label, start, end), ...]}."""
    try:
        with open(path, "rb") as fh:
            doc = json.loads(fh.read().decode("utf-8"))
    except OSError as exc:
        raise SidecarError(f"{path}: cannot read part sidecar ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise SidecarError(f"{path}: part sidecar is not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise SidecarError(f"{path}: part sidecar is not valid JSON ({exc.msg} at line {exc.lineno}, "
                           f"column {exc.colno})") from None
    if not isinstance(doc, dict) or not ({"faces", "ranges"} & set(doc)):
        raise SidecarError(f"{path}: sidecar must be an object with 'faces' or 'ranges'")
    if "faces" in doc:
        faces = doc["faces"]
        if not isinstance(faces, list) or len(faces) != n_faces:
            got = len(faces) if isinstance(faces, list) else type(faces).__name__
            raise SidecarError(f"{path}: 'faces' must list one label per face of {mesh_path} ({n_faces}), got {got}")
        return [str(x) for x in faces]
    labels: list[str | None] = [None] * n_faces
    ranges = doc["ranges"]
    if not isinstance(ranges, list):
        raise SidecarError(f"{path}: 'ranges' must be a list of [label, start, end]")
    for i, item in enumerate(ranges):
        ok = (isinstance(item, list) and len(item) == 3 and isinstance(item[1], int) and isinstance(item[2], int))
        if not ok or not 0 <= item[1] <= item[2] <= n_faces:
            raise SidecarError(f"{path}: ranges[{i}] must be [label, start, end] with "
                               f"0 <= start <= end <= {n_faces}, got {item!r}")
        for f in range(item[1], item[2]):
            if labels[f] is not None:
                raise SidecarError(f"{path}: ranges[{i}] overlaps an earlier range at face {f}")
            labels[f] = str(item[0])
    missing = [f for f, lab in enumerate(labels) if lab is None]
    if missing:
        raise SidecarError(f"{path}: ranges leave {len(missing)} faces unlabelled (first: face {missing[0]})")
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
    Errors: ValueError("<path>: <what>"), the what in words ("truncated GLB (...)", "face 3 (line 9)
    refers to vertex 12 of 8", "not a PLY file (...)", "no triangles (...)"); a SidecarError
    (a ValueError) "<sidecar path>: <what>" for the part-label sidecar.

    A GLB or PLY file loaded before with the same options and unchanged bytes (and sidecar) is read
    back from reference_shading.geometry_cache, bit for bit, without parsing it (READKIT_NO_CACHE=1:
    always parsed).
    """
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
        raise ValueError(f"{path}: {'not a file' if os.path.exists(path) else 'file not found'}")
    side = os.fspath(sidecar) if sidecar is not None else default_sidecar(path)
    reads_sidecar = labels == "sidecar" or (labels == "auto" and os.path.isfile(side))
    key = geometry_cache.key_for(path, labels=labels, sidecar=sidecar, up=up, scale=scale,
                                 sidecar_used=side if reads_sidecar else None)
    cached = geometry_cache.lookup(key)
    if cached is not None:
        return cached
    geom = _parse_geometry(path, labels, side, up, scale)
    geometry_cache.store(key, geom)
    return geom


def _parse_geometry(path: str, labels: str, side: str, up: str, scale: float) -> Geometry:
    """load_geometry's work on a validated call: parse the file (trimesh), place and merge its
    nodes, label the faces."""
    import trimesh

    ext = os.path.splitext(path)[1].lower()
    scene, gltf = _read_scene(path)
    gltf_factors = {}
    for m in (gltf or {}).get("materials", []) or []:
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
        bad = np.flatnonzero(((F < 0) | (F >= len(V))).any(axis=1))
        if len(bad):
            vertex = next(int(v) for v in F[bad[0]] if not 0 <= v < len(V))
            raise ValueError(f"{path}: face {bad[0]} of node {node!r} refers to vertex {vertex} of {len(V)} "
                             "(counting from 0)")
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
        raise ValueError(f"{path}: no triangles (the file has no faces)")
    geom = merge_geometries(pieces)
    geom.file_materials = files
    n_faces = len(geom.faces)

    if labels == "sidecar" or (labels == "auto" and os.path.isfile(side)):
        if not os.path.isfile(side):
            raise SidecarError(f"{side}: file not found (labels = 'sidecar' for {path})")
        face_labels = _read_sidecar(side, n_faces, path)
        geom.face_part, geom.part_names = _index(face_labels)
    elif labels == "node" or (labels == "auto" and len(set(node_labels)) > 1):
        pass                                             # merge_geometries indexed the node labels
    else:
        geom.face_part, geom.part_names = geom.face_material.copy(), list(geom.material_names)
    return geom
