"""The render plan: which renders the requested checks need, decided before any ray is cast.

Frames (shaded, per class × team × view) carry the union of the AOVs the frame-reading analyzers
declare (Analyzer.needs); thumbnails are rendered for the analyzers that read Inputs.thumbnails;
coverage-only masks (COVERAGE_ONLY) per class × view × size for those that read silhouettes.
"""
from __future__ import annotations

import dataclasses

from readkit.analyzers import all_analyzers
from reference_shading.plan import COVERAGE_ONLY, Needs

@dataclasses.dataclass(frozen=True)
class RenderPlan:
    """Which renders the requested checks need (before any ray is cast)."""

    frame_needs: Needs | None        # shaded frames per class × team × view (None: no frames needed)
    thumbnail_needs: Needs | None    # thumbnails per class × team × view at thumbnail_px
    silhouettes: bool                # coverage-only masks per class × view × size
    environments: bool = False       # the roster's environments read (screenshots) or rendered (scenes)

    def to_dict(self) -> dict:
        def needs(n):
            return None if n is None else {"shading": n.shading, "aovs": sorted(n.aovs)}
        out = {"frames": needs(self.frame_needs), "thumbnails": needs(self.thumbnail_needs),
               "silhouettes": needs(COVERAGE_ONLY) if self.silhouettes else None}
        if self.environments:        # only then: a plan without them reads as before they existed
            out["environments"] = True
        return out


def plan_renders(analyzers: dict) -> RenderPlan:
    """From what each analyzer reads (Analyzer.reads) and needs (Analyzer.needs): shaded frames with
    the union of the needs of those that read frames, thumbnails with the union of those that read
    thumbnails, coverage-only silhouettes when any reads silhouettes. Frames and thumbnails always
    carry coverage (alpha)."""
    frame = thumb = None
    for a in analyzers.values():
        n = a.needs | Needs(shading=True, aovs=frozenset({"coverage"}))
        if "frames" in a.reads:
            frame = n if frame is None else frame | n
        if "thumbnails" in a.reads:
            thumb = n if thumb is None else thumb | n
    return RenderPlan(frame_needs=frame, thumbnail_needs=thumb,
                      silhouettes=any("silhouettes" in a.reads for a in analyzers.values()),
                      environments=any("environments" in a.reads for a in analyzers.values()))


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

