"""Visibility: primary and shadow rays against one triangle soup, and the G-buffer of their hits.

A Visibility is a ray caster (reference_shading.raycast: the Embree scene, re-centring, shadow-ray
offsets, threads) whose closest hits are read into G-buffers (reference_shading.gbuffer) from the
mesh's per-face tables (reference_shading.face_tables). Coverage alone (want={"hit"}) asks Embree's
occlusion query instead: any hit decides it.
"""
from __future__ import annotations

import numpy as np

from .face_tables import FaceTables
from .gbuffer import GBUFFER_KEYS, closest_hits
from .raycast import RayCaster
from .scene import Geometry


class Visibility(RayCaster):
    """Ray queries and G-buffers against `geometry`, built once (see RayCaster for offset,
    shadow_eps and threads)."""

    def __init__(self, geometry: Geometry, threads: int | None = None):
        super().__init__(geometry, threads)
        self._face_tables = FaceTables(geometry, self._vertices, self._faces, self._face_of)

    def gbuffer(self, origins, dirs, want: set[str] | None = None, *, local: bool = False,
                compact: bool = False) -> dict:
        """Per-ray G-buffer arrays; misses get 0 (or -1 for indices).

        Keys (only those in `want`; None = all of GBUFFER_KEYS):
          hit bool; t float32 (inf on a miss); face_id int32;
          position float64 (.,3) world, from barycentrics of the float64 vertices (not o + t d);
          geometric_normal float32 (.,3) unit face normal flipped to face the ray (dot(ng, dir) <= 0);
          normal float32 (.,3) interpolated vertex normal, normalized; where that is zero-length
            or NaN, the geometric normal. It is NOT flipped towards ng: at silhouettes it may face
            away from the eye (n.v < 0), which the shading models must handle (SHADING.md section 5);
          uv float32 (.,2) interpolated (zeros if the mesh has none);
          part int32 geometry.face_part[face]; material int32 geometry.face_material[face].
        compact=False: every array has one entry per ray (N). compact=True: "hit" is (N,) and
        "index" (M,) int64 holds the rays that hit, in order; every other array has one entry per
        hit (M) - what the renderer shades, without scattering into and gathering from N-sized
        arrays; they are the first M rows of arrays sized for N hits (views: untouched pages cost
        nothing). The (.,3) and (.,2) arrays are column-major (each component contiguous).
        local=True: `origins` are already re-centred float32 (world minus `offset`, as
        camera.primary_rays(camera, origin=vis.offset) makes them) and go to Embree as they are.
        """
        want = set(GBUFFER_KEYS) if want is None else set(want)
        unknown = want - set(GBUFFER_KEYS)
        if unknown:
            raise ValueError(f"visibility: unknown gbuffer keys {sorted(unknown)}; expected some of {list(GBUFFER_KEYS)}")
        o, d = self._rays(origins, dirs, local)
        n = len(o)
        if want <= {"hit"}:                     # coverage alone: any hit will do (Embree's occlusion query)
            hit = self._any_hit(o, d)
            index = np.flatnonzero(hit)
            hits = {}
        else:
            hit, index, hits = closest_hits(self, self._face_tables, o, d, want)
        if compact:
            return {"hit": hit, "index": index, **{k: x for k, x in hits.items() if k in want}}
        out = {"hit": hit} if "hit" in want else {}
        for k, x in hits.items():
            fill = np.inf if k == "t" else (-1 if k in ("part", "material", "face_id") else 0)
            dense = np.full((n,) + x.shape[1:], fill, x.dtype, order="F")
            if x.ndim == 1:
                dense[index] = x
            else:
                for j in range(x.shape[1]):
                    dense[:, j][index] = x[:, j]
            out[k] = dense
        return out
