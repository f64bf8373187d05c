"""Image manifests: which screenshot or concept painting is which class, team and view.

The analyzers that need no geometry (team, silhouette, value, chest, rim; shadow hue as an
estimate) run on plain RGBA images with an optional label map. A manifest (TOML) names them:

    name = "tf2_screenshots"

    [classes.scout]                          # optional per class: a label map shared by its images
    labels = "scout_labels.png"              # 8-bit grey or palette PNG: 0 = background,
    label_names = ["feet", "legs", ...]      #   k = label_names[k - 1]
    roles = { feet = ["feet"], chest = ["chest"], weapon = ["weapon"] }   # default: role = label

    [[images]]
    class = "scout"
    team = "red"
    view = "front"                           # default "front"
    image = "scout_red.png"                  # RGBA (alpha = coverage), or RGB with one of:
    mask = "scout_red_mask.png"              #   a grey image, white (>= 128) where the figure is
    background = "#7F7F7F"                   #   or the flat background colour (sRGB) to key out:
                                             #   pixels within BACKGROUND_TOLERANCE of it (per 8-bit
                                             #   channel) are background
    labels = "scout_labels.png"              # optional per image, overrides the class's
    label_names = [...]

An RGB image (a screenshot, concept art, a JPEG) with neither `mask` nor `background` has no figure
to measure: its checks are incomplete with that reason (the whole rectangle is never the figure).

Paths are relative to the manifest. Errors are ValueErrors "<file>: <dotted.key>: <what>" as for
the roster file; unknown keys are errors. `load_image_manifest(path) -> (name, [ImageEntry])`.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reference_shading.scene import VIEW_YAW
from reference_shading.scene_io import check_keys, parse_choice, parse_colour, read_toml

_TOP_KEYS = {"name", "classes", "images"}
_CLASS_KEYS = {"labels", "label_names", "roles"}
_IMAGE_KEYS = {"class", "team", "view", "image", "labels", "label_names", "roles", "mask", "background"}
BACKGROUND_TOLERANCE = 12      # 8-bit sRGB levels per channel: JPEG noise on a flat backdrop stays inside


class NoFigure(ValueError):
    """An image whose figure cannot be told from its background (no alpha, mask or background)."""


@dataclass
class ImageEntry:
    """One image: its class, team, view, RGBA file, optional label map (file + names) and roles."""

    class_name: str
    team: str
    view: str
    image: Path
    labels: Path | None = None
    label_names: list[str] = field(default_factory=list)
    roles: dict[str, list[str]] = field(default_factory=dict)
    mask: Path | None = None                 # grey image, white = figure (for images without alpha)
    background: str | None = None            # "#RRGGBB" to key out (for images without alpha)

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.class_name, self.team, self.view)

    def frame(self):
        """The image as a readkit Frame: linear RGB (sRGB-decoded), alpha in [0,1], labels
        (H,W) int with -1 background, source "image"."""
        from readkit.analyzers.base import Frame
        from reference_shading.textures import read_image

        arr = read_image(self.image, f"{self.image.name}", colour=True)
        grey = arr.shape[2] in (1, 2)
        rgb = np.repeat(arr[..., :1], 3, axis=2) if grey else arr[..., :3]
        if arr.shape[2] in (2, 4):
            alpha = arr[..., -1]
        elif self.mask is not None:
            alpha = self._mask_alpha(arr.shape[:2])
        elif self.background is not None:
            alpha = self._keyed_alpha(rgb)
        else:
            raise NoFigure(f"{self.image.name} has no alpha channel: give mask = \"<file>\" (white = figure) or "
                           "background = \"#RRGGBB\" in its [[images]] table, so the figure can be told from "
                           "the background")
        labels = None
        if self.labels is not None:
            labels = read_label_map(self.labels, len(self.label_names), str(self.labels.name))
            if labels.shape != alpha.shape:
                raise ValueError(f"{self.labels}: label map is {labels.shape[1]}x{labels.shape[0]}, "
                                 f"the image {alpha.shape[1]}x{alpha.shape[0]}")
        return Frame(rgb=np.ascontiguousarray(rgb, np.float32), alpha=np.ascontiguousarray(alpha, np.float32),
                     labels=labels, label_names=list(self.label_names), roles=dict(self.roles),
                     source="image")


    def _mask_alpha(self, shape) -> np.ndarray:
        from reference_shading.textures import read_image

        m = read_image(self.mask, f"{self.mask.name}", colour=False)
        if m.shape[:2] != shape:
            raise ValueError(f"{self.mask}: mask is {m.shape[1]}x{m.shape[0]}, the image {shape[1]}x{shape[0]}")
        return (m[..., 0] >= 0.5).astype(np.float32)

    def _keyed_alpha(self, rgb_linear) -> np.ndarray:
        """1 where the pixel differs from `background` by more than BACKGROUND_TOLERANCE levels."""
        from reference_shading.colour import hex_to_linear, linear_to_srgb8

        bg = linear_to_srgb8(np.asarray(hex_to_linear(self.background), np.float64)).astype(np.int16)
        diff = np.abs(linear_to_srgb8(rgb_linear).astype(np.int16) - bg).max(axis=-1)
        return (diff > BACKGROUND_TOLERANCE).astype(np.float32)


class _Refused(ValueError):
    """A file PIL can open that the manifest reader will not take (mode, size)."""


def read_label_map(path: Path, n_labels: int, where: str) -> np.ndarray:
    """8-bit grey or palette PNG -> (H,W) int32: pixel value k -> k - 1 (0 -> -1 background).
    Values above n_labels are an error naming the file."""
    from PIL import Image

    from reference_shading import textures

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            Image.MAX_IMAGE_PIXELS = textures.MAX_PIXELS
            with Image.open(path) as im:
                if im.size[0] * im.size[1] > textures.MAX_PIXELS:
                    raise _Refused(f"label map is {im.size[0]}x{im.size[1]}, above the safety limit of "
                                   f"{textures.MAX_PIXELS} pixels")
                if im.mode not in ("L", "P"):
                    raise _Refused(f"label map must be an 8-bit grey or palette PNG, found mode {im.mode}")
                idx = np.asarray(im, dtype=np.int32)          # palette images give the indices
    except _Refused as exc:
        raise ValueError(f"{where}: {exc}") from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise ValueError(f"{where}: label map is above the safety limit of {textures.MAX_PIXELS} pixels") from None
    except Exception as exc:
        raise ValueError(f"{where}: cannot read label map ({type(exc).__name__}: {exc})") from None
    if idx.size and idx.max() > n_labels:
        raise ValueError(f"{where}: label map holds index {int(idx.max())}, "
                         f"but only {n_labels} label_names are given")
    return idx - 1


def load_image_manifest(path) -> tuple[str, list[ImageEntry]]:
    """Read and validate a manifest (see the module docstring) -> (name, entries in file order)."""
    from PIL import Image

    path = Path(path)
    doc = read_toml(path, _TOP_KEYS)
    f = str(path)
    name = doc.get("name", path.parent.name)
    if not isinstance(name, str) or not name:
        raise ValueError(f"{f}: name: expected a non-empty string, found {name!r}")
    base = path.parent

    classes = doc.get("classes", {})
    if not isinstance(classes, dict):
        raise ValueError(f"{f}: classes: expected a table, found {type(classes).__name__}")
    class_info = {}
    for cname, cdoc in classes.items():
        at = f"{f}: classes.{cname}"
        check_keys(cdoc, _CLASS_KEYS, at)
        class_info[cname] = _label_info(cdoc, at, base)

    images = doc.get("images")
    if not isinstance(images, list) or not images or not all(isinstance(x, dict) for x in images):
        raise ValueError(f"{f}: images: expected one or more [[images]] tables")
    entries, seen = [], set()
    for i, e in enumerate(images):
        at = f"{f}: images[{i}]"
        check_keys(e, _IMAGE_KEYS, at)
        for key in ("class", "team", "image"):
            if key not in e:
                raise ValueError(f"{at}.{key}: missing; expected a string")
            if not isinstance(e[key], str) or not e[key]:
                raise ValueError(f"{at}.{key}: expected a non-empty string, found {e[key]!r}")
        view = parse_choice(e.get("view", "front"), f"{at}.view", tuple(VIEW_YAW))
        image = base / e["image"]
        if not image.is_file():
            raise ValueError(f"{at}.image: file not found: {image}")
        own = _label_info(e, at, base)
        labels, names, roles = own if own[0] is not None else class_info.get(e["class"], (None, [], {}))
        if "roles" in e:
            roles = own[2]
        if labels is not None:
            from reference_shading import textures

            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error", Image.DecompressionBombWarning)
                    Image.MAX_IMAGE_PIXELS = textures.MAX_PIXELS
                    with Image.open(image) as a:
                        a_size = a.size
            except (Image.DecompressionBombError, Image.DecompressionBombWarning):
                raise ValueError(f"{at}.image: {image.name}: image is above the safety limit of "
                                 f"{textures.MAX_PIXELS} pixels") from None
            except Exception as exc:
                raise ValueError(f"{at}.image: cannot read {image.name} ({type(exc).__name__})") from None
            lab = read_label_map(labels, len(names), f"{at}.labels: {labels.name}")
            if (lab.shape[1], lab.shape[0]) != a_size:
                raise ValueError(f"{at}.labels: label map {labels.name} is {lab.shape[1]}x{lab.shape[0]}, "
                                 f"image {image.name} is {a_size[0]}x{a_size[1]}")
        key = (e["class"], e["team"], view)
        if key in seen:
            raise ValueError(f"{at}: a second image for class {key[0]!r}, team {key[1]!r}, view {key[2]!r}")
        seen.add(key)
        if not roles:
            roles = {n: [n] for n in names}
        mask = _file(e, "mask", at, base)
        background = None
        if "background" in e:
            parse_colour(e["background"], f"{at}.background")
            if not isinstance(e["background"], str):
                raise ValueError(f"{at}.background: expected \"#RRGGBB\", found {e['background']!r}")
            background = e["background"]
        entries.append(ImageEntry(class_name=e["class"], team=e["team"], view=view, image=image,
                                  labels=labels, label_names=list(names), roles=roles, mask=mask,
                                  background=background))
    return name, entries


def _file(d: dict, key: str, at: str, base: Path) -> Path | None:
    """The existing file that d[key] names relative to `base`, or None when the key is absent."""
    if key not in d:
        return None
    if not isinstance(d[key], str) or not d[key]:
        raise ValueError(f"{at}.{key}: expected a file path, found {d[key]!r}")
    path = base / d[key]
    if not path.is_file():
        raise ValueError(f"{at}.{key}: file not found: {path}")
    return path


def _label_info(d: dict, at: str, base: Path):
    """(labels path or None, label names, roles) from a class or image table."""
    labels = _file(d, "labels", at, base)
    names: list[str] = []
    if labels is not None:
        if "label_names" not in d:
            raise ValueError(f"{at}.label_names: missing; a label map needs the names of its indices 1..n")
    if "label_names" in d:
        names = d["label_names"]
        if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
            raise ValueError(f"{at}.label_names: expected a list of strings, found {names!r}")
        if len(set(names)) != len(names):
            raise ValueError(f"{at}.label_names: expected distinct names, found {names!r}")
        if len(names) > 255:
            raise ValueError(f"{at}.label_names: at most 255 labels fit an 8-bit map, found {len(names)}")
    roles = {}
    if "roles" in d:
        if not isinstance(d["roles"], dict):
            raise ValueError(f"{at}.roles: expected a table role = [labels], found {d['roles']!r}")
        for role, labs in d["roles"].items():
            if not isinstance(labs, list) or not all(isinstance(x, str) for x in labs):
                raise ValueError(f"{at}.roles.{role}: expected a list of label names, found {labs!r}")
            roles[role] = list(labs)
    return labels, list(names), roles
