"""Example builders (characters, environments) that rosters and manifests name with `generate`."""
from __future__ import annotations

import importlib

PREFIX = "readkit.examples."


def builder(module_name: str, function: str, f: str):
    """`function` of the generator module `module_name` (only under readkit.examples.), or a
    ValueError "<f>: generate: …" naming what is wrong."""
    if not module_name.startswith(PREFIX) or module_name == PREFIX:
        raise ValueError(f"{f}: generate: expected a module under {PREFIX}, found {module_name!r}")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"{f}: generate: cannot import {module_name!r} ({exc})") from None
    fn = getattr(module, function, None)
    if not callable(fn):
        raise ValueError(f"{f}: generate: module {module_name!r} has no {function}(dir)")
    return fn
