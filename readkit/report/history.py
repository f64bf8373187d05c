"""`readkit audit … --history DIR`: one summary per run kept in DIR, read back for the report's trend lines.

Each run adds DIR/<NNNNNN>.json (a running number, so runs sort in the order they were made; the
clock is recorded inside, never used to order):

    {"schema": "readkit.history/1", "run": N, "roster": name, "status": ..., "commit": git commit of
     the roster's folder or null, "recorded": ISO time (UTC), "summary": report["summary"]}

Reading skips files that are not such entries (a half-written or foreign file is not a run).
"""
from __future__ import annotations

import datetime
import json
import re
import subprocess
from pathlib import Path

from readkit.files import write_atomic
from readkit.report.summary import summary_document

SCHEMA = "readkit.history/1"
KEEP_SHOWN = 12                       # runs shown in a trend line
_NAME = re.compile(r"^(\d{6})\.json$")


def git_commit(folder) -> str | None:
    """The commit checked out in `folder`'s git work tree (HEAD, with "+dirty" when it has changes),
    or None when it is not in one or git is not installed."""
    try:
        head = subprocess.run(["git", "-C", str(folder), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(folder), "status", "--porcelain", "--untracked-files=no", "."],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if dirty.returncode == 0 and dirty.stdout.strip() else "")


def _runs(folder: Path) -> list[tuple[int, Path]]:
    if not folder.is_dir():
        return []
    return sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := _NAME.match(p.name)))


def load_history(folder, roster: str | None = None, limit: int = KEEP_SHOWN) -> list[dict]:
    """The last `limit` entries of `folder` (oldest first), only those of `roster` when given."""
    out = []
    for _, path in _runs(Path(folder)):
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(doc, dict) or doc.get("schema") != SCHEMA or not isinstance(doc.get("summary"), dict):
            continue
        if roster is None or doc.get("roster") == roster:
            out.append(doc)
    return out[-limit:] if limit else out


def record_run(folder, report: dict, roster_path=None, now: datetime.datetime | None = None) -> Path:
    """Add this run's summary to `folder` (created if needed) and return the file written."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{folder}: --history: expected a folder, found a file")
    runs = _runs(folder)
    n = runs[-1][0] + 1 if runs else 1
    now = now or datetime.datetime.now(datetime.timezone.utc)
    doc = summary_document(report)
    entry = {"schema": SCHEMA, "run": n, "roster": doc["roster"], "status": doc["status"],
             "commit": git_commit(Path(roster_path).resolve().parent) if roster_path else None,
             "recorded": now.replace(microsecond=0).isoformat(), "summary": doc["summary"]}
    return write_atomic(folder / f"{n:06d}.json", json.dumps(entry, indent=1, ensure_ascii=False) + "\n")


def trends(entries: list[dict]) -> dict[str, list]:
    """check id -> its score in each entry (None where the run did not have it), and "overall"."""
    ids = list(dict.fromkeys(cid for e in entries for cid in (e["summary"].get("checks") or {})))
    out = {"overall": [(e["summary"].get("overall") or {}).get("score") for e in entries]}
    for cid in ids:
        out[cid] = [((e["summary"].get("checks") or {}).get(cid) or {}).get("score") for e in entries]
    return out


__all__ = ["KEEP_SHOWN", "SCHEMA", "git_commit", "load_history", "record_run", "trends"]
