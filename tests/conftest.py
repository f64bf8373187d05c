"""Shared fixtures: `use_analyzers` registers analyzers made inside a test, as the one line in
readkit/analyzers/__init__.py would (each becomes a module whose ANALYZER it is)."""
from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
import types

import pytest

import readkit.analyzers

# loaded meshes are cached by content (reference_shading.geometry_cache): the tests' entries go to a
# folder of their own, not to the user's ~/.cache/readkit, removed when the session ends
if "READKIT_CACHE_DIR" not in os.environ:
    os.environ["READKIT_CACHE_DIR"] = tempfile.mkdtemp(prefix="readkit-test-cache-")
    atexit.register(shutil.rmtree, os.environ["READKIT_CACHE_DIR"], ignore_errors=True)


@pytest.fixture
def use_analyzers(monkeypatch):
    """use_analyzers(*analyzers): the registry holds exactly these, in this order, for the test."""
    def use(*analyzers):
        names = []
        for a in analyzers:
            module = types.ModuleType(f"readkit_test_analyzer_{a.id}")
            module.ANALYZER = a
            monkeypatch.setitem(sys.modules, module.__name__, module)
            names.append(module.__name__)
        monkeypatch.setattr(readkit.analyzers, "MODULES", tuple(names))
    return use
