"""The item file (items.toml): workshop items (hats, misc, weapons) to audit on the roster's classes.

Validated like the roster (readkit.inputs.roster): every error is one line
``<file>: <dotted.key>: expected …, found …``. Files are read with readkit.inputs.source_formats
(bounded, confined to the item file's folder).

    name, generate, views, palette       scalars / lists (views: default the roster's)
    [limits.<kind>]      triangles, texture_px, texel_density_factor  (overrides LIMITS)
    [thresholds.<id>]    good, poor of an item check (or [thresholds.<id>.<metric>]), as in the roster
    [items.<item>]       mesh, kind, classes ("all" or a list), material (a roster material) and/or
                         vmt (a VMT with its $basetexture), texture (albedo: PNG/TGA/VTF), tint,
                         offset, rotation (degrees about X, Y, Z), scale
    [items.<item>.teams.<team>]   texture, tint, vmt: the team's variant

Placement: the item's coordinates are the class model's own (Workshop items are authored on the
class's reference model), so the class's up axis and scale apply to it too; rotation, scale and
offset (in the class's model space, metres) follow, in that order.
"""
from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from readkit.analyzers.base import Grading
from readkit.inputs.roster import _string, _string_list, _table, _thresholds, _unique, name_and_generator
from readkit.inputs.source_formats import Refused, TextureSource, confined, read_mesh, read_texture_source, read_vmt
from reference_shading.scene import VIEW_YAW
from reference_shading.textures import UnreadableImage
from reference_shading.scene_io import (check_keys, parse_choice, parse_colour, parse_number,
                                        parse_vector, read_toml)

KINDS = ("hat", "misc", "weapon")
# Valve's TF2 Workshop item guidelines: textures at most 512² (256² is enough for a hat); hats under
# about 1,000 polygons, weapons under about 6,500; the same texel density as the models beside it.
LIMITS = {"hat": {"triangles": 1000, "texture_px": 512, "texel_density_factor": 2.0},
          "misc": {"triangles": 2000, "texture_px": 512, "texel_density_factor": 2.0},
          "weapon": {"triangles": 6500, "texture_px": 512, "texel_density_factor": 2.0}}
_TOP_KEYS = {"name", "generate", "views", "palette", "limits", "thresholds", "items"}
_LIMIT_KEYS = {"triangles", "texture_px", "texel_density_factor"}
_ITEM_KEYS = {"mesh", "kind", "classes", "material", "vmt", "texture", "tint", "offset", "rotation",
              "scale", "teams"}
_VARIANT_KEYS = {"texture", "tint", "vmt"}


@dataclass
class Variant:
    """What one team's version of an item looks like: an albedo texture (as read: its linear RGB is
    texture.linear(), made on the worker) and/or a tint multiplying the albedo (TF2's paint:
    $color2), None where the item's own applies."""

    texture: TextureSource | None = None
    texture_ref: str | None = None
    tint: tuple[float, float, float] | None = None


@dataclass
class Item:
    name: str
    mesh_ref: str
    kind: str
    classes: list[str]                            # resolved: "all" -> every roster class
    material: str | None                          # roster material (per team) used as the template
    variants: dict[str, Variant]                  # team -> Variant (base merged with the team's)
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: float = 1.0
    limits: dict = field(default_factory=dict)
    geometry: object = None                       # Geometry in the file's own coordinates, or None
    error: str | None = None                      # the item's one-line error (it is then not rendered)


@dataclass
class ItemFile:
    name: str
    path: Path
    items: dict[str, Item]
    views: list[str]
    palette: list[tuple[float, float, float]]     # linear RGB swatch colours (may be empty)
    palette_hex: list[str]
    limits: dict[str, dict]
    thresholds: dict = field(default_factory=dict)   # item check id -> metric -> Threshold ([thresholds])

    def grading(self, analyzer) -> Grading:
        return item_grading(self.thresholds, analyzer)


def item_grading(thresholds: dict, analyzer) -> Grading:
    """The Grading of one item check: its defaults, overridden by an item file's [thresholds.<id>]."""
    return Grading({**analyzer.thresholds, **thresholds.get(analyzer.id, {})})


READ_THREADS = 2          # item files read at once (load_items)


def load_items(path, roster) -> ItemFile:
    """Read and validate an item file against `roster` (classes, teams, materials). A file that is
    malformed is a ValueError; an item whose mesh or texture cannot be read (missing, too large,
    outside the folder) keeps its one-line reason in Item.error and the other items go on."""
    path = Path(path)
    f = str(path)
    doc = read_toml(path, _TOP_KEYS)
    base = path.parent
    name, generate = name_and_generator(doc, path)
    views = _strings(doc.get("views", list(roster.views)), f"{f}: views")
    for i, v in enumerate(views):
        parse_choice(v, f"{f}: views[{i}]", tuple(VIEW_YAW))
    palette_hex = _strings(doc.get("palette", []), f"{f}: palette", nonempty=False)
    palette = [parse_colour(c, f"{f}: palette[{i}]") for i, c in enumerate(palette_hex)]
    limits = {k: dict(v) for k, v in LIMITS.items()}
    for kind, t in _table(doc.get("limits", {}), f"{f}: limits").items():
        at = f"{f}: limits.{kind}"
        parse_choice(kind, at, KINDS)
        t = _table(t, at)
        check_keys(t, _LIMIT_KEYS, at)
        for key, value in t.items():
            integer = key != "texel_density_factor"
            limits[kind][key] = parse_number(value, f"{at}.{key}", 1, 1e9, integer=integer)
    from readkit.analyzers import item_analyzers

    thresholds = _thresholds(doc.get("thresholds", {}), f"{f}: thresholds", item_analyzers())
    items_doc = _table(doc.get("items"), f"{f}: items") if "items" in doc else None
    if not items_doc:
        raise ValueError(f"{f}: items: expected at least one [items.<name>] table, found none")
    if generate:
        _generate(generate, base, f)
    # the items' files read two at a time (decoding and parsing leave the GIL part of the time: the
    # example × 4 in 0.5 s instead of 1.0 s, while a cluster's workers wait for the first tasks);
    # results in file order, and the first item in that order that raises is the error, as one by one
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(READ_THREADS) as pool:
        read = list(pool.map(lambda nd: _item(nd[0], nd[1], f, base, roster, limits), items_doc.items()))
    items = dict(zip(items_doc, read))
    return ItemFile(name=name, path=path, items=items, views=views, palette=palette,
                    palette_hex=palette_hex, limits=limits, thresholds=thresholds)


def _generate(module_name: str, base: Path, f: str) -> None:
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"{f}: generate: cannot import {module_name!r} ({exc})") from None
    builder = getattr(module, "build_item_files", None)
    if not callable(builder):
        raise ValueError(f"{f}: generate: module {module_name!r} has no build_item_files(dir)")
    builder(base)


def _item(name: str, d, f: str, base: Path, roster, limits) -> Item:
    at = f"{f}: items.{name}"
    d = _table(d, at)
    check_keys(d, _ITEM_KEYS, at)
    if "mesh" not in d:
        raise ValueError(f"{at}.mesh: missing; expected a mesh file path (OBJ, glTF, GLB, SMD, DMX)")
    mesh_ref = _string(d["mesh"], f"{at}.mesh")
    if "kind" not in d:
        raise ValueError(f"{at}.kind: missing; expected one of {', '.join(KINDS)}")
    kind = parse_choice(d["kind"], f"{at}.kind", KINDS)
    classes_doc = d.get("classes", "all")
    if classes_doc == "all":
        classes = list(roster.class_names)
    else:
        classes = _strings(classes_doc, f"{at}.classes")
        for i, c in enumerate(classes):
            if c not in roster.classes:
                raise ValueError(f"{at}.classes[{i}]: expected a roster class ({', '.join(roster.classes)}) "
                                 f"or \"all\", found {c!r}")
    material = None
    if "material" in d:
        material = _string(d["material"], f"{at}.material")
        for team in roster.teams.values():
            if material not in team.materials:
                raise ValueError(f"{at}.material: expected a roster material ({', '.join(team.materials)}), "
                                 f"found {material!r}")
    elif "vmt" not in d:
        raise ValueError(f"{at}: expected material (a roster material) or vmt (a VMT file), found neither")
    offset = tuple(parse_vector(d.get("offset", [0, 0, 0]), f"{at}.offset", 3))
    rotation = tuple(parse_vector(d.get("rotation", [0, 0, 0]), f"{at}.rotation", 3))
    scale = parse_number(d.get("scale", 1.0), f"{at}.scale", 1e-3, 1e3)
    teams_doc = _table(d.get("teams", {}), f"{at}.teams")
    for t in teams_doc:
        if t not in roster.teams:
            raise ValueError(f"{at}.teams.{t}: expected a roster team ({', '.join(roster.teams)}), found {t!r}")
    for t, td in teams_doc.items():
        check_keys(_table(td, f"{at}.teams.{t}"), _VARIANT_KEYS, f"{at}.teams.{t}")
    for key in ("tint",):
        if key in d:
            parse_colour(d[key], f"{at}.{key}")
    item = Item(name=name, mesh_ref=mesh_ref, kind=kind, classes=classes, material=material, variants={},
                offset=offset, rotation=rotation, scale=float(scale), limits=dict(limits[kind]))
    try:
        item.geometry = read_mesh(confined(base, mesh_ref, f"{at}.mesh"), f"{at}.mesh")
        own = _variant(d, at, base)
        for team in roster.teams:
            td = teams_doc.get(team, {})
            v = _variant(td, f"{at}.teams.{team}", base)
            item.variants[team] = Variant(texture=v.texture if v.texture is not None else own.texture,
                                          texture_ref=v.texture_ref or own.texture_ref,
                                          tint=v.tint if v.tint is not None else own.tint)
    except (Refused, UnreadableImage) as exc:       # unreadable file: this item's error entry
        item.error, item.geometry = str(exc), None
    return item


def _variant(d: dict, at: str, base: Path) -> Variant:
    """texture / tint / vmt of an item or team table (texture and tint win over the VMT's)."""
    v = Variant()
    if "vmt" in d:
        vmt = read_vmt(confined(base, _string(d["vmt"], f"{at}.vmt"), f"{at}.vmt"), base, f"{at}.vmt")
        if vmt["basetexture"] is not None:
            v.texture = read_texture_source(vmt["basetexture"], f"{at}.vmt: $basetexture")
            v.texture_ref = str(vmt["basetexture"].relative_to(base.resolve()))
        v.tint = vmt["color2"]
    if "texture" in d:
        ref = _string(d["texture"], f"{at}.texture")
        v.texture, v.texture_ref = read_texture_source(confined(base, ref, f"{at}.texture"), f"{at}.texture"), ref
    if "tint" in d:
        v.tint = parse_colour(d["tint"], f"{at}.tint")
    return v


# ------------------------------------------------------------------------------------- placement

def placed(item: Item, spec) -> object:
    """The item's Geometry in the class's model space: the class's up axis and scale (the item is
    authored in the class's own coordinates), then the item's rotation (X, Y, Z degrees), scale and
    offset."""
    return placement(item, spec).apply(item.geometry)


def placement(item: Item, spec):
    """readkit.inputs.worn.Placement of the item on the class `spec` (placed() applies it)."""
    from readkit.inputs.worn import Placement

    return Placement(up=spec.up, class_scale=spec.scale, rotation=tuple(item.rotation), scale=item.scale,
                     offset=tuple(item.offset))


def _strings(value, where, nonempty=True) -> list[str]:
    """A list of distinct non-empty strings (roster.py's readers; may be empty unless nonempty)."""
    out = _string_list(value, where, nonempty=nonempty)
    _unique(out, where)
    return out


__all__ = ["Item", "ItemFile", "KINDS", "LIMITS", "Variant", "item_grading", "load_items", "placed", "placement"]
