"""The analyzer registry: one line per analyzer module (each defines ANALYZER = base.Analyzer(...)).

Everything that needs to know the checks — the roster's `checks` and `[thresholds]`, `--only`, the
render plan, the bench's columns, the report's sections — reads all_analyzers(), never an id.
"""
from __future__ import annotations

import importlib

MODULES = (
    "readkit.analyzers.team",
    "readkit.analyzers.silhouette",
    "readkit.analyzers.value_gradient",
    "readkit.analyzers.chest_contrast",
    "readkit.analyzers.shadow_hue",
    "readkit.analyzers.rim",
    "readkit.analyzers.figure_ground",
    "readkit.analyzers.team_bases",
    "readkit.analyzers.analogous_palette",
)


def all_analyzers() -> dict:
    """id -> Analyzer of every registered module, in report order (MODULES order). Two modules
    declaring the same id are a ValueError."""
    out = {}
    for name in MODULES:
        a = importlib.import_module(name).ANALYZER
        if a.id in out:
            raise ValueError(f"analyzer id {a.id!r} is declared by two registered modules ({name})")
        out[a.id] = a
    return out

# The item checks (readkit items): run only in the items audit, never by a roster audit.
ITEM_MODULES = (
    "readkit.analyzers.item_silhouette",
    "readkit.analyzers.item_team",
    "readkit.analyzers.item_palette",
    "readkit.analyzers.item_noise",
    "readkit.analyzers.item_technical",
)


def item_analyzers() -> dict:
    """id -> Analyzer of every registered item check (ITEM_MODULES order)."""
    return {a.id: a for a in (importlib.import_module(n).ANALYZER for n in ITEM_MODULES)}
