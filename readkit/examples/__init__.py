"""Example builders (characters, environments) that rosters and manifests name with `generate`."""
from __future__ import annotations

import importlib
import importlib.util
import sys

PREFIX = "readkit.examples."


def lazy_module(name: str):
    """The module `name`, its code run on the first read of one of its attributes (the standard
    library's importlib.util.LazyLoader recipe; registered in sys.modules, so every later
    `import name` gets the same module). The generators import trimesh so: checking their build
    stamp reads no trimesh attribute, and an audit of built examples whose meshes are in
    reference_shading.geometry_cache never loads trimesh (~0.1 s of imports). Python 3.11's
    LazyLoader takes no lock: the first use must not race between threads (a build, or
    meshio's parse, both run on the calling thread)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        return importlib.import_module(name)              # raises the usual ImportError
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module


def installed_version(distribution: str) -> str:
    """The installed version of a distribution from its metadata (what trimesh.__version__ reads),
    without importing it."""
    from importlib.metadata import version          # (imports email: only when a stamp is checked)

    return version(distribution)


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
