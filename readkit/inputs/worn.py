"""A class mesh wearing another mesh: the merge behind a worn Workshop item and a roster loadout.

Both are authored in the class model's coordinates, so the merge is a concatenation: the class's
faces (without the parts the worn mesh replaces, e.g. the stock weapon) and the worn mesh's faces
as the one part ITEM_PART with a material of its own.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from readkit.analyzers.items_base import ITEM_PART


@dataclass(frozen=True)
class Placement:
    """Where a worn mesh sits in its class's model space: the class's up axis and scale (the mesh is
    authored in the class's own coordinates), then its rotation (X, Y, Z degrees), scale and offset."""
    up: object
    class_scale: float
    rotation: tuple = (0.0, 0.0, 0.0)
    scale: float = 1.0
    offset: tuple = (0.0, 0.0, 0.0)

    def apply(self, g):
        """g (a Geometry) moved into the class's model space: vertices and normals turned by
        Rz Ry Rx R_up, vertices then scaled by class_scale × scale and offset."""
        from reference_shading.meshio import up_rotation

        R = up_rotation(self.up)
        rx, ry, rz = (math.radians(a) for a in self.rotation)
        Rx = np.array([[1, 0, 0], [0, math.cos(rx), -math.sin(rx)], [0, math.sin(rx), math.cos(rx)]])
        Ry = np.array([[math.cos(ry), 0, math.sin(ry)], [0, 1, 0], [-math.sin(ry), 0, math.cos(ry)]])
        Rz = np.array([[math.cos(rz), -math.sin(rz), 0], [math.sin(rz), math.cos(rz), 0], [0, 0, 1]])
        M = Rz @ Ry @ Rx @ R
        V = (np.asarray(g.vertices) @ M.T) * self.class_scale * self.scale + np.asarray(self.offset)
        N = np.asarray(g.vertex_normals) @ M.T
        return dataclasses.replace(g, vertices=V, vertex_normals=N)


def worn_geometry(class_geom, n_materials: int, item_geom, drop_parts=()):
    """The class geometry (without the parts in drop_parts: a weapon replaces the stock weapon)
    and the item's faces as part "item" with material index n_materials."""
    from reference_shading.scene import Geometry

    keep_part = np.array([p not in drop_parts for p in class_geom.part_names], bool)
    keep = keep_part[np.asarray(class_geom.face_part)] if len(class_geom.part_names) else np.ones(len(class_geom.faces), bool)
    nv = len(class_geom.vertices)
    part_names = list(class_geom.part_names) + [ITEM_PART]

    def uv(g):
        return np.zeros((len(g.vertices), 2)) if g.uv is None else np.asarray(g.uv, float)

    return Geometry(
        vertices=np.concatenate([class_geom.vertices, item_geom.vertices]),
        faces=np.concatenate([np.asarray(class_geom.faces)[keep], np.asarray(item_geom.faces) + nv]),
        vertex_normals=np.concatenate([class_geom.vertex_normals, item_geom.vertex_normals]),
        uv=np.concatenate([uv(class_geom), uv(item_geom)]),
        face_part=np.concatenate([np.asarray(class_geom.face_part)[keep],
                                  np.full(len(item_geom.faces), len(part_names) - 1)]).astype(np.int32),
        part_names=part_names,
        face_material=np.concatenate([np.asarray(class_geom.face_material)[keep],
                                      np.full(len(item_geom.faces), n_materials)]).astype(np.int32),
        material_names=list(class_geom.material_names) + [ITEM_PART])
