"""The nine example characters, built by code from trimesh primitives and exported as GLB.

Each class is a neutral stance with the weapon held at chest height, about 1.8-2.0 units tall,
+Y up, facing +Z, feet at y = 0 and centred on x = z = 0. Every part is one named node of a
trimesh.Scene (and carries a material of the same name), so part labels come through the GLB by node
name or by material name: feet, legs, waist, chest, arms, hands, head, hat, weapon, and per class
extras (backpack, tank, coat, bandolier ...).

The silhouette features follow the classes' familiar descriptions (heavy broad with a big gun at the
chest; scout slim with a cap and a bat; soldier helmet and rocket launcher on the shoulder; pyro mask,
tank and flamethrower; demoman grenade launcher; engineer hard hat and wrench; medic long coat and
medigun; sniper wide brim and long rifle; spy slim suit and knife).

A few classes also come in other poses (CLASS_POSES: the scout running, the demoman and the heavy
aiming), written as <class>_<pose>.glb for the roster's `poses` table, and with other weapons
(CLASS_LOADOUTS: the soldier's shotgun, the demoman's stickybomb launcher; for the flawed roster,
the soldier's "decoy": a giant heavy that hides him), written as <class>_<loadout>.glb holding
the weapon alone, in the class model's coordinates, for the roster's `loadouts` table.

`build_roster_meshes(out_dir)` is deterministic (the same bytes every time: only fixed numbers, no
time or randomness) and cached: a stamp file holds a hash of the builder's parameters and source,
and the build is skipped while the stamp and the nine files match.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from readkit.examples import installed_version, lazy_module

trimesh = lazy_module("trimesh")   # loaded when a mesh is built, not for the stamp check

CLASSES = ("scout", "soldier", "pyro", "demoman", "heavy", "engineer", "medic", "sniper", "spy")
BUILDER_VERSION = "1"
STAMP_NAME = ".tf2_characters.stamp"

# Body proportions per class (units: the figure stands about 1.8-2.0 tall).
#   leg: leg length (ankle to hip); leg_r: leg radius; hip: hip half-spacing; torso: (w, h, d);
#   waist_h: waist band height; arm_r: arm radius; head_r: head radius; foot: (w, h, l).
BODY = {
    "scout":    dict(leg=0.86, leg_r=0.065, hip=0.085, torso=(0.34, 0.50, 0.20), waist_h=0.12, arm_r=0.050, head_r=0.120, foot=(0.11, 0.08, 0.26)),
    "soldier":  dict(leg=0.84, leg_r=0.085, hip=0.110, torso=(0.46, 0.56, 0.28), waist_h=0.14, arm_r=0.070, head_r=0.120, foot=(0.14, 0.10, 0.28)),
    "pyro":     dict(leg=0.80, leg_r=0.090, hip=0.110, torso=(0.46, 0.58, 0.30), waist_h=0.14, arm_r=0.075, head_r=0.135, foot=(0.14, 0.10, 0.26)),
    "demoman":  dict(leg=0.78, leg_r=0.090, hip=0.115, torso=(0.48, 0.54, 0.30), waist_h=0.14, arm_r=0.075, head_r=0.125, foot=(0.14, 0.10, 0.26)),
    "heavy":    dict(leg=0.78, leg_r=0.130, hip=0.170, torso=(0.80, 0.66, 0.44), waist_h=0.18, arm_r=0.115, head_r=0.125, foot=(0.19, 0.12, 0.32)),
    "engineer": dict(leg=0.68, leg_r=0.090, hip=0.110, torso=(0.50, 0.48, 0.32), waist_h=0.13, arm_r=0.070, head_r=0.120, foot=(0.14, 0.10, 0.26)),
    "medic":    dict(leg=0.90, leg_r=0.070, hip=0.090, torso=(0.38, 0.58, 0.24), waist_h=0.12, arm_r=0.058, head_r=0.115, foot=(0.12, 0.08, 0.26)),
    "sniper":   dict(leg=0.96, leg_r=0.065, hip=0.085, torso=(0.34, 0.58, 0.22), waist_h=0.12, arm_r=0.052, head_r=0.115, foot=(0.11, 0.08, 0.26)),
    "spy":      dict(leg=0.94, leg_r=0.060, hip=0.075, torso=(0.32, 0.56, 0.20), waist_h=0.11, arm_r=0.048, head_r=0.112, foot=(0.10, 0.07, 0.26)),
}

SECTIONS = 16          # facets around every cylinder
SPHERE_SUBDIV = 2      # icosphere subdivisions


# ------------------------------------------------------------------------------------ primitives

def _box(size, centre) -> trimesh.Trimesh:
    m = trimesh.creation.box(extents=np.asarray(size, float))
    m.apply_translation(np.asarray(centre, float))
    return m


def _cyl(radius: float, p0, p1, sections: int = SECTIONS) -> trimesh.Trimesh:
    """Closed cylinder of `radius` from point p0 to point p1."""
    return trimesh.creation.cylinder(radius=float(radius), segment=np.array([p0, p1], float),
                                     sections=sections)


def _cone(radius: float, p0, p1) -> trimesh.Trimesh:
    """Closed cone with its base (radius) at p0 and its tip at p1."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = p1 - p0
    h = float(np.linalg.norm(axis))
    m = trimesh.creation.cone(radius=float(radius), height=h, sections=SECTIONS)
    m.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], axis / h))
    m.apply_translation(p0)
    return m


def _ball(radius, centre, scale=(1.0, 1.0, 1.0)) -> trimesh.Trimesh:
    """Ellipsoid: an icosphere of `radius` scaled per axis by `scale`, centred at `centre`."""
    m = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIV, radius=float(radius))
    m.apply_scale(np.asarray(scale, float))
    m.apply_translation(np.asarray(centre, float))
    return m


def _limb(radius: float, points) -> list[trimesh.Trimesh]:
    """A chain of cylinders through `points` with a ball at every joint (closed, no gaps)."""
    pts = [np.asarray(p, float) for p in points]
    parts = [_cyl(radius, a, b) for a, b in zip(pts, pts[1:])]
    parts += [_ball(radius, p) for p in pts]
    return parts


def _box_between(width: float, thickness: float, p0, p1) -> trimesh.Trimesh:
    """A flat bar (blade) of `width` (in the XY plane) and `thickness` (along Z) from p0 to p1."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    m = trimesh.creation.box(extents=[width, length, thickness])
    angle = float(np.arctan2(-axis[0], axis[1]))          # rotate +Y onto the axis, about Z
    m.apply_transform(trimesh.transformations.rotation_matrix(angle, [0, 0, 1]))
    m.apply_translation((p0 + p1) / 2)
    return m


def _join(parts) -> trimesh.Trimesh:
    return trimesh.util.concatenate(list(parts))


# --------------------------------------------------------------------------------------- figures

def _body(b: dict) -> dict:
    """The shared figure: returns named landmarks and the parts feet, legs, waist, chest, arms,
    hands, head (with the neck). Arms bend forward so both hands meet in front of the chest."""
    fw, fh, fl = b["foot"]
    tw, th, td = b["torso"]
    hip, leg, leg_r = b["hip"], b["leg"], b["leg_r"]
    hip_y = fh + leg
    waist_top = hip_y + b["waist_h"]
    chest_top = waist_top + th
    head_y = chest_top + 0.06 + b["head_r"] * 0.95
    arm_r = b["arm_r"]
    hand_y = waist_top + 0.55 * th
    hand_z = td / 2 + 0.10
    shoulder = np.array([tw / 2 + arm_r * 0.4, chest_top - arm_r * 1.2, 0.0])
    elbow = np.array([tw / 2 + arm_r * 0.5, hand_y - 0.05, td * 0.35])   # forearm about level

    feet = [_box((fw, fh, fl), (s * (hip + 0.01), fh / 2, fl / 2 - 0.06)) for s in (-1, 1)]
    legs = [_cyl(leg_r, (s * hip, fh * 0.5, 0), (s * hip, hip_y + 0.02, 0)) for s in (-1, 1)]
    waist = [_box((tw * 0.92, b["waist_h"] + 0.04, td * 0.95), (0, hip_y + b["waist_h"] / 2, 0))]
    chest = [_box((tw, th, td), (0, waist_top + th / 2, 0))]
    arms, hands = [], []
    for s in (-1, 1):
        sh, el = shoulder * [s, 1, 1], elbow * [s, 1, 1]
        hand = np.array([s * 0.06, hand_y, hand_z])          # hands touch: the grip is at x = 0
        arms += _limb(arm_r, [sh, el, hand])
        hands.append(_ball(arm_r * 1.35, hand))
    head = [_cyl(b["head_r"] * 0.45, (0, chest_top - 0.02, 0), (0, head_y, 0)),
            _ball(b["head_r"], (0, head_y, 0.0), (0.92, 1.05, 1.0))]
    return dict(parts=dict(feet=feet, legs=legs, waist=waist, chest=chest, arms=arms, hands=hands,
                           head=head),
                hip_y=hip_y, waist_top=waist_top, chest_top=chest_top, head_y=head_y,
                hand=np.array([0.0, hand_y, hand_z]), shoulder_y=shoulder[1], torso=(tw, th, td),
                head_r=b["head_r"])


def _scout(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    p["hat"] = [_ball(r * 1.04, (0, hy + r * 0.25, 0), (1.0, 0.6, 1.0)),      # cap crown
                _box((r * 1.5, 0.04, r * 1.4), (0, hy + r * 0.22, r * 1.15))]   # bill
    # bat: held in both hands, raised diagonally up and out over the right shoulder
    tip = h + np.array([0.66, 0.62, 0.34])
    p["weapon"] = [_cyl(0.025, h + [-0.05, -0.05, 0], h + [0.11, 0.11, 0.06], 12),
                   _cone(0.075, tip, h + np.array([0.10, 0.10, 0.055])),
                   _ball(0.075, tip)]
    p["bag"] = [_box((0.16, 0.14, 0.08), (-0.16, f["hip_y"] - 0.02, -0.10))]


def _soldier(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    p["hat"] = [_ball(r * 1.25, (0, hy + r * 0.25, 0.02), (1.05, 0.75, 1.15)),     # helmet bowl
                _cyl(r * 1.5, (0, hy + r * 0.05, 0.03), (0, hy + r * 0.12, 0.03))]  # brim
    # rocket launcher: a long tube over the right shoulder, front end held by the hands
    tw, th, td = f["torso"]
    y = f["chest_top"] + 0.02
    x = tw / 2 + 0.07
    front, back = np.array([x, y, 0.62]), np.array([x, y, -0.55])
    grip_z = h[2] + 0.04
    p["weapon"] = [_cyl(0.085, back, front), _cyl(0.11, front - [0, 0, 0.12], front + [0, 0, 0.01]),   # muzzle lip past the tube
                   # grip and shoulder rest: one solid block from the chest to the hands, under the tube
                   _box((0.10, y - h[1] + 0.04, grip_z), (x - 0.07, (y + h[1]) / 2, grip_z / 2)),
                   _box((0.26, 0.08, 0.12), ((x - 0.07) / 2, h[1], h[2]))]
    p["backpack"] = [_box((tw * 0.8, th * 0.7, 0.16), (0, f["waist_top"] + th * 0.55, -td / 2 - 0.07))]


def _pyro(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    p["hat"] = [_ball(r * 1.12, (0, hy, 0), (1.0, 1.05, 1.05)),                      # gas-mask hood
                _cyl(r * 0.42, (0, hy - r * 0.35, r * 0.8), (0, hy - r * 0.35, r * 1.45)),  # filter
                _ball(r * 0.28, (r * 0.45, hy + r * 0.15, r * 0.92)), _ball(r * 0.28, (-r * 0.45, hy + r * 0.15, r * 0.92)),
                _cyl(r * 0.95, (0, f["chest_top"] - 0.03, 0), (0, hy - r * 0.2, 0))]            # collar
    tw, th, td = f["torso"]
    p["tank"] = [_cyl(0.12, (0, f["waist_top"] - 0.04, -td / 2 - 0.10), (0, f["chest_top"] - 0.12, -td / 2 - 0.10)),
                 _ball(0.12, (0, f["chest_top"] - 0.12, -td / 2 - 0.10)),
                 _ball(0.12, (0, f["waist_top"] - 0.04, -td / 2 - 0.10))]
    # flamethrower: long tube held low across the chest, pointing forward-right, bell nozzle
    a, b = h + [-0.28, -0.04, -0.08], h + [0.70, 0.08, 0.45]
    p["weapon"] = [_cyl(0.06, a, b), _cone(0.13, b + [0.08, 0.01, 0.03], b - [0.06, 0.0, 0.02]),
                   _cyl(0.13, b, b + [0.08, 0.01, 0.03]),
                   _cyl(0.075, h + [0.05, -0.20, 0.0], h + [0.25, -0.20, 0.05])]            # fuel canister
    p["weapon"].append(_box((0.06, 0.22, 0.06), h + [0.12, -0.10, 0.02]))


def _demoman(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    p["hat"] = [_ball(r * 1.02, (0, hy + r * 0.45, -0.01), (1.0, 0.55, 1.0)),          # beanie
                _ball(r * 0.3, (0, hy + r * 1.05, -0.01))]                            # pom
    # grenade launcher: short fat barrel with a drum, pointing forward-right and a little down
    d = np.array([0.70, -0.12, 0.50]); d /= np.linalg.norm(d)
    muzzle = h + d * 0.55
    p["weapon"] = [_cyl(0.07, h - d * 0.12, muzzle), _cyl(0.15, h + d * 0.05, h + d * 0.24),
                   _box((0.05, 0.2, 0.05), h + [0.0, -0.10, 0.0])]
    tw, th, td = f["torso"]
    p["bandolier"] = [_box((tw * 1.02, 0.07, td * 1.05), (0, f["waist_top"] + th * 0.7, 0))]
    # claymore on the back: blade from behind the left hip to a hilt above the right shoulder
    z = -td / 2 - 0.015                                   # the blade lies against the back
    lo, hi = np.array([-0.42, f["hip_y"] - 0.30, z]), np.array([0.45, f["chest_top"] + 0.22, z])
    p["sword"] = [_box_between(0.07, 0.045, lo, hi), _box_between(0.22, 0.05, hi - (hi - lo) * 0.12, hi - (hi - lo) * 0.10),
                  _cyl(0.025, hi - (hi - lo) * 0.1, hi + (hi - lo) * 0.05, 12)]


def _heavy(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    tw, th, td = f["torso"]
    p["chest"].append(_ball(tw * 0.5, (0, f["waist_top"] + th * 0.45, 0.02), (1.0, 0.65, 0.62)))  # bulk
    p["hat"] = [_ball(r * 0.95, (0, hy + r * 0.15, 0), (1.0, 0.85, 1.0))]                  # bald dome/cap
    # minigun: big multi-barrel block held at the chest, long across to the right
    d = np.array([1.0, 0.0, 0.55]); d /= np.linalg.norm(d)
    c = h + [0.05, -0.02, 0.08]
    barrels = [_cyl(0.05, c + d * 0.25 + off, c + d * 1.0 + off) for off in
               ([0, 0.055, 0], [0, -0.055, 0], [0, 0, 0.055], [0, 0, -0.055])]
    p["weapon"] = [_cyl(0.19, c - d * 0.25, c + d * 0.30), _cyl(0.10, c + d * 0.95, c + d * 1.08)] + barrels
    p["weapon"].append(_box((0.10, 0.14, 0.24), c - d * 0.30 + [0, 0.12, 0]))            # handle


def _engineer(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    p["hat"] = [_ball(r * 1.12, (0, hy + r * 0.3, 0), (1.0, 0.8, 1.05)),                    # hard hat dome
                _cyl(r * 1.38, (0, hy + r * 0.12, 0.02), (0, hy + r * 0.2, 0.02)),            # rim
                _box((r * 0.25, r * 0.25, r * 1.6), (0, hy + r * 1.05, 0))]                   # ridge
    # wrench: short handle with an open jaw, held up and out to the right
    top = h + np.array([0.30, 0.50, 0.15])
    p["weapon"] = [_cyl(0.025, h - [0.02, 0.02, 0], top, 12),
                   _box((0.20, 0.07, 0.05), top + [0.0, 0.06, 0]), _box((0.07, 0.16, 0.06), top + [-0.07, 0.0, 0]),
                   _box((0.07, 0.16, 0.06), top + [0.07, 0.13, 0])]
    p["goggles"] = [_box((r * 1.9, r * 0.3, r * 0.3), (0, hy + r * 0.1, r * 0.8))]
    p["toolbelt"] = [_box((0.5, 0.09, 0.34), (0, f["hip_y"] + 0.05, 0))]
    # toolbox standing against the left leg, 2 mm above the ground (its base and the sole would be one plane)
    p["toolbox"] = [_box((0.34, 0.22, 0.18), (-0.30, 0.112, 0.02)), _box((0.12, 0.05, 0.04), (-0.30, 0.247, 0.02))]


def _medic(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    tw, th, td = f["torso"]
    # long coat: a flared skirt from the waist to just below the knee, open in neither view
    knee_y = f["hip_y"] - 0.52
    p["coat"] = [_cone(tw * 0.78, (0, knee_y, 0), (0, f["waist_top"] + 0.25, 0)),
                 _cyl(tw * 0.78, (0, knee_y - 0.005, 0), (0, knee_y + 0.04, 0)),
                 _cyl(tw * 0.5, (0, f["hip_y"] - 0.03, 0), (0, f["waist_top"] + 0.03, 0))]
    p["chest"].append(_box((tw * 1.04, th * 0.9, td * 1.08), (0, f["waist_top"] + th * 0.45 + 0.01, 0)))   # jacket
    p["hat"] = [_ball(r * 1.02, (0, hy + r * 0.35, -0.01), (1.0, 0.5, 1.0))]                  # hair
    # medigun: a box body with a canister and a long nozzle pointing forward-right
    d = np.array([0.8, 0.05, 0.60]); d /= np.linalg.norm(d)
    p["weapon"] = [_box((0.24, 0.16, 0.14), h + [0.06, 0.0, 0.05]),
                   _cyl(0.06, h + [0.0, 0.11, 0.05], h + [0.17, 0.11, 0.05]),
                   _cyl(0.035, h + [0.14, 0.0, 0.05], h + [0.14, 0.0, 0.05] + d * 0.55),
                   _ball(0.07, h + [0.14, 0.0, 0.05] + d * 0.55)]
    p["backpack"] = [_box((tw * 0.7, th * 0.65, 0.14), (0, f["waist_top"] + th * 0.6, -td / 2 - 0.06)),
                     _cyl(0.06, (tw * 0.28, f["chest_top"] - 0.15, -td / 2 - 0.06), (tw * 0.28, f["chest_top"] - 0.02, -td / 2 - 0.06))]


def _sniper(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    p["hat"] = [_cyl(r * 2.3, (0, hy + r * 0.35, 0), (0, hy + r * 0.42, 0), 24),              # wide brim
                _cyl(r * 0.92, (0, hy + r * 0.38, 0), (0, hy + r * 1.25, 0))]                 # crown
    # long rifle: held across the chest, tilted up to the right, scope on top
    d = np.array([1.0, 0.20, 0.50]); d /= np.linalg.norm(d)
    a, b = h - d * 0.15, h + d * 1.35
    up = np.array([0.0, 1.0, 0.0])
    p["weapon"] = [_cyl(0.025, a + d * 0.2, b, 12), _box((0.09, 0.09, 0.09), a + d * 0.05),
                   _cyl(0.045, a, a + d * 0.3),
                   _cyl(0.035, h + d * 0.05 + up * 0.05, h + d * 0.35 + up * 0.05, 12),
                   _box((0.16, 0.10, 0.08), h + d * 0.10 - up * 0.03)]                       # action, fills the arm gap
    p["quiver"] = [_cyl(0.05, (-0.14, f["waist_top"], -f["torso"][2] / 2 - 0.02),
                        (0.14, f["chest_top"] - 0.02, -f["torso"][2] / 2 - 0.02), 12)]


def _spy(f):
    p, h, r = f["parts"], f["hand"], f["head_r"]
    hy = f["head_y"]
    tw, th, td = f["torso"]
    p["hat"] = [_ball(r * 1.03, (0, hy + r * 0.1, -0.005), (1.0, 1.02, 1.0))]               # balaclava
    # suit: narrow lapels and jacket tails
    p["chest"].append(_ball(tw * 0.56, (0, f["waist_top"] + th * 0.55, 0), (1.0, 0.95, 0.62)))  # jacket
    p["suit"] = [_box((tw * 0.95, 0.30, td * 0.9), (0, f["waist_top"] - 0.12, -0.01)),
                 _box((tw * 0.70, 0.34, 0.05), (0, f["waist_top"] - 0.16, -td * 0.5 - 0.03))]   # tails
    # knife: a short blade pointing up from the right hand
    k = h + np.array([0.05, 0.0, 0.02])
    p["weapon"] = [_box((0.035, 0.10, 0.035), k), _box((0.016, 0.28, 0.06), k + [0, 0.18, 0])]
    p["cigarette"] = [_cyl(0.01, (0.02, hy - r * 0.45, r * 0.85), (0.08, hy - r * 0.45, r * 1.05), 8)]


ACCESSORIES = {"scout": _scout, "soldier": _soldier, "pyro": _pyro, "demoman": _demoman, "heavy": _heavy,
               "engineer": _engineer, "medic": _medic, "sniper": _sniper, "spy": _spy}
PART_ORDER = ("feet", "legs", "waist", "chest", "arms", "hands", "head", "hat", "weapon")


# Poses besides the neutral stance (the class mesh), built as <class>_<pose>.glb for the roster's
# [classes.<c>] poses: "aim" raises arms, hands and weapon about the shoulder line; "run" swings
# the legs (and feet) forward and back about the hip line.
POSES = {"aim": dict(raise_deg=50.0), "run": dict(stride_deg=28.0)}
CLASS_POSES = {"scout": ("run",), "heavy": ("aim",), "demoman": ("aim",)}


def _rotate_x(mesh: trimesh.Trimesh, deg: float, pivot_y: float) -> None:
    """Rotate in place about the X axis through (0, pivot_y, 0); positive deg lifts +Z points up."""
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.deg2rad(-deg), [1, 0, 0], [0, pivot_y, 0]))


def _pose(fig: dict, pose: str) -> None:
    """Apply POSES[pose] to the figure's parts in place (before the weapon is mirrored: it is in
    the same frame as the arms here)."""
    parts = fig["parts"]
    if "raise_deg" in POSES[pose]:
        for name in ("arms", "hands", "weapon"):
            for m in parts.get(name, []):
                _rotate_x(m, POSES[pose]["raise_deg"], fig["shoulder_y"])
    if "stride_deg" in POSES[pose]:
        for name in ("legs", "feet"):
            for m in parts[name]:                                    # one mesh per leg / foot
                side = 1.0 if m.centroid[0] > 0 else -1.0
                _rotate_x(m, side * POSES[pose]["stride_deg"], fig["hip_y"])


# Loadouts: other weapons, built on the class's own figure (its hands and shoulders) as
# <class>_<loadout>.glb with the one node "weapon". A loadout is one of WEAPONS; "<class>_weapon":
# that class's stock weapon as it would sit on this class's figure (a borrowed weapon); or
# "<class>_decoy": that class's whole figure, DECOY_SCALE times life size, lowered so that its hips
# are at the carrier's feet: the carrier is hidden inside its trunk in every view (the flawed
# roster's loadout that makes one class's outline another's: a giant inflatable heavy).
def _shotgun(f):
    """A short double-barrelled shotgun held in both hands, pointing forward-right, stock back."""
    h = f["hand"]
    d = np.array([0.55, 0.04, 0.83]); d /= np.linalg.norm(d)
    side = np.array([-d[2], 0.0, d[0]]) * 0.038
    return [_cyl(0.032, h + side, h + side + d * 0.55, 12), _cyl(0.032, h - side, h - side + d * 0.55, 12),
            _box((0.09, 0.09, 0.09), h), _cyl(0.045, h - d * 0.30 + [0, -0.05, 0], h - d * 0.02, 12)]


def _stickybomb(f):
    """A long launcher with a fat drum at the grip, held low at the hip, pointing forward-right."""
    h = f["hand"] + np.array([0.0, -0.08, 0.0])
    d = np.array([0.72, -0.05, 0.69]); d /= np.linalg.norm(d)
    return [_cyl(0.055, h - d * 0.20, h + d * 0.80), _cyl(0.13, h - d * 0.05, h + d * 0.16),
            _cyl(0.075, h + d * 0.74, h + d * 0.84), _box((0.05, 0.18, 0.05), h + [0.0, -0.09, 0.0])]


WEAPONS = {"shotgun": _shotgun, "stickybomb": _stickybomb}
DECOY_SCALE = 2.4      # the heavy's waist and chest, 0.84 tall, then span 2.0: the soldier is 1.96
CLASS_LOADOUTS = {"soldier": {"shotgun": "shotgun", "decoy": "heavy_decoy"},   # decoy: flawed roster only
                  "demoman": {"stickybomb": "stickybomb"}}


def _weapon_on(class_name: str, weapon: str) -> trimesh.Trimesh:
    """One of WEAPONS, "<class>_weapon" or "<class>_decoy" (above) on class_name's figure (neutral
    stance), in the class model's coordinates (held in the right hand, as character_parts holds
    the stock weapon)."""
    owner = weapon.rsplit("_", 1)[0]
    if weapon.endswith("_decoy") and owner in BODY:
        decoy = _join(list(character_parts(owner).values()))
        decoy.apply_scale(DECOY_SCALE)
        decoy.apply_translation([0.0, -DECOY_SCALE * _body(BODY[owner])["hip_y"], 0.0])
        return decoy
    fig = _body(BODY[class_name])
    if weapon in WEAPONS:
        meshes = WEAPONS[weapon](fig)
    elif weapon.endswith("_weapon") and owner in ACCESSORIES:
        ACCESSORIES[owner](fig)
        meshes = fig["parts"]["weapon"]
    else:
        raise ValueError(f"weapon {weapon!r}: expected one of {', '.join(WEAPONS)}, <class>_weapon or <class>_decoy")
    out = _join(meshes)
    out.apply_transform(np.diag([-1.0, 1.0, 1.0, 1.0]))        # modelled towards +X: into the right hand
    return out


def loadout_parts(class_name: str, loadout: str) -> dict[str, trimesh.Trimesh]:
    """{"weapon": Trimesh} of one of the class's CLASS_LOADOUTS, in the class model's coordinates."""
    table = CLASS_LOADOUTS.get(class_name, {})
    if loadout not in table:
        raise ValueError(f"loadout {loadout!r} of {class_name!r}: expected one of {', '.join(table) or 'none'}")
    return {"weapon": _weapon_on(class_name, table[loadout])}


def character_parts(class_name: str, pose: str | None = None) -> dict[str, trimesh.Trimesh]:
    """part name -> one closed(ish) Trimesh per part for one class, in a fixed order; in one of
    POSES when `pose` is given (None: the neutral stance)."""
    if class_name not in BODY:
        raise ValueError(f"class {class_name!r}: expected one of {', '.join(CLASSES)}")
    if pose is not None and pose not in POSES:
        raise ValueError(f"pose {pose!r}: expected one of {', '.join(POSES)}")
    fig = _body(BODY[class_name])
    ACCESSORIES[class_name](fig)
    if pose is not None:
        _pose(fig, pose)
    parts = fig["parts"]
    names = [n for n in PART_ORDER if n in parts] + sorted(n for n in parts if n not in PART_ORDER)
    out = {n: _join(parts[n]) for n in names}
    # weapons are modelled pointing to +X; the character holds them in the right hand, i.e. towards -X
    # (facing +Z). Mirroring keeps them on the (symmetric) hands; trimesh fixes the winding.
    out["weapon"].apply_transform(np.diag([-1.0, 1.0, 1.0, 1.0]))
    return out


def character_scene(class_name: str, pose: str | None = None, loadout: str | None = None) -> trimesh.Scene:
    """A trimesh.Scene with one node per part, node, geometry and material all named after the part
    (with `loadout`: the loadout's weapon alone)."""
    scene = trimesh.Scene()
    parts = loadout_parts(class_name, loadout) if loadout is not None else character_parts(class_name, pose)
    for name, mesh in parts.items():
        mesh.visual = trimesh.visual.TextureVisuals(
            material=trimesh.visual.material.PBRMaterial(name=name, baseColorFactor=[200, 200, 200, 255],
                                                         metallicFactor=0.0, roughnessFactor=1.0))
        scene.add_geometry(mesh, node_name=name, geom_name=name)
    return scene


def character_glb(class_name: str, pose: str | None = None, loadout: str | None = None) -> bytes:
    return character_scene(class_name, pose, loadout).export(file_type="glb")


def _stamp() -> str:
    """Content hash of everything that decides the output bytes: parameters, source, trimesh version."""
    h = hashlib.sha256()
    h.update(json.dumps({"version": BUILDER_VERSION, "body": BODY, "sections": SECTIONS, "poses": POSES,
                         "class_poses": CLASS_POSES, "class_loadouts": CLASS_LOADOUTS,
                         "subdiv": SPHERE_SUBDIV, "trimesh": installed_version("trimesh")}, sort_keys=True).encode())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()


def build_roster_meshes(out_dir, classes=CLASSES, force: bool = False) -> list[Path]:
    """Write <class>.glb for each class into out_dir; skip the build when the stamp says the files
    are current. Returns the paths in class order."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{c}.glb" for c in classes]
    posed = [(c, pose, None, out_dir / f"{c}_{pose}.glb") for c in classes for pose in CLASS_POSES.get(c, ())]
    posed += [(c, None, lo, out_dir / f"{c}_{lo}.glb") for c in classes for lo in CLASS_LOADOUTS.get(c, {})]
    stamp_path = out_dir / STAMP_NAME
    stamp = _stamp()
    if (not force and all(p.is_file() for p in paths + [q for *_, q in posed]) and stamp_path.is_file()
            and stamp_path.read_text().strip() == stamp):
        return paths
    for c, pose, loadout, p in [(c, None, None, p) for c, p in zip(classes, paths)] + posed:
        data = character_glb(c, pose, loadout)
        tmp = p.with_suffix(".glb.tmp")
        tmp.write_bytes(data)
        tmp.replace(p)
    if tuple(classes) == CLASSES:
        stamp_path.write_text(stamp + "\n")
    return paths
