"""The shading models: one module each, registered by name (SHADING.md; contract in shading/common.py).

Each model module has NAME, TERMS, terms_needed(material, lights), shade(surface, lights, ambient,
up, material, terms) and validate_material(material); optionally per_sample(material) -> bool,
False when a material's result depends on the set of samples shaded together (the renderer then
shades them in one piece instead of in cache-sized chunks), and PER_SAMPLE_PARAMS, the Material
fields its shade() also accepts as per-sample arrays (the renderer then shades materials that differ
only in those, and in the Surface's per-sample inputs, in one call).

This registry is the one list of models: scene files, scene validation and the renderer all read it.
A new model is a new module here plus one line in _BUILT_IN, or, from outside the package, one
register(module) call.
"""
from __future__ import annotations

from importlib import import_module

MODELS: dict = {}                 # NAME -> model module, in the order registered
_REQUIRED = ("NAME", "TERMS", "terms_needed", "shade", "validate_material")


def register(model) -> None:
    """Make a model module known by its NAME to scene files (reference_shading.scene_io), plans and
    the renderer. TypeError when it lacks a required attribute; ValueError when another module
    already has its name."""
    missing = [a for a in _REQUIRED if not hasattr(model, a)]
    if missing:
        raise TypeError(f"shading model {getattr(model, '__name__', model)!r}: missing {', '.join(missing)}")
    if MODELS.get(model.NAME, model) is not model:
        raise ValueError(f"shading model {model.NAME!r}: already registered by {MODELS[model.NAME].__name__}")
    MODELS[model.NAME] = model


def model_names() -> tuple[str, ...]:
    """The names of the registered models, in the order registered."""
    return tuple(MODELS)


def get_model(name: str):
    """The model module registered as `name`; ValueError naming it and the valid names otherwise."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise ValueError(f"shading model {name!r}: expected one of {sorted(MODELS)}") from None


_BUILT_IN = (                     # one line per model module of this package, in the order listed
    "lambert",
    "half_lambert",
    "gooch",
    "lake",
    "xtoon",
    "tf2",
)
for _module in _BUILT_IN:
    register(import_module(f"{__name__}.{_module}"))
