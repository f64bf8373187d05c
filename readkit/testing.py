"""Threshold assertions for a studio's own tests (docs/testing.md has an example).

    from readkit.testing import assert_reads
    assert_reads("art/roster.toml", ids=["team_separation"], min_score=80)

Use the pytest fixtures with ``pytest_plugins = ["readkit.testing"]`` in a conftest.py:

- ``roster_audit``: session-scoped factory; ``roster_audit(path)`` runs the audit of that roster
  once per test session and returns the cached AuditResult afterwards.
- ``audit_fixture(path)``: makes a session-scoped fixture for one roster
  (``roster = audit_fixture("art/roster.toml")`` at module level of a conftest or test file).

`reduced_roster(...)` writes a smaller, faster copy of a roster (fewer classes, views, sizes, lower
resolution) for quick tests and CI smoke runs.
"""
from __future__ import annotations

import math
import shutil
from pathlib import Path

from .audit_result import AuditResult

PASSING = ("pass", "warn")
_CACHE: dict = {}


# ----------------------------------------------------------------------------------- running audits

def cached_audit(path, only=None, cache: dict | None = None) -> AuditResult:
    """run_audit(path, only=only), once per (resolved path, only) in `cache` (default: this module's)."""
    from .audit import run_audit

    cache = _CACHE if cache is None else cache
    only_key = None if only is None else (only if isinstance(only, str) else ",".join(only))
    key = (str(Path(path).resolve()), only_key)
    if key not in cache:
        cache[key] = run_audit(path, only=only)
    return cache[key]


def report_of(report_or_roster) -> dict:
    """The report.json dict of an AuditResult, a report dict, a report.json path, or a roster path
    (which is audited, cached)."""
    if isinstance(report_or_roster, AuditResult):
        return report_or_roster.report
    if isinstance(report_or_roster, dict):
        if "checks" not in report_or_roster:
            raise ValueError("report: expected a readkit report dict with 'checks'")
        return report_or_roster
    path = Path(report_or_roster)
    if path.suffix.lower() == ".json":
        from .report_json import load_report
        return load_report(path)
    return cached_audit(path).report


# ----------------------------------------------------------------------------------- assertions

def describe_finding(c: dict, min_score: float | None = None) -> str:
    """One line naming the check, subject, team, view, value with unit, threshold, score (and the
    min_score it is below, if given and below), status and reason."""
    where = " ".join(f"{k} {c[k]}" for k in ("team", "view") if c.get(k))
    value = "no value" if c.get("value") is None else f"{c['value']:g} {c.get('unit', '')}".rstrip()
    thr = c.get("threshold")
    if thr:
        sign = "≥" if thr.get("direction") == "higher_is_better" else "≤"
        threshold = f"threshold good {sign} {thr['good']:g}, poor {thr['poor']:g}"
    else:
        threshold = "no threshold"
    score = "score -" if c.get("score") is None else f"score {c['score']:.0f}"
    if min_score is not None and c.get("score") is not None and c["score"] < min_score:
        score += f", below min_score {min_score:g}"
    reason = f": {c['reason']}" if c.get("reason") else ""
    return (f"{c['id']}: {c['subject']}{' ' + where if where else ''}: {value} ({threshold}; {score}) "
            f"is {c['status']}{reason}")


def failing_findings(report: dict, ids=None, min_score=None, statuses=PASSING) -> list[dict]:
    """Findings of the checks `ids` (all when None) whose status is not in `statuses` or whose score
    is below `min_score` (findings without a score — no threshold — are judged by status only)."""
    ids = [ids] if isinstance(ids, str) else ids
    chosen = [c for c in report["checks"] if ids is None or c["id"] in ids]
    bad = []
    for c in chosen:
        if c["status"] not in statuses:
            bad.append(c)
        elif min_score is not None and c.get("score") is not None and c["score"] < min_score:
            bad.append(c)
    return bad


def assert_reads(report_or_roster, ids=None, min_score=None, statuses=PASSING) -> dict:
    """Assert that the roster reads: every finding of the checks `ids` (default all) has a status in
    `statuses` (default pass or warn) and, when `min_score` is given, a score of at least min_score.

    report_or_roster: AuditResult, report dict, path to a report.json, or path to a roster (audited
    once per session and cached). Raises AssertionError whose message has one line per failing
    finding (describe_finding), and when an id in `ids` has no finding at all. Returns the report.
    """
    report = report_of(report_or_roster)
    ids_list = [ids] if isinstance(ids, str) else (None if ids is None else list(ids))
    problems = []
    if ids_list is not None:
        present = {c["id"] for c in report["checks"]}
        for cid in ids_list:
            if cid not in present:
                problems.append(f"{cid}: no findings in the report of {report.get('roster', '?')} "
                                f"(was the check run? see --only / the roster's checks)")
    bad = failing_findings(report, ids_list, min_score, statuses)
    problems += [describe_finding(c, min_score) for c in bad]
    if problems:
        want = f"status in {tuple(statuses)}" + (f" and score ≥ {min_score:g}" if min_score is not None else "")
        n = len([c for c in report["checks"] if ids_list is None or c["id"] in ids_list])
        head = f"{report.get('roster', '?')}: {len(bad)} of {n} findings do not read ({want}):"
        raise AssertionError("\n".join([head] + [f"  {p}" for p in problems]))
    return report


# ----------------------------------------------------------------------------------- pytest fixtures

try:
    import pytest
except ImportError:          # assert_reads works without pytest; the fixtures need it
    pytest = None

if pytest is not None:
    @pytest.fixture(scope="session")
    def roster_audit():
        """Session-scoped factory: roster_audit(path, only=None) -> AuditResult, cached per path."""
        cache: dict = {}

        def run(path, only=None) -> AuditResult:
            return cached_audit(path, only=only, cache=cache)
        return run


def audit_fixture(path, *, only=None, scope: str = "session"):
    """A pytest fixture (default session-scoped) whose value is the AuditResult of the roster at
    `path` (relative paths resolved against the current directory when the fixture first runs)."""
    if pytest is None:
        raise RuntimeError("audit_fixture needs pytest")

    @pytest.fixture(scope=scope)
    def _audit():
        return cached_audit(path, only=only)
    return _audit


# ----------------------------------------------------------------------------------- small rosters

def reduced_roster(roster_path, out_dir, *, classes=None, views=None, silhouette_sizes=None,
                   height_px=None, spp=None, thumbnail_px=None, copy_meshes=True, name=None,
                   edit=None) -> Path:
    """Write a smaller copy of a roster into out_dir/roster.toml and return its path.

    classes / views / silhouette_sizes: keep only these (in the roster's order for classes);
    height_px, spp, thumbnail_px: quality overrides; name: a new roster name. copy_meshes: copy each
    kept class's mesh (and sidecar) into out_dir/meshes/ and point at it (so a test can break one),
    else point at the original by absolute path. `edit(doc)` may change the parsed TOML dict before
    it is written. Texture paths are made absolute. The roster's `generate` is run first (by loading
    it) and dropped from the copy.
    """
    import tomllib

    from .roster import load_roster

    src = Path(roster_path)
    load_roster(src)                      # validates and builds generated meshes
    doc = tomllib.loads(src.read_text(encoding="utf-8"))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc.pop("generate", None)
    if name is not None:
        doc["name"] = name
    if views is not None:
        doc["views"] = list(views)
    if silhouette_sizes is not None:
        doc["silhouette_sizes"] = [int(s) for s in silhouette_sizes]
    q = doc.setdefault("quality", {})
    for k, v in (("height_px", height_px), ("spp", spp), ("thumbnail_px", thumbnail_px)):
        if v is not None:
            q[k] = int(v)
    all_classes = doc.get("classes", {})
    keep = list(all_classes) if classes is None else [c for c in all_classes if c in set(classes)]
    missing = [c for c in (classes or []) if c not in all_classes]
    if missing:
        raise ValueError(f"{src}: classes.{missing[0]}: no such class")
    doc["classes"] = {c: dict(all_classes[c]) for c in keep}
    for c, cdoc in doc["classes"].items():
        for key in ("mesh", "sidecar"):
            if key not in cdoc:
                continue
            orig = (src.parent / cdoc[key]).resolve()
            if copy_meshes:
                dst = out_dir / "meshes" / f"{c}{''.join(orig.suffixes) or orig.suffix}"
                if key == "sidecar":
                    dst = out_dir / "meshes" / f"{c}.sidecar{orig.suffix}"
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(orig, dst)
                cdoc[key] = dst.relative_to(out_dir).as_posix()
            else:
                cdoc[key] = orig.as_posix()
    _absolute_textures(doc, src.parent)
    if edit is not None:
        edit(doc)
    path = out_dir / "roster.toml"
    path.write_text(toml_dumps(doc), encoding="utf-8")
    return path


# Material keys whose string value is an image path (see reference_shading.scene_io.material_from_dict):
# the *_texture keys, a warp ramp given as an image, and an X-Toon params.texture.
_TEXTURE_KEYS = {"warp", "texture"}


def _absolute_textures(doc, base: Path) -> None:
    """Make string values of image keys (names ending in _texture or _map, 'warp', 'texture') that
    name existing files relative to the roster absolute, in place."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            if isinstance(v, str) and (k in _TEXTURE_KEYS or k.endswith(("_texture", "_map"))):
                p = base / v
                if p.is_file():
                    doc[k] = p.resolve().as_posix()
            else:
                _absolute_textures(v, base)
    elif isinstance(doc, list):
        for v in doc:
            _absolute_textures(v, base)


# ----------------------------------------------------------------------------------- a small TOML writer

_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _toml_string(s: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters (U+0000-U+001F, U+007F) escaped."""
    out = []
    for ch in s:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_key(k: str) -> str:
    if k and k.isascii() and all(ch.isalnum() or ch in "-_" for ch in k):
        return k
    return _toml_string(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise ValueError(f"toml: cannot write a value of type {type(v).__name__}")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def toml_dumps(doc: dict, _prefix: str = "") -> str:
    """A TOML text for a dict of the kinds tomllib reads (tables, arrays of tables, scalars, arrays)."""
    lines = []
    tables = []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif _is_table_array(v):
            tables.append((k, v))
        else:
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        full = f"{_prefix}{_toml_key(k)}"
        if isinstance(v, dict):
            out += f"\n[{full}]\n" + toml_dumps(v, full + ".")
        else:
            for item in v:
                out += f"\n[[{full}]]\n" + toml_dumps(item, full + ".")
    return out


__all__ = ["assert_reads", "audit_fixture", "cached_audit", "describe_finding", "failing_findings",
           "reduced_roster", "report_of", "toml_dumps"] + (["roster_audit"] if pytest is not None else [])
