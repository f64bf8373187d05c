"""Rendering a roster for the audit: one Visibility per class geometry, frames, thumbnails and
silhouettes as the plan asks, a class that fails recorded with its reason (the others go on).
"""
from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np

from readkit.analyzers.base import Frame, Inputs
from readkit.audit.plan import RenderPlan
from readkit.colour import rgba8
from readkit.messages import one_line, relative_text
from reference_shading.plan import COVERAGE_ONLY

FRAME_AOVS = ("ndotl", "albedo", "normal", "ndotv")  # AOVs handed to Frame.aovs when rendered

Progress = Callable[[str, int, int, str], None]      # (stage, done, total, label)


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


@dataclasses.dataclass
class Rendered:
    frames: dict = dataclasses.field(default_factory=dict)
    thumbnails: dict = dataclasses.field(default_factory=dict)
    silhouettes: dict = dataclasses.field(default_factory=dict)
    renders: dict = dataclasses.field(default_factory=dict)          # RGBA8 of frames
    broken: dict = dataclasses.field(default_factory=dict)           # class -> reason
    counts: dict = dataclasses.field(default_factory=dict)           # kind -> count
    passes: dict = dataclasses.field(default_factory=dict)           # kind -> {"a > b": count}
    terms: dict = dataclasses.field(default_factory=dict)            # kind -> {material: set of terms}
    notes: dict = dataclasses.field(default_factory=dict)            # kind -> set of plan notes
    timings: dict = dataclasses.field(default_factory=dict)          # "render.<kind>" -> s


def _count(r: Rendered, kind: str, render, seconds: float) -> None:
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


def _render_class(roster, cls: str, plan: RenderPlan, out: Rendered, tick) -> dict:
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
    staged: dict = {"frames": {}, "thumbnails": {}, "silhouettes": {}}
    cache = _VisibilityCache(threads)
    try:
        for team in teams:
            vis = cache.get(geoms[team])
            for view in roster.views:
                for kind, needs, height, count_kind in (
                        ("frames", plan.frame_needs, q.height_px, "shaded"),
                        ("thumbnails", plan.thumbnail_needs, q.thumbnail_px, "thumbnail")):
                    if needs is None:
                        continue
                    t1 = time.perf_counter()
                    scene = roster.scene(cls, team, view, height_px=height, spp=q.spp)
                    rnd = render(scene, needs, visibility=vis, threads=threads)
                    frame = frame_from_render(rnd, roles, key_light_index(scene.lights))
                    staged[kind][(cls, team, view)] = frame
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
    staged["renders"] = {k: rgba8(f.rgb, f.alpha) for k, f in staged["frames"].items()}
    return staged


def render_roster(roster, plan: RenderPlan, progress: Progress | None = None) -> Rendered:
    """Render what `plan` asks for, class by class, one Visibility per class geometry reused across
    teams, views and sizes. A class that fails goes to `broken` with the reason (one line, paths
    relative to the roster) and the others carry on."""
    teams, views = roster.team_names, list(roster.views)
    per_class = (len(teams) * len(views) * ((plan.frame_needs is not None) + (plan.thumbnail_needs is not None))
                 + (len(views) * len(roster.silhouette_sizes) if plan.silhouettes else 0))
    total = per_class * len(roster.classes)
    out = Rendered()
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
            if not reason.startswith(f"{roster.path}: "):    # not already naming a roster key
                reason = f"{roster.path}: classes.{cls}: {reason}"
            out.broken[cls] = relative_text(reason, roster.path.parent)
            done[0] = class_start + per_class
            continue
        for kind in ("frames", "thumbnails", "silhouettes", "renders"):
            getattr(out, kind).update(staged[kind])
    return out


def audit_inputs(roster, rendered, plan):
    """The analyzers' Inputs for a rendered roster (the audit's and the coarse accuracy run's)."""
    return Inputs(frames=rendered.frames, silhouettes=rendered.silhouettes if plan.silhouettes else {},
                  thumbnails=rendered.thumbnails, teams=roster.team_names,
                  settings={**roster.quality.to_dict(), "views": list(roster.views),
                            "silhouette_sizes": list(roster.silhouette_sizes),
                            "colour_space": roster.quality.colour_space,
                            "viewing": roster.viewing.to_dict(),
                            "team_colours": {t: (list(team.colour) if team.colour is not None else None)
                                             for t, team in roster.teams.items()}})
