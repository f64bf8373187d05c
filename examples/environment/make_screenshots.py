"""Rebuild the example environments' meshes, textures and screenshots into _build/ (the manifests
here do it on first load; this forces it): python examples/environment/make_screenshots.py"""
from pathlib import Path

from readkit.examples.environment import build_environment_files

if __name__ == "__main__":
    for path in build_environment_files(Path(__file__).resolve().parent, force=True):
        print(path)
