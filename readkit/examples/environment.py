"""The example environments: RED's and BLU's bases (and a flawed pair), built by code and rendered
by the reference shader into the screenshots examples/environment/ audits.

- RED's base: a wooden barn and a shed with pitched roofs, slanted beams and an X-braced door, in
  warm paint (weathered red-brown planks, ochre trim, warm dirt) — warm, natural, angular.
- BLU's base: a concrete-and-steel block with a flat roof, a grid of square windows and a second
  low block with steel bands, in cool paint (blue-grey concrete, steel, paving) — cool, industrial,
  orthogonal.
- Flawed: the same block painted warm (`blu_warm`: the team-base warmth must fail), and a grey, busy
  world (`grey_busy`: cool-grey concrete covered in panels of warm and cool greys a few pixels wide
  on screen — a character's ring scale — and stickers of every hue, in which a grey-BLU class
  vanishes and whose hues scatter round the wheel).

Textures are painterly and low in detail (a few soft brush strokes and broad mottling on a flat
base, blurred), except grey_busy's, which is busy on purpose. Everything is deterministic (fixed
seeds), +Y up, buildings facing +Z; the scene files (examples/environment/*.toml, committed: the art
direction is readable there) name the meshes and textures built here.

`build_environment_files(folder)` writes into folder/_build: the meshes (GLB, one node per part),
the textures (PNG) and the screenshots the scene files render to (<scene>.png, 320x180), skipping
the work while its stamp matches (a hash of this file and the scene files).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np

from readkit.examples import installed_version, lazy_module

trimesh = lazy_module("trimesh")   # loaded when a mesh is built, not for the stamp check

BUILD = "_build"
STAMP_NAME = ".environment.stamp"
TEXTURE_PX = 128
TILE = 2.0                       # world units one texture tile spans
SCENES = ("red_base", "blu_base", "blu_warm", "grey_busy")
MESHES = ("barn", "block")


# ------------------------------------------------------------------------------ textures

def _blur_wrap(img: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur with wrap-around (the tile repeats): blur a 3x3 tiling, keep the middle."""
    h, w = img.shape[:2]
    big = np.tile(img, (3, 3) + (1,) * (img.ndim - 2))
    return cv2.GaussianBlur(big, (0, 0), sigma)[h:2 * h, w:2 * w]


def _field(rng, size: int, sigma: float) -> np.ndarray:
    """Smooth random field in [-1, 1], tileable."""
    f = _blur_wrap(rng.standard_normal((size, size)).astype(np.float32), sigma)
    return f / (np.abs(f).max() or 1.0)


def painterly(seed: int, base_srgb, mottle: float = 0.08, strokes: int = 40, stroke_px: int = 28,
              stroke_angle: float = 90.0, jitter: float = 0.06, lines: int = 0, line_dark: float = 0.25,
              line_axis: int = 1, blur: float = 1.6, size: int = TEXTURE_PX) -> np.ndarray:
    """(size, size, 3) uint8 sRGB: a flat base colour, broad mottling (±mottle in value), a few soft
    brush strokes of nearby colours along stroke_angle, optional plank/panel lines (`lines` per tile,
    darker by line_dark, vertical for line_axis 1, horizontal for 0), blurred by `blur` px."""
    rng = np.random.default_rng(seed)
    base = np.asarray(base_srgb, np.float32)
    img = np.broadcast_to(base, (size, size, 3)).copy()
    img *= (1.0 + mottle * _field(rng, size, size / 10))[..., None]
    t = np.radians(stroke_angle)
    d = np.array([np.cos(t), -np.sin(t)])
    for _ in range(strokes):
        c = rng.uniform(0, size, 2)
        ang = d + rng.normal(0, 0.15, 2)
        p, q = c - ang * stroke_px / 2, c + ang * stroke_px / 2
        col = np.clip(base * (1 + rng.normal(0, jitter, 3)), 0, 1)
        w = int(rng.integers(3, 7))
        for dx in (-size, 0, size):              # wrap the stroke round the tile
            for dy in (-size, 0, size):
                cv2.line(img, (int(p[0] + dx), int(p[1] + dy)), (int(q[0] + dx), int(q[1] + dy)),
                         col.tolist(), w, cv2.LINE_AA)
    for k in range(lines):
        at = int(k * size / lines)
        if line_axis == 1:
            img[:, at:at + 2] *= 1 - line_dark
        else:
            img[at:at + 2, :] *= 1 - line_dark
    img = _blur_wrap(img, blur)
    return (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)


def busy(seed: int, base_srgb, size: int = TEXTURE_PX, stickers: bool = True) -> np.ndarray:
    """(size, size, 3) uint8 sRGB: grey clutter — fine high-contrast noise, many small panels,
    bolts and cracks — and, with stickers, small saturated patches of every hue."""
    rng = np.random.default_rng(seed)
    base = np.asarray(base_srgb, np.float32)
    img = np.broadcast_to(base, (size, size, 3)).copy()
    img *= (1.0 + 0.35 * rng.uniform(-1, 1, (size, size)).astype(np.float32))[..., None]
    for _ in range(160):                         # panels a few pixels wide on screen: a character's ring scale
        x, y = rng.integers(0, size, 2)
        w, h = rng.integers(6, 22, 2)
        tint = 1.0 + rng.uniform(-0.18, 0.18, 3)     # warm and cool greys, as shading tints a grey figure
        cv2.rectangle(img, (int(x), int(y)), (int(x + w), int(y + h)),
                      (base * tint * float(rng.uniform(0.35, 1.7))).tolist(), -1)
    for _ in range(60):
        p = rng.integers(0, size, 2)
        q = p + rng.integers(-12, 12, 2)
        cv2.line(img, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), (base * 0.3).tolist(), 1)
    if stickers:
        for i in range(24):
            x, y = rng.integers(0, size - 6, 2)
            hsv = np.array([[[i * 15.0, 0.9, 0.85]]], np.float32)
            col = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0]
            cv2.rectangle(img, (int(x), int(y)), (int(x + 5), int(y + 4)), col.tolist(), -1)
    return (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)


def _srgb(hex_colour: str) -> tuple[float, float, float]:
    h = hex_colour.lstrip("#")
    return tuple(int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4))


TEXTURES = {   # name -> builder; the scene files name them as _build/<name>.png
    "planks": lambda: painterly(1, _srgb("#8A4632"), strokes=50, stroke_angle=90, lines=4, line_dark=0.3),
    "beams": lambda: painterly(2, _srgb("#5A3A26"), strokes=30, stroke_angle=0, lines=0),
    "shingles": lambda: painterly(3, _srgb("#6E3424"), strokes=40, stroke_angle=0, lines=5, line_axis=0,
                                  line_dark=0.25),
    "trim": lambda: painterly(4, _srgb("#C89A5A"), strokes=20),
    "dirt": lambda: painterly(5, _srgb("#9C7A52"), mottle=0.12, strokes=40, stroke_angle=0, blur=2.5),
    "cliff": lambda: painterly(6, _srgb("#B08A62"), mottle=0.15, strokes=60, stroke_angle=70, stroke_px=40,
                               blur=3.0),
    "concrete": lambda: painterly(7, _srgb("#6C7C8C"), mottle=0.08, strokes=25, stroke_angle=0, lines=2,
                                  line_axis=0, line_dark=0.12),
    "steel": lambda: painterly(8, _srgb("#46566A"), mottle=0.05, strokes=15, stroke_angle=0, lines=3,
                               line_axis=0, line_dark=0.15),
    "glass": lambda: painterly(9, _srgb("#2C4A6E"), mottle=0.1, strokes=10, stroke_angle=45),
    "paving": lambda: painterly(10, _srgb("#7A848E"), mottle=0.06, strokes=20, stroke_angle=0, lines=2,
                                line_axis=1, line_dark=0.12, blur=2.0),
    "cliff_cool": lambda: painterly(11, _srgb("#8E8A86"), mottle=0.15, strokes=60, stroke_angle=70,
                                    stroke_px=40, blur=3.0),
    "concrete_warm": lambda: painterly(12, _srgb("#B86A38"), mottle=0.08, strokes=25, stroke_angle=0, lines=2,
                                       line_axis=0, line_dark=0.12),
    "steel_warm": lambda: painterly(13, _srgb("#8A4426"), mottle=0.05, strokes=15, stroke_angle=0, lines=3,
                                    line_axis=0, line_dark=0.15),
    "glass_warm": lambda: painterly(14, _srgb("#7A4422"), mottle=0.1, strokes=10, stroke_angle=45),
    "grey_busy": lambda: busy(15, _srgb("#5E646C")),
    "grey_busy_dark": lambda: busy(16, _srgb("#4C5258"), stickers=False),
}


# ------------------------------------------------------------------------------ meshes

def _box(size, centre, rot_z: float = 0.0) -> trimesh.Trimesh:
    """A box of `size` at `centre`, turned by rot_z degrees about +Z (in the facade's plane)."""
    m = trimesh.creation.box(extents=np.asarray(size, float))
    if rot_z:
        m.apply_transform(trimesh.transformations.rotation_matrix(np.radians(rot_z), [0, 0, 1]))
    m.apply_translation(np.asarray(centre, float))
    return m


def _prism(x0, x1, y0, peak, z0, z1) -> trimesh.Trimesh:
    """A gable: triangular prism from x0..x1 at height y0 rising to `peak` at the middle, depth z0..z1."""
    xm = (x0 + x1) / 2
    v = np.array([[x0, y0, z0], [x1, y0, z0], [xm, peak, z0], [x0, y0, z1], [x1, y0, z1], [xm, peak, z1]], float)
    f = np.array([[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]])
    m = trimesh.Trimesh(v, f, process=False)
    m.fix_normals()
    return m


def _roof(x0, x1, y0, peak, z0, z1, thick=0.14, overhang=0.3) -> list[trimesh.Trimesh]:
    """Two slanted slabs on a gable's slopes (a pitched roof), overhanging the eaves and the gable ends."""
    xm = (x0 + x1) / 2
    ang = np.degrees(np.arctan2(peak - y0, xm - x0))
    length = np.hypot(xm - x0, peak - y0) + overhang
    n = np.array([-np.sin(np.radians(ang)), np.cos(np.radians(ang))]) * thick / 2
    out = []
    for s, cx in ((1, (x0 + xm) / 2), (-1, (xm + x1) / 2)):
        off = n * np.array([s, 1])
        cx_eave = cx - s * overhang / 2 * np.cos(np.radians(ang))
        cy = (y0 + peak) / 2 - overhang / 2 * np.sin(np.radians(ang))
        out.append(_box((length, thick, z1 - z0 + 2 * overhang), (cx_eave + off[0], cy + off[1], (z0 + z1) / 2),
                        s * ang))
    return out


def _backdrop() -> list[trimesh.Trimesh]:
    """Cliffs behind the base, low enough to leave a band of sky."""
    return [_box((40.0, 2.0, 0.5), (0.0, 1.0, -9.0)), _box((7.0, 2.0, 0.5), (-4.5, 1.8, -9.2), 16.0),
            _box((8.0, 2.0, 0.5), (4.5, 1.6, -9.2), -12.0)]


def barn_parts() -> dict[str, list[trimesh.Trimesh]]:
    """RED's base: barn (walls, gable, pitched roof, X-braced door, slanted beams), a shed, ground, cliff."""
    p = {"walls": [], "roof": [], "beams": [], "trim": [], "ground": [], "backdrop": []}
    p["walls"] += [_box((5.0, 2.8, 2.5), (-2.9, 1.4, -2.25)), _prism(-5.4, -0.4, 2.8, 4.6, -3.5, -1.0)]
    p["roof"] += _roof(-5.4, -0.4, 2.8, 4.6, -3.5, -1.0)
    p["trim"] += [_box((1.6, 2.0, 0.06), (-2.9, 1.0, -0.97))]                     # the door
    p["beams"] += [_box((2.3, 0.14, 0.08), (-2.9, 1.0, -0.92), a) for a in (51.0, -51.0)]   # X brace
    p["beams"] += [_box((1.7, 0.14, 0.08), (x, 3.4, -0.95), a) for x, a in ((-4.2, 30.0), (-1.6, -30.0))]
    p["beams"] += [_box((0.16, 2.8, 0.1), (x, 1.4, -0.95)) for x in (-5.3, -0.5)]  # corner posts
    p["walls"] += [_box((2.6, 1.8, 2.0), (2.4, 0.9, -2.0)), _prism(1.0, 3.8, 1.8, 3.3, -3.0, -1.0)]
    p["roof"] += _roof(1.0, 3.8, 1.8, 3.3, -3.0, -1.0)
    p["beams"] += [_box((1.9, 0.12, 0.08), (2.4, 0.9, -0.95), 40.0)]
    p["ground"] += [_box((30.0, 0.2, 20.0), (0.0, -0.1, 0.0))]
    p["backdrop"] += _backdrop()
    return p


def block_parts() -> dict[str, list[trimesh.Trimesh]]:
    """BLU's base: a concrete block with a flat steel roof and a grid of square windows, a low block
    with steel bands, paving, a backdrop."""
    p = {"walls": [], "roof": [], "windows": [], "frames": [], "ground": [], "backdrop": []}
    p["walls"] += [_box((5.6, 3.6, 2.5), (-2.8, 1.8, -2.25))]
    p["roof"] += [_box((6.0, 0.3, 2.9), (-2.8, 3.75, -2.25))]
    for i in range(4):
        for j in range(2):
            x, y = -4.9 + i * 1.4, 1.3 + j * 1.4
            p["windows"] += [_box((0.8, 0.8, 0.06), (x, y, -0.98))]
            p["frames"] += [_box((1.0, 0.1, 0.1), (x, y + 0.45, -0.96)), _box((1.0, 0.1, 0.1), (x, y - 0.45, -0.96)),
                            _box((0.1, 1.0, 0.1), (x - 0.45, y, -0.96)), _box((0.1, 1.0, 0.1), (x + 0.45, y, -0.96))]
    p["walls"] += [_box((3.2, 2.2, 2.0), (2.6, 1.1, -2.0))]
    p["roof"] += [_box((3.5, 0.25, 2.3), (2.6, 2.3, -2.0))]
    p["frames"] += [_box((3.2, 0.14, 0.1), (2.6, y, -0.96)) for y in (0.7, 1.5)]
    p["frames"] += [_box((0.14, 2.2, 0.1), (x, 1.1, -0.96)) for x in (1.2, 4.0)]
    p["ground"] += [_box((30.0, 0.2, 20.0), (0.0, -0.1, 0.0))]
    p["backdrop"] += _backdrop()
    return p


MESH_PARTS = {"barn": barn_parts, "block": block_parts}


def _with_uv(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Flat-shaded copy with planar UVs per face from world position (the axis the face normal points
    along is dropped), TILE units per texture repeat."""
    m = mesh.copy()
    m.unmerge_vertices()
    axis = np.abs(m.face_normals).argmax(axis=1)
    per_vertex = np.repeat(axis, 3)[np.argsort(m.faces.ravel(), kind="stable")]
    v = m.vertices
    uv = np.where((per_vertex == 2)[:, None], v[:, [0, 1]],
                  np.where((per_vertex == 0)[:, None], v[:, [2, 1]], v[:, [0, 2]])) / TILE
    m.visual = trimesh.visual.TextureVisuals(uv=uv)
    return m


def mesh_scene(name: str) -> trimesh.Scene:
    """One node per part (node, geometry and material named after it), UVs for the painterly textures."""
    scene = trimesh.Scene()
    for part, meshes in MESH_PARTS[name]().items():
        mesh = _with_uv(trimesh.util.concatenate(meshes))
        mesh.visual.material = trimesh.visual.material.PBRMaterial(name=part, baseColorFactor=[200, 200, 200, 255])
        scene.add_geometry(mesh, node_name=part, geom_name=part)
    return scene


# ------------------------------------------------------------------------------ building

def _stamp(folder: Path) -> str:
    h = hashlib.sha256(Path(__file__).read_bytes())
    h.update(installed_version("trimesh").encode())
    for s in SCENES:
        h.update((folder / f"{s}.toml").read_bytes())
    return h.hexdigest()


def build_environment_files(folder, force: bool = False) -> list[Path]:
    """Meshes, textures and the rendered screenshots of the example scenes (module docstring) into
    folder/_build; returns the screenshot paths. Skipped while the stamp matches."""
    from reference_shading.colour import linear_to_srgb8
    from readkit.inputs.environments import render_scene

    folder = Path(folder)
    out = folder / BUILD
    out.mkdir(parents=True, exist_ok=True)
    shots = [out / f"{s}.png" for s in SCENES]
    stamp = _stamp(folder)
    stamp_path = out / STAMP_NAME
    if not force and stamp_path.is_file() and stamp_path.read_text().strip() == stamp and all(
            p.is_file() for p in shots):
        return shots
    for name, make in TEXTURES.items():
        cv2.imwrite(str(out / f"{name}.png"), cv2.cvtColor(make(), cv2.COLOR_RGB2BGR))
    for name in MESHES:
        (out / f"{name}.glb").write_bytes(mesh_scene(name).export(file_type="glb"))
    for s, path in zip(SCENES, shots):
        rgb = render_scene(folder / f"{s}.toml", _sky(folder / f"{s}.toml"))
        cv2.imwrite(str(path), cv2.cvtColor(linear_to_srgb8(np.clip(rgb, 0, 1)), cv2.COLOR_RGB2BGR))
    stamp_path.write_text(stamp + "\n")
    return shots


SKY = {"red_base": "#B4C4D4", "blu_base": "#A4B8CC", "blu_warm": "#A4B8CC", "grey_busy": "#9A9C9E"}


def _sky(scene_path: Path):
    from reference_shading.colour import hex_to_linear

    return hex_to_linear(SKY[scene_path.stem])


__all__ = ["build_environment_files", "mesh_scene", "painterly", "busy"]
