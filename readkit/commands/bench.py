"""readkit bench ROSTER.toml --out DIR [--quick]: time against error for every setting that costs time.

Writes DIR/bench.json and DIR/index.html and prints the table (readkit.audit.bench has the method).
Exit codes: 0 done, 2 bad input or usage.
"""
from __future__ import annotations

import sys
from pathlib import Path

HELP = ("what accuracy costs in time: sweep resolution, spp, silhouette sizes, views, colour space and "
        "threads; writes DIR/bench.json and DIR/index.html")


def add_arguments(p) -> None:
    p.add_argument("roster", type=Path, help="roster TOML file")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: reports/<roster name>-bench/)")
    p.add_argument("--quick", action="store_true",
                   help="a 3-class subset at small sizes (about a minute on 2 cores)")


def run(args) -> int:
    from readkit.audit.bench import run_bench, table
    from readkit.commands.audit import REPORTS
    from readkit.files import check_writable_dir

    if not args.roster.is_file():
        raise ValueError(f"{args.roster}: roster file not found")
    check_writable_dir(args.out if args.out is not None else REPORTS)
    out = args.out
    if out is None:
        from readkit.inputs.roster import load_roster
        out = REPORTS / f"{load_roster(args.roster).name}-bench"
    doc = run_bench(args.roster, out, quick=args.quick,
                    progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    sys.stdout.write(table(doc))
    sys.stdout.write(f"bench: {out / 'bench.json'} and {out / 'index.html'}\n")
    return 0
