"""The audit: roster -> render plan -> renders -> Frames -> analyzers -> findings -> report.json document.

`run_audit(roster_path)` is what `readkit audit` runs (ARCHITECTURE.md, "Data flow"):

1. load   the roster (readkit.roster.load_roster; a bad roster file is a ValueError: nothing to audit).
2. plan   from what the requested analyzers need (Analyzer.needs): shaded frames per class × team ×
          view at quality.height_px / quality.spp with the union of the AOVs the frame analyzers
          read; coverage only (COVERAGE_ONLY) per class × view × silhouette size for analyzers with
          needs_silhouettes; thumbnails at quality.thumbnail_px for the checks that read them
          (THUMBNAIL_CHECKS). One Visibility per class geometry, reused across teams, views, sizes.
3. render each class; a class whose mesh cannot be loaded or rendered becomes one "error" finding
          per check that would have used it (reason names the file), and the rest is audited.
4. analyze each check with the roster-level thresholds (Roster.thresholds_for(None, id, defaults));
          findings of a class with its own [classes.<c>.thresholds.<id>] are re-graded with those.
          An analyzer that raises becomes an "error" finding for that check.
5. report  readkit.report_json.build_report (sorted, rounded, deterministic apart from timings).
"""
from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Callable

import numpy as np

from . import __version__
from .analyzers import all_analyzers
from .analyzers.base import Frame, Inputs, Measurement, Threshold
from .audit_result import AuditResult
from .report_json import build_report, json_clean, load_report
from reference_shading.plan import COVERAGE_ONLY, Needs

THUMBNAIL_CHECKS = frozenset({"team_separation"})   # checks that read Inputs.thumbnails
FRAME_AOVS = ("ndotl", "albedo", "normal", "ndotv")  # AOVs handed to Frame.aovs when rendered
PREVIEW_CVD = ("protan", "deutan", "tritan")         # full-severity CVD previews for the HTML report

Progress = Callable[[str, int, int, str], None]      # (stage, done, total, label)


def one_line(exc: BaseException) -> str:
    """The exception as one line of text (its message, whitespace collapsed; the type if empty)."""
    text = str(exc) or type(exc).__name__
    if isinstance(exc, OSError) and getattr(exc, "filename", None):
        text = f"{exc.filename}: {exc.strerror or text}"
    return " ".join(text.split())


def relative_text(text: str, base: Path) -> str:
    """`text` with the roster folder prefix (absolute or as given) removed from the paths in it,
    so that paths in the report read relative to the roster file."""
    prefixes = {str(base.resolve()), str(base)}
    for p in sorted(prefixes, key=len, reverse=True):
        if p not in ("", "."):
            text = text.replace(p.rstrip("/") + "/", "")
    return text


# ----------------------------------------------------------------------------------------- planning

@dataclasses.dataclass(frozen=True)
class RenderPlan:
    """Which renders the requested checks need (before any ray is cast)."""

    frame_needs: Needs | None        # shaded frames per class × team × view (None: no frames needed)
    thumbnail_needs: Needs | None    # thumbnails per class × team × view at thumbnail_px
    silhouettes: bool                # coverage-only masks per class × view × size

    def to_dict(self) -> dict:
        def needs(n):
            return None if n is None else {"shading": n.shading, "aovs": sorted(n.aovs)}
        return {"frames": needs(self.frame_needs), "thumbnails": needs(self.thumbnail_needs),
                "silhouettes": needs(COVERAGE_ONLY) if self.silhouettes else None}


def plan_renders(analyzers: dict) -> RenderPlan:
    """Union of Analyzer.needs of the frame analyzers; silhouettes for needs_silhouettes ones;
    thumbnails for THUMBNAIL_CHECKS. Frames always carry coverage (alpha) and part labels when any
    analyzer asks for "part"."""
    frame = None
    thumb = None
    sil = False
    for a in analyzers.values():
        if a.needs_silhouettes:
            sil = True
            continue
        n = a.needs | Needs(shading=True, aovs=frozenset({"coverage"}))
        frame = n if frame is None else frame | n
        if a.id in THUMBNAIL_CHECKS:
            thumb = n if thumb is None else thumb | n
    return RenderPlan(frame_needs=frame, thumbnail_needs=thumb, silhouettes=sil)


def select_analyzers(only, roster_checks) -> dict:
    """id -> Analyzer for the requested ids (`only`: iterable or comma-separated string; default the
    roster's `checks`), in registry order. Unknown id: ValueError naming it and the known ids."""
    registry = all_analyzers()
    if only is None:
        wanted = list(roster_checks)
        where = "checks"
    else:
        wanted = [s.strip() for s in (only.split(",") if isinstance(only, str) else only)]
        wanted = [s for s in wanted if s]
        where = "--only"
        if not wanted:
            raise ValueError(f"--only: expected comma-separated check ids ({', '.join(registry)}), found none")
    for w in wanted:
        if w not in registry:
            raise ValueError(f"{where}: unknown check id {w!r} (known: {', '.join(registry)})")
    return {k: a for k, a in registry.items() if k in wanted}


# ----------------------------------------------------------------------------------------- frames

def key_light_index(lights) -> int:
    """Index of the rig's light named "key", else 0."""
    for i, light in enumerate(lights):
        if getattr(light, "name", "") == "key":
            return i
    return 0


def frame_from_render(render, roles: dict, key_light: int) -> Frame:
    """A Frame (readkit.analyzers.base) from a reference_shading Render: rgb = linear, alpha =
    coverage, labels = aovs["part"] (when rendered), label_names = part_names, aovs = FRAME_AOVS."""
    alpha = np.asarray(render.coverage, dtype=np.float32)
    rgb = render.linear if render.linear is not None else np.zeros(alpha.shape + (3,), np.float32)
    labels = render.aovs.get("part")
    return Frame(rgb=rgb, alpha=alpha, labels=labels, label_names=list(render.part_names),
                 roles={k: list(v) for k, v in roles.items()},
                 aovs={k: render.aovs[k] for k in FRAME_AOVS if k in render.aovs},
                 source="render", key_light=int(key_light))


def rgba8(rgb_linear, alpha) -> np.ndarray:
    """(H,W,4) uint8 sRGB with alpha from coverage (for the HTML report)."""
    from reference_shading.colour import linear_to_srgb8

    a = np.round(np.clip(np.nan_to_num(alpha), 0, 1) * 255).astype(np.uint8)
    return np.dstack([linear_to_srgb8(np.nan_to_num(np.asarray(rgb_linear, np.float64))), a])


@dataclasses.dataclass
class _Rendered:
    frames: dict = dataclasses.field(default_factory=dict)
    thumbnails: dict = dataclasses.field(default_factory=dict)
    silhouettes: dict = dataclasses.field(default_factory=dict)
    renders: dict = dataclasses.field(default_factory=dict)          # RGBA8 of frames
    thumb_rgba: dict = dataclasses.field(default_factory=dict)
    broken: dict = dataclasses.field(default_factory=dict)           # class -> reason
    counts: dict = dataclasses.field(default_factory=dict)           # kind -> count
    passes: dict = dataclasses.field(default_factory=dict)           # kind -> {"a > b": count}
    terms: dict = dataclasses.field(default_factory=dict)            # kind -> {material: set of terms}
    notes: dict = dataclasses.field(default_factory=dict)            # kind -> set of plan notes
    timings: dict = dataclasses.field(default_factory=dict)          # "render.<kind>" -> s


def _count(r: _Rendered, kind: str, render, seconds: float) -> None:
    r.counts[kind] = r.counts.get(kind, 0) + 1
    p = " > ".join(render.plan.passes)
    r.passes.setdefault(kind, {})
    r.passes[kind][p] = r.passes[kind].get(p, 0) + 1
    for material, terms in render.plan.terms.items():
        r.terms.setdefault(kind, {}).setdefault(material, set()).update(terms)
    r.notes.setdefault(kind, set()).update(render.plan.notes)
    r.timings[f"render.{kind}"] = r.timings.get(f"render.{kind}", 0.0) + seconds
    for stage, s in render.timings.items():
        r.timings[f"render.stage.{stage}"] = r.timings.get(f"render.stage.{stage}", 0.0) + float(s)


class _VisibilityCache:
    """One Visibility per distinct face_material of a class's geometry (the teams usually share one),
    closed when the class is done."""

    def __init__(self, threads):
        self.threads = threads
        self._items: list = []

    def get(self, geom):
        from reference_shading.visibility import Visibility

        for fm, v in self._items:
            if np.array_equal(fm, geom.face_material):
                return v
        v = Visibility(geom, threads=self.threads)
        self._items.append((np.asarray(geom.face_material).copy(), v))
        return v

    def close(self) -> None:
        for _, v in self._items:
            v.close()
        self._items.clear()


def _render_class(roster, cls: str, plan: RenderPlan, out: _Rendered, tick) -> dict:
    """Every render of one class (frames, thumbnails, silhouettes) into a staging dict; raises on
    the first failure so that a class is either complete or absent."""
    from reference_shading.render import render

    q = roster.quality
    teams = roster.team_names
    threads = q.threads or None
    t0 = time.perf_counter()
    roles = roster.part_roles(cls)
    geoms = {t: roster.materials_for(cls, t)[0] for t in teams}
    out.timings["render.geometry"] = out.timings.get("render.geometry", 0.0) + time.perf_counter() - t0
    staged: dict = {"frames": {}, "thumbnails": {}, "silhouettes": {}, "renders": {}, "thumb_rgba": {}}
    cache = _VisibilityCache(threads)
    try:
        for team in teams:
            vis = cache.get(geoms[team])
            for view in roster.views:
                for kind, needs, height, rgba_kind, count_kind in (
                        ("frames", plan.frame_needs, q.height_px, "renders", "shaded"),
                        ("thumbnails", plan.thumbnail_needs, q.thumbnail_px, "thumb_rgba", "thumbnail")):
                    if needs is None:
                        continue
                    t1 = time.perf_counter()
                    scene = roster.scene(cls, team, view, height_px=height, spp=q.spp)
                    rnd = render(scene, needs, visibility=vis, threads=threads)
                    frame = frame_from_render(rnd, roles, key_light_index(scene.lights))
                    staged[kind][(cls, team, view)] = frame
                    staged[rgba_kind][(cls, team, view)] = rgba8(frame.rgb, rnd.coverage)
                    _count(out, count_kind, rnd, time.perf_counter() - t1)
                    tick(f"{cls} {team} {view} {height}px")
        if plan.silhouettes:
            vis = cache.get(geoms[teams[0]])        # coverage does not depend on the team's materials
            for view in roster.views:
                for size in sorted(roster.silhouette_sizes, reverse=True):
                    t1 = time.perf_counter()
                    scene = roster.scene(cls, teams[0], view, height_px=size, spp=q.spp)
                    rnd = render(scene, COVERAGE_ONLY, visibility=vis, threads=threads)
                    staged["silhouettes"][(cls, view, int(size))] = np.asarray(rnd.coverage) >= 0.5
                    _count(out, "silhouette", rnd, time.perf_counter() - t1)
                    tick(f"{cls} {view} silhouette {size}px")
    finally:
        cache.close()
    return staged


def render_roster(roster, plan: RenderPlan, progress: Progress | None = None) -> _Rendered:
    """Render what `plan` asks for, class by class, one Visibility per class geometry reused across
    teams, views and sizes. A class that fails goes to `broken` with the reason (one line, paths
    relative to the roster) and the others carry on."""
    teams, views = roster.team_names, list(roster.views)
    per_class = (len(teams) * len(views) * ((plan.frame_needs is not None) + (plan.thumbnail_needs is not None))
                 + (len(views) * len(roster.silhouette_sizes) if plan.silhouettes else 0))
    total = per_class * len(roster.classes)
    out = _Rendered()
    done = [0]

    def tick(label: str) -> None:
        done[0] += 1
        if progress:
            progress("render", done[0], total, label)

    for cls in roster.class_names:
        class_start = done[0]
        try:
            staged = _render_class(roster, cls, plan, out, tick)
        except (KeyboardInterrupt, SystemExit, MemoryError):
            raise
        except Exception as exc:         # nothing lost: the class becomes error findings
            reason = one_line(exc)
            if not isinstance(exc, ValueError):
                reason = f"{type(exc).__name__}: {reason}"
            if "classes." not in reason:
                reason = f"{roster.path}: classes.{cls}: {reason}"
            out.broken[cls] = relative_text(reason, roster.path.parent)
            done[0] = class_start + per_class
            continue
        for kind in ("frames", "thumbnails", "silhouettes", "renders", "thumb_rgba"):
            getattr(out, kind).update(staged[kind])
    return out


# ----------------------------------------------------------------------------------------- analysis

def error_finding(check: str, subject: str, reason: str, team=None, view=None) -> Measurement:
    return Measurement(check, subject, team, view, None, "", None, "error", reason=reason)


def _metric_key(thresholds: dict[str, Threshold], thr: Threshold | None) -> str | None:
    if thr is None:
        return None
    for k, t in thresholds.items():
        if t == thr:
            return k
    return None


def regrade(m: Measurement, roster_level: dict[str, Threshold], own: dict[str, Threshold], cls: str) -> Measurement:
    """Re-grade a finding of class `cls` with the class's own thresholds (the metric whose roster-level
    threshold the analyzer used). Status pass/warn/fail follows Threshold.status; the reason notes it."""
    key = _metric_key(roster_level, m.threshold)
    if key is None or key not in own or own[key] == m.threshold:
        return m
    new = own[key]
    note = f"graded with {cls}'s own thresholds (good {new.good:g}, poor {new.poor:g})"
    if m.status not in ("pass", "warn", "fail") or m.value is None or not np.isfinite(m.value):
        return dataclasses.replace(m, threshold=new)
    status = new.status(float(m.value))
    if status == "pass":
        reason = ""
    elif m.reason and m.status != "pass":
        reason = f"{m.reason}; {note}"
    else:
        direction = "≥" if new.higher_is_better else "≤"
        reason = f"{m.value:.4g} {m.unit} (expected {direction} {new.good:g}); {note}"
    return dataclasses.replace(m, threshold=new, status=status, reason=reason)


def run_analyzer(analyzer, inputs: Inputs, roster=None) -> list[Measurement]:
    """Run one analyzer with roster-level thresholds (the analyzer's defaults when `roster` is None),
    re-grade per-class overrides; an exception becomes one error finding for the check (subject
    "roster", reason = the exception's one line)."""
    if roster is None:
        roster_level = dict(analyzer.thresholds)
    else:
        roster_level = roster.thresholds_for(None, analyzer.id, analyzer.thresholds)
    try:
        found = list(analyzer.run(inputs, roster_level))
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:
        return [error_finding(analyzer.id, "roster",
                              f"{analyzer.id} failed: {type(exc).__name__}: {one_line(exc)}")]
    if roster is None:
        return found
    out = []
    for m in found:
        if m.subject in roster.classes:
            own = roster.thresholds_for(m.subject, analyzer.id, analyzer.thresholds)
            if own != roster_level:
                m = regrade(m, roster_level, own, m.subject)
        out.append(m)
    return out


def previews(frames: dict) -> dict[str, dict]:
    """"cvd:<kind>" (full severity) and "grayscale" RGBA8 previews per (class, team, view)."""
    import warnings

    from .colour import grayscale, simulate_cvd

    out: dict[str, dict] = {f"cvd:{k}": {} for k in PREVIEW_CVD}
    out["grayscale"] = {}
    for key, fr in frames.items():
        rgb = np.clip(np.nan_to_num(np.asarray(fr.rgb, np.float64)), 0.0, 1.0)
        for k in PREVIEW_CVD:
            with warnings.catch_warnings():     # colour-science notes that tritan is an approximation
                warnings.simplefilter("ignore")
                out[f"cvd:{k}"][key] = rgba8(simulate_cvd(rgb, k, 1.0), fr.alpha)
        out["grayscale"][key] = rgba8(np.clip(grayscale(rgb), 0, 1), fr.alpha)
    return out


# ----------------------------------------------------------------------------------------- the audit

def audit_settings(roster, analyzers: dict, plan: RenderPlan, rendered: _Rendered | None) -> dict:
    """What produced the report: roster quality, views, sizes, checks run, renders per kind with the
    passes they ran, meshes (relative to the roster), readkit version."""
    s = {**roster.settings(), "checks": list(analyzers), "teams": roster.team_names,
         "classes": roster.class_names,
         "meshes": {c: spec.mesh_ref or spec.mesh.name for c, spec in roster.classes.items()},
         "readkit_version": __version__, "plan": plan.to_dict()}
    if rendered is not None:
        s["renders"] = {kind: {"count": rendered.counts.get(kind, 0), "passes": rendered.passes.get(kind, {}),
                               "terms": {m: sorted(t) for m, t in sorted(rendered.terms.get(kind, {}).items())},
                               "notes": sorted(rendered.notes.get(kind, set()))}
                        for kind in ("shaded", "thumbnail", "silhouette")}
    return s


def load_for_audit(roster_path):
    """load_roster, asking it not to fail on a missing mesh when it can (keyword check_meshes=False:
    the class then fails at geometry load time and becomes error findings, the rest is audited)."""
    import inspect

    from .roster import load_roster

    if "check_meshes" in inspect.signature(load_roster).parameters:
        return load_roster(roster_path, check_meshes=False)
    return load_roster(roster_path)


def run_audit(roster_path, *, only=None, baseline=None, progress: Progress | None = None,
              accuracy: bool = True) -> AuditResult:
    """Audit one roster file (module docstring), or an image manifest (is_image_manifest: then
    run_image_audit). `only`: check ids (iterable or "a,b"); `baseline`: an earlier report.json
    (path or dict) to mark findings new / fixed / unchanged; `progress`: called as
    progress(stage, done, total, label); `accuracy`: attach readkit.accuracy's coarse-run estimate to
    every finding. Raises ValueError for a bad roster, an unknown check id or an unreadable
    baseline; everything after loading is reported, not raised."""
    if is_image_manifest(roster_path):
        return run_image_audit(roster_path, only=only, baseline=baseline, progress=progress)
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    roster_path = Path(roster_path)
    roster = load_for_audit(roster_path)
    analyzers = select_analyzers(only, roster.checks)
    base_doc = None
    if baseline is not None:
        base_doc = baseline if isinstance(baseline, dict) else load_report(baseline)
    timings["load"] = time.perf_counter() - t_start
    if progress:
        progress("load", 1, 1, roster.name)

    t = time.perf_counter()
    plan = plan_renders(analyzers)
    rendered = render_roster(roster, plan, progress)
    timings["render"] = time.perf_counter() - t
    timings.update(rendered.timings)

    t = time.perf_counter()
    inputs = Inputs(frames=rendered.frames, silhouettes=rendered.silhouettes if plan.silhouettes else {},
                    thumbnails=rendered.thumbnails, teams=roster.team_names,
                    settings={**roster.quality.to_dict(), "views": list(roster.views),
                              "silhouette_sizes": list(roster.silhouette_sizes),
                              "colour_space": roster.quality.colour_space})
    measurements: list[Measurement] = []
    for i, (cid, analyzer) in enumerate(analyzers.items()):
        ta = time.perf_counter()
        measurements.extend(run_analyzer(analyzer, inputs, roster))
        for cls, reason in rendered.broken.items():
            measurements.append(error_finding(cid, cls, reason))
        timings[f"analyze.{cid}"] = time.perf_counter() - ta
        if progress:
            progress("analyze", i + 1, len(analyzers), cid)
    timings["analyze"] = time.perf_counter() - t

    t = time.perf_counter()
    base = roster_path.parent
    for m in measurements:
        if m.reason:
            m.reason = relative_text(m.reason, base)
    preview_images = previews(rendered.frames) if rendered.frames else {}
    settings = audit_settings(roster, analyzers, plan, rendered)
    report = build_report(roster.name, roster_path.name, measurements, timings, settings, base_doc)
    report["source"] = "roster"
    timings["report"] = time.perf_counter() - t
    if accuracy and (rendered.frames or rendered.silhouettes):
        _add_accuracy(report, roster, analyzers, timings, progress)
    timings["total"] = time.perf_counter() - t_start
    report["timings"] = json_clean(timings, 4)
    if progress:
        progress("report", 1, 1, roster.name)
    return AuditResult(report=report, measurements=measurements, renders=rendered.renders,
                       silhouettes=rendered.silhouettes, thumbnails=rendered.thumb_rgba,
                       previews=preview_images, analyzers=analyzers)


def _add_accuracy(report: dict, roster, analyzers: dict, timings: dict, progress: Progress | None = None) -> None:
    """readkit.accuracy.add_accuracy (a coarse second run); a failure there is noted in settings,
    never loses the report."""
    from .accuracy import add_accuracy

    t = time.perf_counter()
    try:
        add_accuracy(report, roster, analyzers, progress)
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:
        report["settings"]["accuracy"] = {"error": f"{type(exc).__name__}: {one_line(exc)}"}
    timings["accuracy"] = time.perf_counter() - t


# ----------------------------------------------------------------------------------------- images

NOT_FOR_IMAGES = "not applicable to images (needs geometry)"


def is_image_manifest(path) -> bool:
    """True when the TOML file at `path` is an image manifest (top-level [[images]]), not a roster.
    Unreadable or invalid files are left to the roster loader to report."""
    import tomllib

    try:
        doc = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    return isinstance(doc.get("images"), list)


def run_image_audit(manifest_path, *, only=None, baseline=None, progress: Progress | None = None) -> AuditResult:
    """Audit the images of a manifest (readkit.image_manifest): Frames from the images (source
    "image"), every analyzer with works_on_images at its default thresholds, the others one
    "incomplete" finding each ("not applicable to images (needs geometry)"). An image that cannot
    be read becomes error findings for its class, team and view; the rest is audited."""
    from .image_manifest import load_image_manifest

    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    manifest_path = Path(manifest_path)
    base = manifest_path.parent
    name, entries = load_image_manifest(manifest_path)
    analyzers = select_analyzers(only, list(all_analyzers()))
    base_doc = None
    if baseline is not None:
        base_doc = baseline if isinstance(baseline, dict) else load_report(baseline)
    timings["load"] = time.perf_counter() - t_start

    t = time.perf_counter()
    frames: dict = {}
    broken: list[tuple[tuple[str, str, str], str]] = []
    for i, e in enumerate(entries):
        try:
            frames[e.key] = e.frame()
        except (KeyboardInterrupt, SystemExit, MemoryError):
            raise
        except Exception as exc:
            broken.append((e.key, relative_text(f"{manifest_path}: images[{i}]: {one_line(exc)}", base)))
        if progress:
            progress("images", i + 1, len(entries), f"{e.class_name} {e.team} {e.view}")
    timings["render"] = time.perf_counter() - t
    teams = list(dict.fromkeys(e.team for e in entries))

    t = time.perf_counter()
    inputs = Inputs(frames=frames, silhouettes={}, thumbnails={}, teams=teams,
                    settings={"colour_space": "cam16ucs", "source": "images"})
    measurements: list[Measurement] = []
    for i, (cid, analyzer) in enumerate(analyzers.items()):
        ta = time.perf_counter()
        if analyzer.works_on_images:
            measurements.extend(run_analyzer(analyzer, inputs, None))
            for (cls, team, view), reason in broken:
                measurements.append(error_finding(cid, cls, reason, team, view))
        else:
            measurements.append(Measurement(cid, "roster", None, None, None, "", None, "incomplete",
                                            reason=NOT_FOR_IMAGES))
        timings[f"analyze.{cid}"] = time.perf_counter() - ta
        if progress:
            progress("analyze", i + 1, len(analyzers), cid)
    timings["analyze"] = time.perf_counter() - t

    t = time.perf_counter()
    for m in measurements:
        if m.reason:
            m.reason = relative_text(m.reason, base)
    settings = {"source": "images", "colour_space": "cam16ucs", "checks": list(analyzers), "teams": teams,
                "classes": list(dict.fromkeys(e.class_name for e in entries)),
                "images": {"::".join(e.key): relative_text(str(e.image), base) for e in entries},
                "not_applicable": [cid for cid, a in analyzers.items() if not a.works_on_images],
                "readkit_version": __version__}
    report = build_report(name, manifest_path.name, measurements, timings, settings, base_doc)
    report["source"] = "images"
    renders = {k: rgba8(fr.rgb, fr.alpha) for k, fr in frames.items()}
    preview_images = previews(frames) if frames else {}
    timings["report"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_start
    report["timings"] = json_clean(timings, 4)
    return AuditResult(report=report, measurements=measurements, renders=renders, silhouettes={},
                       thumbnails={}, previews=preview_images, analyzers=analyzers)


__all__ = ["NOT_FOR_IMAGES", "is_image_manifest", "run_image_audit", "RenderPlan", "THUMBNAIL_CHECKS", "frame_from_render", "key_light_index", "plan_renders",
           "regrade", "render_roster", "run_analyzer", "run_audit", "select_analyzers"]
