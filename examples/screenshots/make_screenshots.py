"""Make the image-only example: front-view renders of the example roster, by readkit itself.

    python examples/screenshots/make_screenshots.py [--height 128]

Writes <class>_<team>.png (RGBA, sRGB, alpha = coverage), <class>_labels.png (palette PNG: index 0
background, k = the k-th label name) and manifest.toml next to this script. Deterministic: the same
files every run. The PNGs are committed (a few KB each) so the screenshots audit needs no renderer.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image

from readkit.inputs.roster import load_roster
from reference_shading.plan import Needs
from reference_shading.render import render

HERE = Path(__file__).resolve().parent
ROSTER = HERE.parent / "tf2_roster" / "roster.toml"

# a fixed, readable palette for label maps (index 0 = background, black)
PALETTE = [(0, 0, 0), (230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48),
           (145, 30, 180), (70, 240, 240), (240, 50, 230), (210, 245, 60), (250, 190, 212),
           (0, 128, 128), (220, 190, 255), (170, 110, 40), (255, 250, 200), (128, 0, 0)]


def _toml_list(items) -> str:
    return "[" + ", ".join(f'"{x}"' for x in items) + "]"


def make(out_dir: Path = HERE, height: int = 128, spp: int = 4) -> Path:
    roster = load_roster(ROSTER)
    lines = ['# Front views of examples/tf2_roster rendered by readkit (examples/screenshots/make_screenshots.py).',
             '# Label maps: index 0 = background, k = label_names[k - 1].', '',
             f'name = "tf2_screenshots"', '']
    images = []
    for cls in roster.class_names:
        label_written = False
        for team in roster.team_names:
            r = render(roster.scene(cls, team, "front", height_px=height, spp=spp),
                       Needs(shading=True, aovs=frozenset({"coverage", "part"})))
            Image.fromarray(r.srgb, "RGBA").save(out_dir / f"{cls}_{team}.png", optimize=True)
            images.append((cls, team))
            if not label_written:
                part = r.aovs["part"]
                used = sorted(int(i) for i in np.unique(part) if i >= 0)
                names = [r.part_names[i] for i in used]
                index = np.zeros(part.shape, np.uint8)
                for k, i in enumerate(used, start=1):
                    index[part == i] = k
                im = Image.fromarray(index, "P")
                flat = [c for rgb in (PALETTE * 16)[:256] for c in rgb]
                im.putpalette(flat)
                im.save(out_dir / f"{cls}_labels.png", optimize=True)
                roles = roster.part_roles(cls)
                role_txt = ", ".join(f"{k} = {_toml_list(v)}" for k, v in roles.items())
                lines += [f"[classes.{cls}]", f'labels = "{cls}_labels.png"',
                          f"label_names = {_toml_list(names)}", f"roles = {{ {role_txt} }}", ""]
                label_written = True
    for cls, team in images:
        lines += ["[[images]]", f'class = "{cls}"', f'team = "{team}"', 'view = "front"',
                  f'image = "{cls}_{team}.png"', ""]
    path = out_dir / "manifest.toml"
    path.write_text("\n".join(lines))
    return path


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--height", type=int, default=128)
    ap.add_argument("--spp", type=int, default=4)
    args = ap.parse_args()
    print(make(HERE, args.height, args.spp))
