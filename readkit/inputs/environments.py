"""Environments: the world a roster's characters stand in — map screenshots, or scene files the
reference shader renders. One roster input: the checks that measure characters against the world
and the world itself read it, and so may anything else that wants the roster's backgrounds.

A roster names them with one key, a manifest file (relative to the roster):

    environments = "../environment/environments.toml"

The manifest (TOML), its paths relative to itself and refused when they leave its folder:

    name = "tf2_bases"
    generate = "readkit.examples.environment"   # optional: build_environment_files(dir) is called first
    [[environments]]
    name = "red_base"                  # unique; findings name it
    team = "red"                       # a team of the roster, or "neutral"
    image = "red_base.png"             # a screenshot (sRGB; alpha ignored), or
    scene = "red_base.toml"            #   a scene file (readkit render's format), rendered here
    sky = "#9CB4D0"                    # scene only: the colour where the render hits nothing
    positions = [[0.3, 0.9], [0.7, 0.9]]   # where a character's feet stand: x, y fractions of the
                                       #   image from its top left (default DEFAULT_POSITIONS)
    roll = 0.0                         # camera roll in degrees, removed before edge orientations

A screenshot is taken at the resolution where the roster's thumbnail_px is a character's gameplay
height (the characters are pasted at that size, the world is never resized). Errors are ValueErrors
"<file>: environments[<i>].<key>: expected …, found …"; a file that cannot be read or rendered at
audit time is that environment's `error` (its findings say so), the rest is audited.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reference_shading.scene_io import check_keys, parse_colour, parse_number, read_toml
from reference_shading.textures import UnreadableImage, read_image

NEUTRAL = "neutral"
DEFAULT_POSITIONS = ((0.3, 0.9), (0.5, 0.9), (0.7, 0.9))
DEFAULT_SKY = "#9CB4D0"
READS = "environments"           # the Analyzer.reads kind of the checks that need environments
_MANIFEST_KEYS = {"name", "generate", "environments"}
_ENTRY_KEYS = {"name", "team", "image", "scene", "sky", "positions", "roll"}


@dataclass
class Environment:
    """One environment as parsed (`load` reads or renders it once): rgb is (H,W,3) linear RGB after
    loading, None before or when it failed (then `error` says why, one line naming file and key)."""

    name: str
    team: str
    source: str                          # "image" or "scene"
    path: Path
    where: str                           # "<manifest>: environments[<i>]"
    positions: tuple[tuple[float, float], ...] = DEFAULT_POSITIONS
    roll: float = 0.0
    sky: tuple[float, float, float] | None = None
    rgb: np.ndarray | None = field(default=None, repr=False)
    error: str = ""

    def load(self) -> "Environment":
        """Read the screenshot or render the scene (once); a failure is recorded in `error`."""
        if self.rgb is not None or self.error:
            return self
        key = "image" if self.source == "image" else "scene"
        try:
            if self.source == "image":
                img = read_image(self.path, f"{self.where}.{key}", colour=True)
                if img.ndim != 3 or img.shape[-1] not in (3, 4):
                    raise ValueError(f"{self.where}.{key}: expected an RGB or RGBA image, found "
                                     f"{img.shape[-1] if img.ndim == 3 else 1} channel(s)")
                self.rgb = np.ascontiguousarray(img[..., :3], dtype=np.float64)
            else:
                self.rgb = render_scene(self.path, self.sky)
        except (KeyboardInterrupt, SystemExit, MemoryError):
            raise
        except (UnreadableImage, ValueError, OSError) as exc:
            msg = " ".join(str(exc).split())
            self.error = msg if msg.startswith(self.where) else f"{self.where}.{key}: {msg}"
        return self


def render_scene(path, sky=None) -> np.ndarray:
    """A scene file rendered by the reference shader: (H,W,3) linear RGB, composited over `sky`
    (linear RGB; default DEFAULT_SKY) by its coverage."""
    from reference_shading.plan import Needs
    from reference_shading.render import render
    from reference_shading.scene_io import load_scene

    scene, _ = load_scene(path)
    r = render(scene, Needs(shading=True, aovs=frozenset({"coverage"})))
    a = np.asarray(r.coverage, np.float64)[..., None]
    bg = np.asarray(sky if sky is not None else parse_colour(DEFAULT_SKY, "sky"), np.float64)
    return np.nan_to_num(np.asarray(r.linear, np.float64)) * a + bg * (1.0 - a)


def load_manifest(path, teams, where: str) -> list[Environment]:
    """The environments of a manifest file (module docstring), validated (not yet loaded). `teams`:
    the roster's team names (an entry's team is one of them or "neutral"); `where`: the roster key
    naming the manifest, for a missing file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{where}: {'not a file' if path.exists() else 'file not found'}: {path}")
    doc = read_toml(path, _MANIFEST_KEYS)
    f = str(path)
    base = path.parent.resolve()
    generate = doc.get("generate")
    if generate is not None and not isinstance(generate, str):
        raise ValueError(f"{f}: generate: expected a module name, found {generate!r}")
    entries = doc.get("environments")
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise ValueError(f"{f}: environments: expected [[environments]] tables, found {entries!r}")
    out = [_entry(e, f"{f}: environments[{i}]", base, list(teams)) for i, e in enumerate(entries)]
    seen = set()
    for i, e in enumerate(out):
        if e.name in seen:
            raise ValueError(f"{f}: environments[{i}].name: expected distinct names, found {e.name!r} twice")
        seen.add(e.name)
    if generate is not None:         # the builder skips the work while its own stamp matches
        _generate(generate, base, f)
    for e in out:
        key = "image" if e.source == "image" else "scene"
        if not e.path.is_file():
            raise ValueError(f"{e.where}.{key}: {'not a file' if e.path.exists() else 'file not found'}: {e.path}")
    return out


def _generate(module_name: str, base: Path, f: str) -> None:
    from readkit.examples import builder

    builder(module_name, "build_environment_files", f)(base)


def _entry(d: dict, at: str, base: Path, teams: list[str]) -> Environment:
    check_keys(d, _ENTRY_KEYS, at)
    name = d.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{at}.name: expected a non-empty string, found {name!r}")
    team = d.get("team", NEUTRAL)
    if team not in [*teams, NEUTRAL]:
        raise ValueError(f"{at}.team: expected one of {', '.join([*teams, NEUTRAL])}, found {team!r}")
    if ("image" in d) == ("scene" in d):
        raise ValueError(f"{at}: expected exactly one of image or scene, found "
                         f"{'both' if 'image' in d else 'neither'}")
    source = "image" if "image" in d else "scene"
    path = _inside(d[source], f"{at}.{source}", base)
    if "sky" in d and source != "scene":
        raise ValueError(f"{at}.sky: expected only with scene (a screenshot has its own sky), found it with image")
    sky = parse_colour(d["sky"], f"{at}.sky") if "sky" in d else None
    positions = DEFAULT_POSITIONS
    if "positions" in d:
        p = d["positions"]
        if not isinstance(p, list) or not p:
            raise ValueError(f"{at}.positions: expected a non-empty list of [x, y] pairs, found {p!r}")
        positions = tuple(_position(xy, f"{at}.positions[{i}]") for i, xy in enumerate(p))
    roll = parse_number(d.get("roll", 0.0), f"{at}.roll", -45.0, 45.0)
    return Environment(name=name, team=team, source=source, path=path, where=at, positions=positions,
                       roll=float(roll), sky=sky)


def _position(xy, where) -> tuple[float, float]:
    if not isinstance(xy, list) or len(xy) != 2:
        raise ValueError(f"{where}: expected [x, y] fractions of the image, found {xy!r}")
    return (float(parse_number(xy[0], f"{where}[0]", 0.0, 1.0)), float(parse_number(xy[1], f"{where}[1]", 0.0, 1.0)))


def _inside(value, where: str, base: Path) -> Path:
    """`value` as a path under `base`; refused when it is absolute or leads out of it (links included)."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where}: expected a file path, found {value!r}")
    p = Path(value)
    resolved = (base / p).resolve()
    if p.is_absolute() or not resolved.is_relative_to(base):
        raise ValueError(f"{where}: expected a path inside {base}, found {value!r}")
    return resolved


def roster_environments(value, roster_file: str, base: Path, teams) -> list[Environment]:
    """The roster's `environments` key: [] when absent (None), else the manifest it names."""
    if value is None:
        return []
    where = f"{roster_file}: environments"
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where}: expected the path of an environment manifest, found {value!r}")
    return load_manifest(base / value, teams, where)


def default_checks(registry: dict, environments) -> list[str]:
    """The checks a roster runs when it names none: every registered one, except those that read
    environments when the roster names no environment (such a roster audits as it did before them)."""
    return [cid for cid, a in registry.items() if environments or READS not in a.reads]


def loaded(environments) -> dict[str, Environment]:
    """name -> Environment, each loaded (read or rendered once; failures carry their `error`)."""
    return {e.name: e.load() for e in environments}
