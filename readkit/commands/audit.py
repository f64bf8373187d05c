"""readkit audit ROSTER.toml: render what the checks need, measure, write DIR/report.json and DIR/index.html.

Exit codes (ARCHITECTURE.md): 0 nothing fails (warnings allowed), 1 a check fails (with
--fail-on new: a failure that is new against --baseline), 2 bad input or usage — an unreadable
class still leaves a report of everything else, with the unreadable parts as error findings.
"""
from __future__ import annotations

import html
import json
import sys
import webbrowser
from pathlib import Path

from readkit.audit import run_audit
from readkit.files import check_writable_dir, write_atomic_group
from readkit.report import history
from readkit.report.json_report import dumps_report, json_clean
from readkit.report.summary import summary_document
from readkit.report.terminal import Progress, verdict_table

HELP = "audit a roster: does it read? writes DIR/report.json and DIR/index.html; exit 0 pass, 1 fail, 2 bad input"
REPORTS = Path("reports")            # the default DIR is REPORTS/<roster name>/


def add_arguments(p) -> None:
    p.add_argument("roster", type=Path, help="roster TOML file (or an image manifest)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: reports/<roster name>/)")
    p.add_argument("--json", action="store_true",
                   help="print the summary of report.json (status and per-check scores and counts) to stdout "
                        "instead of the verdict table; report.json itself has every finding")
    p.add_argument("--baseline", type=Path, default=None, metavar="OLD/report.json",
                   help="mark findings new / fixed / unchanged against an earlier report")
    p.add_argument("--only", default=None, metavar="IDS", help="comma-separated check ids to run")
    p.add_argument("--fail-on", choices=("new", "any"), default="any", dest="fail_on",
                   help="exit 1 on any failing check (default) or only on failures new against --baseline")
    p.add_argument("--no-accuracy", action="store_false", dest="accuracy",
                   help="skip the coarse second run that gives every finding its accuracy figure (faster)")
    p.add_argument("--no-html", action="store_false", dest="html",
                   help="write report.json only, without building index.html (--json implies it); "
                        "an index.html left in DIR by an earlier run is removed")
    p.add_argument("--history", type=Path, default=None, metavar="DIR",
                   help="keep this run's summary in DIR and show each check's score over the last runs")
    p.add_argument("--open", action="store_true", dest="open_report",
                   help="open index.html in the default browser when done")


def placeholder_html(report: dict) -> str:
    """A minimal page when the HTML report could not be written: verdict and a pointer to report.json."""
    rows = "".join(f"<li>{html.escape(c['key'])}: {html.escape(c['status'])}</li>"
                   for c in report["checks"] if c["status"] != "pass")
    return ("<!doctype html><html><head><meta charset=\"utf-8\"><title>readkit report: "
            f"{html.escape(str(report.get('roster', '')))}</title></head><body>"
            f"<h1>{html.escape(str(report.get('roster', '')))}: {html.escape(report['status'])}</h1>"
            "<p>The full HTML report is not available in this build; report.json has every finding.</p>"
            f"<ul>{rows}</ul></body></html>\n")


def render_html(result, history=None) -> str:
    """readkit.report.html_report.render_html, imported only when a page is built (jinja2, matplotlib)."""
    from readkit.report import html_report

    return html_report.render_html(result, history=history)


def page_html(result, trend=None) -> str:
    """readkit.report.html_report.render_html(result); an error inside the HTML writer is reported on
    stderr and the placeholder page is written instead, so that report.json is never lost to it."""
    try:
        return render_html(result, history=trend)
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as exc:  # the JSON report must not be lost to an HTML problem
        print(f"readkit: warning: HTML report failed ({type(exc).__name__}: {exc}); wrote a placeholder page",
              file=sys.stderr)
        return placeholder_html(result.report)


def run(args) -> int:
    if args.fail_on == "new" and args.baseline is None:
        raise ValueError("--fail-on new: needs --baseline OLD/report.json to know which failures are new")
    if not args.roster.is_file():
        raise ValueError(f"{args.roster}: roster file not found")
    check_writable_dir(args.out if args.out is not None else REPORTS)
    if args.history is not None:
        check_writable_dir(args.history)
    progress = Progress()
    try:
        result = run_audit(args.roster, only=args.only, baseline=args.baseline, progress=progress,
                           accuracy=args.accuracy)
        report = result.report
        out = args.out if args.out is not None else REPORTS / _safe_dir_name(report["roster"])
        text = dumps_report(report)
        trend = None
        if args.history is not None:           # the earlier runs, then this one
            now = {"roster": report["roster"], "status": report["status"], "commit": None,
                   "summary": summary_document(report)["summary"]}
            trend = [*history.load_history(args.history, report["roster"], history.KEEP_SHOWN - 1), now]
        documents = {out / "report.json": text}
        if args.html and not args.json:
            progress("write", 1, 2, "index.html")
            documents[out / "index.html"] = page_html(result, trend)   # both exist before either file is replaced
        progress("write", len(documents), len(documents), str(out))
        write_atomic_group(documents)
        if len(documents) == 1:
            (out / "index.html").unlink(missing_ok=True)      # a page of another run would contradict report.json
        if args.history is not None:
            history.record_run(args.history, report, args.roster)
    finally:
        progress.close()
    if args.json:
        sys.stdout.write(json.dumps(json_clean(summary_document(report)), indent=2, ensure_ascii=False) + "\n")
    else:
        sys.stdout.write(verdict_table(report, out / ("index.html" if args.html else "report.json")))
    if args.open_report and args.html and not args.json:
        webbrowser.open((out / "index.html").resolve().as_uri())
    for reason in dict.fromkeys(c["reason"] for c in report["checks"] if c["status"] == "error"):
        print(f"readkit: error: {reason}", file=sys.stderr)
    return result.exit_code(args.fail_on)


def _safe_dir_name(name: str) -> str:
    """The roster name as one folder name (path separators and leading dots replaced)."""
    s = "".join("_" if ch in '/\\:*?"<>|' or ord(ch) < 32 else ch for ch in str(name)).strip().lstrip(".")
    return s or "roster"
