"""The analyzer registry: one line per analyzer module (each defines ANALYZER)."""
from __future__ import annotations

import importlib

_MODULES = (
    "readkit.analyzers.team",            # team_separation
    "readkit.analyzers.silhouette",      # silhouette_distinctiveness
    "readkit.analyzers.value_gradient",  # value_gradient
    "readkit.analyzers.chest_contrast",  # chest_contrast
    "readkit.analyzers.shadow_hue",      # shadow_hue_shift
    "readkit.analyzers.rim",             # rim_highlight
)


def all_analyzers() -> dict:
    """id -> Analyzer, in report order."""
    out = {}
    for name in _MODULES:
        a = importlib.import_module(name).ANALYZER
        out[a.id] = a
    return out
