"""Writing a Render to disk: the sRGB PNG, AOVs as one .npz and as viewable PNGs, the plan as JSON."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .result import Render


def _save_png(path: Path, array: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(array).save(path, format="PNG", optimize=False)


def aov_preview(name: str, data: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """A viewable uint8 picture of one AOV: vectors as 0.5 + 0.5 v, scalars normalised over the mask,
    labels as a fixed colour table."""
    from .colour import linear_to_srgb8

    if data.dtype == bool:
        return (data * 255).astype(np.uint8)
    if name in ("part", "material", "face_id"):
        rng = np.random.default_rng(7)
        table = rng.integers(40, 255, size=(int(max(data.max(initial=0), 0)) + 2, 3), dtype=np.uint8)
        out = table[np.maximum(data, 0) % len(table)]
        out[data < 0] = 0
        return out
    if name == "albedo":
        return linear_to_srgb8(data)
    if data.ndim == 3 and data.shape[2] in (2, 3):
        pad = data if data.shape[2] == 3 else np.dstack([data, np.zeros(data.shape[:2])])
        out = np.clip(0.5 + 0.5 * pad, 0, 1) if name != "uv" else np.clip(pad, 0, 1)
        return (out * 255 * mask[..., None]).astype(np.uint8)
    if data.ndim == 3:  # per light: first light
        data = data[..., 0] if data.shape[2] else np.zeros(data.shape[:2])
    values = data[mask] if mask.any() else np.zeros(1)
    lo, hi = (-1.0, 1.0) if name in ("ndotl", "ndotv") else (float(values.min()), float(values.max()))
    scaled = np.clip((data - lo) / (hi - lo if hi > lo else 1.0), 0, 1) * mask
    return (scaled * 255).astype(np.uint8)


def write_render(result: Render, out_dir, stem: str) -> list[Path]:
    """Write <stem>.png, <stem>_aovs.npz, <stem>_<aov>.png per AOV and <stem>_plan.json; return the paths.

    Every file is first written as "<name>.tmp" and all are renamed over the old ones only when all
    are written: an interruption (Ctrl-C) or an error while writing leaves the previous files as they
    were and removes the temporaries.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    staged: list[Path] = []

    def stage(path: Path) -> Path:
        written.append(path)
        staged.append(path.with_name(path.name + ".tmp"))
        return staged[-1]

    try:
        _save_png(stage(out / f"{stem}.png"), result.srgb)
        extra = {k: v for k, v in result.aovs.items() if k != "coverage" or len(result.aovs) > 1}
        if extra:
            with open(stage(out / f"{stem}_aovs.npz"), "wb") as fh:
                np.savez_compressed(fh, part_names=np.array(result.part_names), **extra)
            mask = result.mask
            for name, data in extra.items():
                _save_png(stage(out / f"{stem}_{name}.png"), aov_preview(name, data, mask))
        stage(out / f"{stem}_plan.json").write_text(
            json.dumps({"plan": result.plan.to_dict(), "timings": result.timings}, indent=2) + "\n")
    except BaseException:
        for tmp in staged:
            tmp.unlink(missing_ok=True)
        raise
    for tmp, path in zip(staged, written):
        os.replace(tmp, path)
    return written
