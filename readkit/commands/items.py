"""readkit items ITEMS.toml --roster ROSTER.toml: audit workshop items on the roster's classes, writing
DIR/report.json and DIR/index.html (exit codes as `readkit audit`: 0 pass, 1 a check fails, 2 bad input
or an unreadable item)."""
from __future__ import annotations

import sys
from pathlib import Path

from readkit.commands.audit import REPORTS, _safe_dir_name, page_html
from readkit.files import check_writable_dir, write_atomic_group
from readkit.report.json_report import dumps_report
from readkit.report.terminal import Progress, verdict_table

HELP = "audit workshop items on every class they fit (Dask); writes DIR/report.json and DIR/index.html"


def add_arguments(p) -> None:
    p.add_argument("items", type=Path, help="item file (items.toml)")
    p.add_argument("--roster", type=Path, required=True, help="the roster TOML the items are for")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: reports/<item file name>/)")
    p.add_argument("--json", action="store_true", help="print report.json to stdout instead of the verdict table")
    p.add_argument("--baseline", type=Path, default=None, metavar="OLD/report.json",
                   help="mark findings new / fixed / unchanged against an earlier report")
    p.add_argument("--fail-on", choices=("new", "any"), default="any", dest="fail_on",
                   help="exit 1 on any failing check (default) or only on failures new against --baseline")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running dask scheduler (tcp://host:8786); default: a LocalCluster on this machine")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--in-process", action="store_true", dest="in_process", help="no Dask: run the jobs here, one by one")


def run(args) -> int:
    from readkit.audit.items import run_items

    if args.fail_on == "new" and args.baseline is None:
        raise ValueError("--fail-on new: needs --baseline OLD/report.json to know which failures are new")
    for what, path in (("item file", args.items), ("roster file", args.roster)):
        if not path.is_file():
            raise ValueError(f"{path}: {what} not found")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers: expected a number of processes >= 1, found {args.workers}")
    check_writable_dir(args.out if args.out is not None else REPORTS)
    progress = Progress()
    try:
        result = run_items(args.items, args.roster, scheduler=args.scheduler, workers=args.workers,
                           in_process=args.in_process, baseline=args.baseline, progress=progress)
        report = result.report
        out = args.out if args.out is not None else REPORTS / _safe_dir_name(report["roster"])
        text = dumps_report(report)
        page = page_html(result)
        write_atomic_group({out / "report.json": text, out / "index.html": page})
    finally:
        progress.close()
    sys.stdout.write(text if args.json else verdict_table(report, out))
    for reason in dict.fromkeys(c["reason"] for c in report["checks"] if c["status"] == "error"):
        print(f"readkit: error: {reason}", file=sys.stderr)
    return result.exit_code(args.fail_on)
