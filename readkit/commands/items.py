"""readkit items ITEMS.toml --roster ROSTER.toml: audit workshop items on the roster's classes, writing
DIR/report.json and DIR/index.html (exit codes as `readkit audit`: 0 pass, 1 a check fails, 2 bad input
or an unreadable item; --no-html and --json as `readkit audit`'s: report.json alone).

The page is streamed to its file as the template makes it, its pictures kept in a spool file until
then (readkit.report.spool), so writing it takes memory for the small records only, however many
items; report.json and index.html are staged and then renamed together (readkit.files)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from readkit.commands.audit import REPORTS, _safe_dir_name, placeholder_html
from readkit.files import check_writable_dir, write_atomic_group
from readkit.report.json_report import dumps_report, json_clean
from readkit.report.summary import summary_document
from readkit.report.terminal import Progress, verdict_table

HELP = "audit workshop items on every class they fit (Dask); writes DIR/report.json and DIR/index.html"


def add_arguments(p) -> None:
    p.add_argument("items", type=Path, help="item file (items.toml)")
    p.add_argument("--roster", type=Path, required=True, help="the roster TOML the items are for")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: reports/<item file name>/)")
    p.add_argument("--json", action="store_true",
                   help="print the summary of report.json (status and per-check scores and counts) to stdout "
                        "instead of the verdict table; report.json itself has every finding (implies --no-html)")
    p.add_argument("--no-html", action="store_false", dest="html",
                   help="write report.json only, without building index.html (--json implies it); "
                        "an index.html left in DIR by an earlier run is removed")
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
        documents = {out / "report.json": text}
        if args.html and not args.json:
            progress("write", 1, 2, "index.html")
            documents[out / "index.html"] = page_chunks(result)     # written while staged, before either rename
        progress("write", len(documents), len(documents), str(out))
        try:
            write_atomic_group(documents)
        except PageError as exc:     # the page failed part-way (nothing renamed yet): the placeholder page instead
            _warn_placeholder(exc)
            documents[out / "index.html"] = placeholder_html(report)
            write_atomic_group(documents)
        if len(documents) == 1:
            (out / "index.html").unlink(missing_ok=True)      # a page of another run would contradict report.json
    finally:
        progress.close()
    if args.json:
        sys.stdout.write(json.dumps(json_clean(summary_document(report)), indent=2, ensure_ascii=False) + "\n")
    else:
        sys.stdout.write(verdict_table(report, out / ("index.html" if args.html else "report.json")))
    for reason in dict.fromkeys(c["reason"] for c in report["checks"] if c["status"] == "error"):
        print(f"readkit: error: {reason}", file=sys.stderr)
    return result.exit_code(args.fail_on)


class PageError(Exception):
    """The items page could not be made (its cause chained)."""


def _warn_placeholder(exc) -> None:
    print(f"readkit: warning: HTML report failed ({exc}); wrote a placeholder page", file=sys.stderr)


def page_chunks(result):
    """The items page as an iterator of text pieces, its pictures in a spool file (module
    docstring). The page model is built here; a failure in it gives the placeholder page (on
    stderr), and a failure while the pieces are made raises PageError, so that report.json is
    never lost to the page."""
    from readkit.report import html_report
    from readkit.report.spool import Spool, spooling

    spool = Spool()
    try:
        with spooling(spool):
            chunks = html_report.html_chunks(result)
    except (KeyboardInterrupt, SystemExit):
        spool.close()
        raise
    except Exception as exc:
        spool.close()
        _warn_placeholder(f"{type(exc).__name__}: {exc}")
        return iter([placeholder_html(result.report)])

    def pieces():
        try:
            yield from chunks
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:
            raise PageError(f"{type(exc).__name__}: {exc}") from exc
        finally:
            spool.close()
    return pieces()
