"""The plan: which passes and which shading terms a render must run, derived before any work.

Simulate only what the scene calls for: a silhouette needs coverage alone; a light that casts no
shadow needs no shadow rays; a material whose specular mask is zero or whose phong is off needs no
specular term. The plan is data: the render runs it and returns it, so a caller can see what ran.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Needs:
    """What a caller wants from a render.

    shading: False asks for coverage (and the AOVs listed) only: no shading, no shadow rays.
    aovs: names from reference_shading.result.AOV_NAMES.
    """

    shading: bool = True
    aovs: frozenset = frozenset()

    def __or__(self, other: "Needs") -> "Needs":
        return Needs(self.shading or other.shading, frozenset(self.aovs) | frozenset(other.aovs))


COVERAGE_ONLY = Needs(shading=False, aovs=frozenset({"coverage"}))


@dataclass
class Plan:
    passes: list[str] = field(default_factory=list)          # e.g. ["primary", "shadow:key", "shade"]
    terms: dict[str, list[str]] = field(default_factory=dict)  # material name -> terms evaluated
    shadow_lights: list[int] = field(default_factory=list)     # indices of lights that cast shadow rays
    aovs: list[str] = field(default_factory=list)              # AOVs produced
    notes: list[str] = field(default_factory=list)             # why something was left out

    def to_dict(self) -> dict:
        return {"passes": list(self.passes), "terms": {k: list(v) for k, v in self.terms.items()},
                "shadow_lights": list(self.shadow_lights), "aovs": list(self.aovs),
                "notes": list(self.notes)}
