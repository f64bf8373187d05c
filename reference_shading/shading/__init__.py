"""The shading models: one module each, registered by name (SHADING.md; contract in shading/common.py).

Each model module has NAME, TERMS, terms_needed(material, lights), shade(surface, lights, ambient,
up, material, terms) and validate_material(material); optionally per_sample(material) -> bool,
False when a material's result depends on the set of samples shaded together (the renderer then
shades them in one piece instead of in cache-sized chunks), and PER_SAMPLE_PARAMS, the Material
fields its shade() also accepts as per-sample arrays (the renderer then shades materials that differ
only in those, and in the Surface's per-sample inputs, in one call).
"""
from __future__ import annotations

from . import gooch
from . import half_lambert
from . import lake
from . import lambert
from . import tf2
from . import xtoon

MODELS = {m.NAME: m for m in (lambert, half_lambert, gooch, lake, xtoon, tf2)}


def get_model(name: str):
    """The model module registered as `name`; ValueError naming it and the valid names otherwise."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise ValueError(f"shading model {name!r}: expected one of {sorted(MODELS)}") from None
