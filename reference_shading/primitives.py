"""Built-in test subjects: a unit sphere and a simple figure (for the shading examples and tests)."""
from __future__ import annotations

import numpy as np
import trimesh

from .scene import Geometry


_Z_TO_Y = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])


def _placed(mesh: trimesh.Trimesh, xyz) -> trimesh.Trimesh:
    mesh.apply_translation(xyz)
    return mesh


def _upright(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """trimesh builds capsules and cylinders along Z; stand them along +Y."""
    mesh.apply_transform(_Z_TO_Y)
    return mesh


def figure_parts() -> dict[str, trimesh.Trimesh]:
    """A 1.8-unit-tall standing figure, +Y up, facing +Z, feet at y = 0: named parts."""
    def cap(**kw):
        return _upright(trimesh.creation.capsule(**kw))
    return {
        "feet": trimesh.util.concatenate([_placed(trimesh.creation.box((0.16, 0.08, 0.28)), (x, 0.04, 0.04))
                                          for x in (-0.12, 0.12)]),
        "legs": trimesh.util.concatenate([_placed(cap(height=0.62, radius=0.075, count=[16, 16]), (x, 0.47, 0))
                                          for x in (-0.12, 0.12)]),
        "waist": _placed(_upright(trimesh.creation.cylinder(radius=0.2, height=0.16, sections=24)), (0, 0.9, 0)),
        "chest": _placed(cap(height=0.3, radius=0.22, count=[24, 24]), (0, 1.18, 0)),
        "arms": trimesh.util.concatenate([_placed(cap(height=0.5, radius=0.06, count=[12, 12]), (x, 1.12, 0.02))
                                          for x in (-0.3, 0.3)]),
        "head": _placed(trimesh.creation.icosphere(subdivisions=3, radius=0.14), (0, 1.62, 0)),
    }


def primitive_geometry(name: str, subdivisions: int = 5) -> Geometry:
    from .meshio import geometry_from_trimesh, merge_geometries

    if name == "sphere":
        g = geometry_from_trimesh(trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0),
                                  part="body", material="default")
        # exact sphere normals (n = p for a unit sphere), so the analytic answer is known per pixel
        g.vertex_normals = g.vertices / np.linalg.norm(g.vertices, axis=1, keepdims=True)
        return g
    if name == "figure":
        return merge_geometries([geometry_from_trimesh(m, part=p, material="default")
                                 for p, m in figure_parts().items()])
    raise ValueError(f"primitive {name!r}: expected sphere or figure")
