"""readkit render SCENE.toml --out DIR: the shaded PNG (sRGB, alpha = coverage) and the AOVs asked for."""
from __future__ import annotations

import sys
from pathlib import Path

HELP = "render a scene file with the reference shader; write the PNG and the AOVs asked for"
RENDERS = Path("reports") / "renders"   # the default DIR is RENDERS/<scene name>/ (reports/ is git-ignored)


def add_arguments(p) -> None:
    p.add_argument("scene", type=Path, help="scene TOML file")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: reports/renders/<scene name>/)")
    p.add_argument("--aov", action="append", default=[], metavar="NAME",
                   help="extra AOV to write (repeatable); adds to the scene's [output].aovs")
    p.add_argument("--threads", type=int, default=None, help="ray-casting threads (default: all cores)")


def run(args) -> int:
    from readkit.files import check_writable_dir
    from reference_shading.aov_io import write_render
    from reference_shading.plan import Needs
    from reference_shading.render import render
    from reference_shading.result import AOV_NAMES
    from reference_shading.scene_io import load_scene

    if args.threads is not None and args.threads < 0:
        raise ValueError(f"--threads: expected an integer >= 0 (0 = all cores), found {args.threads}")
    check_writable_dir(args.out or RENDERS)
    scene, aovs = load_scene(args.scene)
    for name in args.aov:
        if name not in AOV_NAMES:
            raise ValueError(f"--aov {name}: expected one of {', '.join(AOV_NAMES)}")
    result = render(scene, Needs(shading=True, aovs=frozenset(aovs) | set(args.aov)), threads=args.threads or None)
    stem = file_stem(scene.name)
    out = args.out or RENDERS / stem
    written = write_render(result, out, stem)
    stages = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in result.timings.items())
    print(f"{scene.name}: {scene.camera.width}x{scene.camera.height}, {scene.camera.spp} spp; plan: "
          f"{' > '.join(result.plan.passes)}; {stages}", file=sys.stderr)
    for path in written:
        print(path)
    return 0


def file_stem(name: str) -> str:
    """The scene name as one safe file name: path separators, control and reserved characters
    become "_", leading dots are dropped (a name like "../x" cannot write outside --out)."""
    s = "".join("_" if ch in '/\\:*?"<>|' or ord(ch) < 32 else ch for ch in str(name)).strip().lstrip(".")
    return s or "scene"
