"""Scene files (TOML) and the table readers the roster format shares with them.

Colours in files are either "#RRGGBB" strings (sRGB, as artists pick them; decoded to linear) or
[r, g, b] arrays (already linear). Every reader names the file and the dotted key in its errors, and
unknown keys are errors, never silently ignored.

A scene file:

    name = "sphere_tf2"
    up = "+Y"                                  # or "+Z" (Source); meshes are rotated to +Y on load
    [mesh]
    path = "figure.glb"                        # or primitive = "sphere" | "figure"
    labels = "auto"                            # auto | node | material | sidecar
    material = "skin"                          # material of every face, or per part:
    parts = { chest = "cloth", head = "skin" }
    [materials.skin]                           # keys = reference_shading.scene.Material fields
    model = "tf2"
    albedo = "#E0AC8A"
    [[lights]]
    kind = "directional"
    direction = [0.4, 0.8, 0.6]                # towards the light
    [ambient]
    colours = ["#303848", "#303848", "#5A6070", "#201818", "#303848", "#303848"]  # +X -X +Y -Y +Z -Z
    [camera]
    view = "front"                             # or position/target; projection, height, width, spp, pitch
    [output]
    aovs = ["normal", "ndotl", "albedo"]
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import fields
from pathlib import Path

import numpy as np

from .colour import hex_to_linear
from .scene import TF2_VARIANTS, VIEW_YAW, AmbientCube, Camera, Light, Material, Scene
from .shading import get_model, model_names
from .textures import read_image


def check_keys(d: dict, allowed, where: str) -> None:
    """Unknown keys are errors: name the first one and the keys that are allowed."""
    if not isinstance(d, dict):
        raise ValueError(f"{where}: expected a table, found {type(d).__name__}")
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        raise ValueError(f"{where}.{unknown[0]}: unknown key (allowed: {', '.join(sorted(allowed))})")


# Upper limits that keep every product of colours, intensities and boosts far inside float32
# (3.4e38) while leaving HDR values well above 1 (SHADING.md §5: finite output for any valid input).
MAX_COLOUR = 1e4           # linear colour component
MAX_INTENSITY = 1e6        # light intensity
MAX_EXPONENT = 1e4         # specular / rim exponents (the paper's range is 1..150)
MIN_EXPONENT = 1e-6        # > 0: smaller underflows to 0 in float32


def parse_colour(value, where: str) -> tuple[float, float, float]:
    """'#RRGGBB' (sRGB) or [r, g, b] (linear, finite, 0 <= c <= MAX_COLOUR) -> linear RGB triple."""
    if isinstance(value, str):
        try:
            return hex_to_linear(value)
        except ValueError:
            raise ValueError(f"{where}: expected a colour '#RRGGBB' or [r, g, b], found {value!r}") from None
    vec = parse_vector(value, where, 3)
    if min(vec) < 0:
        raise ValueError(f"{where}: colour components must be >= 0, found {list(value)}")
    if max(vec) > MAX_COLOUR:
        raise ValueError(f"{where}: colour components must be <= {MAX_COLOUR:g}, found {list(value)}")
    return vec


def parse_vector(value, where: str, n: int) -> tuple[float, ...]:
    if (not isinstance(value, (list, tuple)) or len(value) != n
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)):
        raise ValueError(f"{where}: expected a list of {n} numbers, found {value!r}")
    vec = tuple(float(x) for x in value)
    if not all(math.isfinite(x) for x in vec):
        raise ValueError(f"{where}: expected finite numbers, found {value!r}")
    return vec


def parse_number(value, where: str, lo=None, hi=None, integer=False, lo_open=False):
    ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
    if not ok_type or isinstance(value, bool):
        raise ValueError(f"{where}: expected {'an integer' if integer else 'a number'}, found {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, found {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise ValueError(f"{where}: expected a value {'>' if lo_open else '>='} {lo}, found {value!r}")
    if hi is not None and value > hi:
        raise ValueError(f"{where}: expected a value <= {hi}, found {value!r}")
    return int(value) if integer else float(value)


MAX_COORDINATE = 1e12     # camera and light positions: squares stay finite in float64
MAX_SCALE = 1e12          # mesh scale factor within [1/MAX_SCALE, MAX_SCALE]: coordinates stay finite


def parse_scale(value, where: str) -> float:
    """A mesh scale factor: a number in [1e-12, 1e12] (0 and negative are errors, as are factors
    that would overflow or flush the coordinates)."""
    scale = parse_number(value, where, 0.0, lo_open=True)
    if not 1.0 / MAX_SCALE <= scale <= MAX_SCALE:
        raise ValueError(f"{where}: expected a scale in [{1.0 / MAX_SCALE:g}, {MAX_SCALE:g}], found {value!r}")
    return scale


def parse_bool(value, where: str) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{where}: expected true or false, found {value!r}")
    return value


def parse_choice(value, where: str, choices) -> str:
    if value not in choices:
        raise ValueError(f"{where}: expected one of {', '.join(map(str, choices))}, found {value!r}")
    return value


def parse_ramp(value, where: str, base_dir: Path, read_image=read_image):
    """Warp ramp: an image path (its middle row, read left to right as linear data: an (M,3) table that
    ramp_lookup samples as a 1-D texture) or [[pos, colour], ...] stops (ColourStops, evaluated exactly).
    read_image: as in material_from_dict."""
    from .shading.ramps import MAX_STOPS, ramp_from_stops

    if isinstance(value, str):
        img = read_image(base_dir / value, where, colour=False)
        row = img[img.shape[0] // 2]
        return np.ascontiguousarray((row[:, :3] if row.shape[1] >= 3 else np.repeat(row[:, :1], 3, 1)), np.float64)
    if not isinstance(value, list) or not value:
        raise ValueError(f"{where}: expected an image path or a list of [position, colour] stops")
    if len(value) > MAX_STOPS:
        raise ValueError(f"{where}: expected at most {MAX_STOPS} stops, found {len(value)}")
    stops = []
    for i, stop in enumerate(value):
        if not isinstance(stop, list) or len(stop) != 2:
            raise ValueError(f"{where}[{i}]: expected [position, colour], found {stop!r}")
        pos = parse_number(stop[0], f"{where}[{i}]", 0.0, 1.0)
        stops.append((pos, parse_colour(stop[1], f"{where}[{i}]")))
    if any(b[0] < a[0] for a, b in zip(stops, stops[1:])):
        raise ValueError(f"{where}: stop positions must increase")
    return ramp_from_stops(stops)


_MATERIAL_FIELDS = {f.name for f in fields(Material)}


def material_from_dict(d: dict, where: str, base_dir: Path, name: str = "default",
                       read_image=read_image) -> Material:
    """A [materials.NAME] table -> Material. Keys are the Material field names (see scene.py).

    Texture and warp image paths are relative to base_dir and read with read_image(path, where,
    colour=...) (default textures.read_image; a file it refuses raises textures.UnreadableImage).
    """
    check_keys(d, _MATERIAL_FIELDS - {"name"}, where)
    base_dir = Path(base_dir)
    kw: dict = {"name": name}
    for key, value in d.items():
        at = f"{where}.{key}"
        if key == "model":
            kw[key] = parse_choice(value, at, model_names())
        elif key == "variant":
            kw[key] = parse_choice(value, at, TF2_VARIANTS)
        elif key in ("albedo", "phong_tint"):
            kw[key] = parse_colour(value, at)
        elif key == "albedo_texture":
            kw[key] = read_image(base_dir / _path(value, at), at, colour=True)
        elif key in ("specular_mask_texture", "exponent_texture"):
            kw[key] = read_image(base_dir / _path(value, at), at, colour=False)
        elif key in ("specular_mask", "rim_mask", "rim_mask_amount"):
            kw[key] = parse_number(value, at, 0.0, 1.0)
        elif key in ("exponent", "rim_exponent"):
            kw[key] = parse_number(value, at, 0.0, lo_open=True)
            if not MIN_EXPONENT <= kw[key] <= MAX_EXPONENT:
                raise ValueError(f"{at}: expected an exponent in [{MIN_EXPONENT:g}, {MAX_EXPONENT:g}], found {value!r}")
        elif key in ("phong_boost", "rim_boost"):
            kw[key] = parse_number(value, at, 0.0, MAX_COLOUR)
        elif key in ("phong", "rim"):
            kw[key] = parse_bool(value, at)
        elif key == "warp":
            kw[key] = parse_ramp(value, at, base_dir, read_image)
        elif key in ("fresnel_ranges", "half_lambert"):
            kw[key] = parse_vector(value, at, 3)
            if max(abs(x) for x in kw[key]) > MAX_COLOUR:
                raise ValueError(f"{at}: expected three numbers within +-{MAX_COLOUR:g}, found {value!r}")
        elif key == "params":
            check_keys(value, value.keys() if isinstance(value, dict) else (), at)
            kw[key] = dict(value)
    material = Material(**kw)
    _validate_for_model(material, where)
    return material


def _validate_for_model(material: Material, where: str) -> None:
    """The shading model's own checks (params, textures) at load time, named by file and key."""
    import re

    try:
        get_model(material.model).validate_material(material)
    except ValueError as exc:
        msg = re.sub(r"^material '[^']*':? ", "", " ".join(str(exc).split()))
        raise ValueError(f"{where}: {msg}") from None


_LIGHT_KEYS = {"kind", "direction", "position", "colour", "intensity", "attenuation", "shadows", "name"}


def light_from_dict(d: dict, where: str) -> Light:
    check_keys(d, _LIGHT_KEYS, where)
    kw: dict = {}
    for key, value in d.items():
        at = f"{where}.{key}"
        if key == "kind":
            kw[key] = parse_choice(value, at, ("directional", "point"))
        elif key == "direction":
            vec = np.array(parse_vector(value, at, 3))
            vec = vec / max(float(np.abs(vec).max()), 1e-300)   # scale first: no overflow for 1e308
            if np.linalg.norm(vec) < 1e-12:
                raise ValueError(f"{at}: direction must not be zero")
            kw[key] = tuple(float(x) for x in vec / np.linalg.norm(vec))
        elif key == "position":
            kw[key] = parse_vector(value, at, 3)
            if max(abs(x) for x in kw[key]) > MAX_COORDINATE:
                raise ValueError(f"{at}: expected coordinates within +-{MAX_COORDINATE:g}, found {list(value)}")
        elif key == "colour":
            kw[key] = parse_colour(value, at)
        elif key == "intensity":
            kw[key] = parse_number(value, at, 0.0, MAX_INTENSITY)
        elif key == "attenuation":
            att = parse_vector(value, at, 3)
            if min(att) < 0 or sum(att) <= 0:
                raise ValueError(f"{at}: expected three numbers >= 0, not all zero, found {list(value)}")
            kw[key] = att
        elif key == "shadows":
            kw[key] = parse_bool(value, at)
        elif key == "name":
            if not isinstance(value, str):
                raise ValueError(f"{at}: expected a string, found {value!r}")
            kw[key] = value
    return Light(**kw)


_AMBIENT_FACES = ("px", "nx", "py", "ny", "pz", "nz")


def ambient_from_dict(d: dict, where: str) -> AmbientCube:
    """[ambient] with `colours` (six, +X -X +Y -Y +Z -Z), or `uniform`, or the faces px nx py ny pz nz."""
    check_keys(d, {"colours", "uniform", *_AMBIENT_FACES}, where)
    cube = np.zeros((6, 3))
    if "uniform" in d:
        cube[:] = parse_colour(d["uniform"], f"{where}.uniform")
    if "colours" in d:
        cols = d["colours"]
        if not isinstance(cols, list) or len(cols) != 6:
            raise ValueError(f"{where}.colours: expected six colours (+X -X +Y -Y +Z -Z)")
        cube[:] = [parse_colour(c, f"{where}.colours[{i}]") for i, c in enumerate(cols)]
    for i, face in enumerate(_AMBIENT_FACES):
        if face in d:
            cube[i] = parse_colour(d[face], f"{where}.{face}")
    return AmbientCube(cube)


_CAMERA_KEYS = {"view", "yaw", "pitch", "projection", "position", "target", "up", "fov_y", "ortho_height",
                "width", "height", "spp", "margin"}


def camera_from_dict(d: dict, where: str, bounds: np.ndarray, up=(0.0, 1.0, 0.0)) -> Camera:
    """Either an orbit around the subject (view or yaw, pitch) or an explicit look-at (position, target)."""
    from .camera import orbit_camera

    check_keys(d, _CAMERA_KEYS, where)
    projection = parse_choice(d.get("projection", "orthographic"), f"{where}.projection",
                              ("perspective", "orthographic"))
    height = parse_number(d.get("height", 256), f"{where}.height", 1, 16384, integer=True)
    width = d.get("width")
    if width is not None:
        width = parse_number(width, f"{where}.width", 1, 16384, integer=True)
    spp = parse_number(d.get("spp", 4), f"{where}.spp", 1, 1024, integer=True)
    fov = parse_number(d.get("fov_y", 30.0), f"{where}.fov_y", 0.0, 179.0, lo_open=True)
    if "position" in d:
        pos = parse_vector(d["position"], f"{where}.position", 3)
        target = parse_vector(d.get("target", [0, 0, 0]), f"{where}.target", 3)
        if pos == target:
            raise ValueError(f"{where}.target: expected a point other than the position, found {list(target)}")
        if not any(parse_vector(d.get("up", list(up)), f"{where}.up", 3)):
            raise ValueError(f"{where}.up: expected a non-zero vector, found {d.get('up')!r}")
        for key, vec in (("position", pos), ("target", target)):
            if max(abs(x) for x in vec) > MAX_COORDINATE:
                raise ValueError(f"{where}.{key}: expected coordinates within +-{MAX_COORDINATE:g}, found {list(vec)}")
        camera = Camera(projection=projection, position=pos, target=target,
                      up=parse_vector(d.get("up", list(up)), f"{where}.up", 3), fov_y=fov,
                      ortho_height=parse_number(d.get("ortho_height", 2.0), f"{where}.ortho_height", 0.0, lo_open=True),
                      width=width or height, height=height, spp=spp)
        from .camera import look_at_basis

        try:
            look_at_basis(camera)
        except ValueError as exc:
            msg = " ".join(str(exc).split()).removeprefix("camera: ").replace("np.float64(", "(")
            raise ValueError(f"{where}: {msg}") from None
        return camera
    if "yaw" in d:
        view = parse_number(d["yaw"], f"{where}.yaw")
    else:
        view = parse_choice(d.get("view", "front"), f"{where}.view", tuple(VIEW_YAW))
    pitch = parse_number(d.get("pitch", 0.0), f"{where}.pitch", -89.0, 89.0)
    margin = parse_number(d.get("margin", 0.08), f"{where}.margin", 0.0, 0.45)
    return orbit_camera(bounds, view=view, pitch=pitch, up=up, projection=projection, height_px=height,
                        width_px=width, spp=spp, margin=margin, fov_y=fov)


def _path(value, where) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where}: expected a file path, found {value!r}")
    return value


def read_toml(path, top_keys) -> dict:
    """TOML file -> dict, with a one-line error naming the file (and the line for syntax errors);
    a top-level key not in `top_keys` is an error naming it and the allowed keys."""
    doc = _parse_toml(Path(path))
    unknown = sorted(set(doc) - set(top_keys))
    if unknown:
        raise ValueError(f"{path}: {unknown[0]}: unknown key (allowed: {', '.join(sorted(top_keys))})")
    return doc


def _parse_toml(path: Path) -> dict:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ValueError(f"{path}: file not found") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: invalid TOML ({exc})") from None


_SCENE_KEYS = {"name", "up", "mesh", "materials", "lights", "ambient", "camera", "output"}
_MESH_KEYS = {"path", "primitive", "labels", "material", "parts", "scale", "subdivisions"}
UP_AXES = {"+Y": (0.0, 1.0, 0.0), "+Z": (0.0, 0.0, 1.0)}


def load_scene(path) -> tuple[Scene, frozenset]:
    """Scene TOML -> (Scene, AOV names asked for in [output].aovs). Meshes are rotated to +Y up."""
    from .primitives import primitive_geometry
    from .result import AOV_NAMES

    path = Path(path)
    doc = read_toml(path, _SCENE_KEYS)
    where = str(path)
    up_name = parse_choice(doc.get("up", "+Y"), f"{where}: up", tuple(UP_AXES))

    mesh = doc.get("mesh")
    if mesh is None:
        raise ValueError(f"{where}: mesh: missing table [mesh]")
    check_keys(mesh, _MESH_KEYS, f"{where}: mesh")
    if ("path" in mesh) == ("primitive" in mesh):
        raise ValueError(f"{where}: mesh: give exactly one of path or primitive")
    if "path" in mesh:
        from .meshio import load_geometry

        mesh_path = path.parent / _path(mesh["path"], f"{where}: mesh.path")
        labels = parse_choice(mesh.get("labels", "auto"), f"{where}: mesh.labels",
                              ("auto", "node", "material", "sidecar"))
        scale = parse_scale(mesh.get("scale", 1.0), f"{where}: mesh.scale")
        if not mesh_path.is_file():
            raise ValueError(f"{where}: mesh.path: {'not a file' if mesh_path.exists() else 'file not found'}: "
                             f"{mesh_path}")
        try:
            geometry = load_geometry(mesh_path, labels=labels, up=up_name, scale=scale)
        except ValueError as exc:
            raise ValueError(f"{where}: mesh.path: {exc}") from None
    else:
        geometry = primitive_geometry(
            parse_choice(mesh["primitive"], f"{where}: mesh.primitive", ("sphere", "figure")),
            subdivisions=parse_number(mesh.get("subdivisions", 5), f"{where}: mesh.subdivisions", 0, 8, integer=True))

    mats_doc = doc.get("materials", {})
    check_keys(mats_doc, mats_doc.keys() if isinstance(mats_doc, dict) else (), f"{where}: materials")
    library = {name: material_from_dict(t, f"{where}: materials.{name}", path.parent, name)
               for name, t in mats_doc.items()}
    materials = assign_materials(geometry, library, mesh.get("material"), mesh.get("parts", {}),
                                 f"{where}: mesh")

    lights_doc = doc.get("lights", [])
    if not isinstance(lights_doc, list):
        raise ValueError(f"{where}: lights: expected [[lights]] tables")
    lights = [light_from_dict(t, f"{where}: lights[{i}]") for i, t in enumerate(lights_doc)]
    ambient = ambient_from_dict(doc.get("ambient", {}), f"{where}: ambient")
    camera = camera_from_dict(doc.get("camera", {}), f"{where}: camera", geometry.bounds)

    out = doc.get("output", {})
    check_keys(out, {"aovs"}, f"{where}: output")
    aovs = out.get("aovs", [])
    for i, name in enumerate(aovs):
        parse_choice(name, f"{where}: output.aovs[{i}]", tuple(AOV_NAMES))
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{where}: name: expected a non-empty string, found {name!r}")
    scene = Scene(geometry=geometry, materials=materials, lights=lights, ambient=ambient, camera=camera,
                  name=name)
    return scene, frozenset(aovs)


def assign_materials(geometry, library: dict, default, parts: dict, where: str) -> list[Material]:
    """Re-slot faces by part: face_material := the material named for the face's part (or `default`).

    Rewrites geometry.face_material/material_names in place and returns Scene.materials in that order.
    A part or material name that does not exist is an error naming it.
    """
    if not isinstance(parts, dict):
        raise ValueError(f"{where}.parts: expected a table part = material")
    if default is not None and not isinstance(default, str):
        raise ValueError(f"{where}.material: expected a material name, found {default!r}")
    for part, mat in parts.items():
        if not isinstance(mat, str):
            raise ValueError(f"{where}.parts.{part}: expected a material name, found {mat!r}")
        if part not in geometry.part_names:
            raise ValueError(f"{where}.parts.{part}: no such part in the mesh (parts: {', '.join(geometry.part_names)})")
        if mat not in library:
            raise ValueError(f"{where}.parts.{part}: no material {mat!r} in [materials]")
    if default is not None and default not in library:
        raise ValueError(f"{where}.material: no material {default!r} in [materials]")
    fallback = library.get(default) if default else (next(iter(library.values())) if library else Material())
    names = sorted({parts.get(p, default or fallback.name) for p in geometry.part_names})
    by_part = np.array([names.index(parts.get(p, default or fallback.name)) for p in geometry.part_names],
                       dtype=np.int32)
    geometry.face_material = by_part[geometry.face_part] if len(geometry.face_part) else geometry.face_part
    geometry.material_names = names
    return [library.get(n, fallback) for n in names]
