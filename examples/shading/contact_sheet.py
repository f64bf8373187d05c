"""Every shading model side by side, on a sphere and on a simple figure, under one rig.

    python examples/shading/contact_sheet.py [--out examples/shading/_build/contact_sheet.png]

Loads sphere_tf2.toml and figure_tf2.toml (same rig and material), swaps only the material's shading
model, renders each with the reference shader and writes one labelled sheet.
"""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from reference_shading.plan import Needs  # noqa: E402
from reference_shading.render import render  # noqa: E402
from reference_shading.scene_io import load_scene  # noqa: E402
from reference_shading.visibility import Visibility  # noqa: E402

HERE = Path(__file__).resolve().parent
MODELS = [("Lambert", "lambert", "engine"), ("Half Lambert", "half_lambert", "engine"), ("Gooch", "gooch", "engine"),
          ("Lake (cel)", "lake", "engine"), ("X-Toon", "xtoon", "engine"), ("TF2 engine", "tf2", "engine"),
          ("TF2 paper", "tf2", "paper")]


def sheet(out: Path) -> Path:
    scenes = [load_scene(HERE / name)[0] for name in ("sphere_tf2.toml", "figure_tf2.toml")]
    fig, axes = plt.subplots(len(scenes), len(MODELS), figsize=(2.0 * len(MODELS), 2.4 * len(scenes)), dpi=100,
                             facecolor="#7f7f7f")
    for row, scene in enumerate(scenes):
        vis = Visibility(scene.geometry)
        for col, (label, model, variant) in enumerate(MODELS):
            materials = [dataclasses.replace(m, model=model, variant=variant) for m in scene.materials]
            result = render(dataclasses.replace(scene, materials=materials), Needs(), visibility=vis)
            ax = axes[row, col]
            ax.imshow(result.srgb, interpolation="nearest")
            ax.set_axis_off()
            if row == 0:
                ax.set_title(label, fontsize=10, color="white")
    fig.suptitle("readkit reference shader: one rig, every model", color="white")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, facecolor=fig.get_facecolor(), metadata={"Software": None})
    plt.close(fig)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=HERE / "_build" / "contact_sheet.png")
    print(sheet(p.parse_args().out))


if __name__ == "__main__":
    main()
