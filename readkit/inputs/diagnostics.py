"""Asset diagnostics: what was read, and what looks misread, before anything is graded.

A believable report on a misread asset is worse than none, so each class's geometry (and, in image
mode, each image) is looked at once after loading. A Diagnostic names the subject, a severity
("info", "warning"), a message that says how to act, the numbers behind it, and `blocks`: the
assumptions (Analyzer.assumes) that no longer hold for that subject. The audit marks the findings of
analyzers that rely on a blocked assumption "incomplete" with the diagnostic's message, instead of
grading, say, a figure that lies on the floor.

Geometry (after the roster's `up` and `scale` are applied, +Y up):
- up_axis         another axis is clearly longer than the up axis (UP_RATIO): the figure probably
                  lies down; names the `up` the file probably needs. Blocks "upright".
- inside_out      the signed volume (divergence theorem, about the centroid) is negative: faces wind
                  inward, so lit surfaces face away from the lights; `fix_normals = true` flips
                  them. Blocks "outward_normals".
- no_part_labels  none of the class's role labels (feet, chest, ...) is a part of the mesh: the
                  analyzers fall back to height bands of the silhouette (their heights are given).
- scale           an implausible height (outside SCALE_RANGE scene units): information only.
- open_mesh       edges used by only one face (holes, single-sided cards): information only.
- degenerate      zero-area faces: information only.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from readkit.analyzers.bands import HEIGHT_FRACTIONS
from reference_shading.meshio import signed_volume

SEVERITIES = ("info", "warning")
UP_RATIO = 1.25            # another extent this many times the height: lying down (a T-pose is ~1.0)
SCALE_RANGE = (0.05, 500.0)
AXIS_NAMES = ("X", "Y", "Z")


@dataclass(frozen=True)
class Diagnostic:
    id: str
    subject: str                    # class name (or class::team::view for an image)
    severity: str                   # one of SEVERITIES
    message: str
    evidence: dict = field(default_factory=dict)   # JSON-able numbers behind the message
    blocks: frozenset = frozenset()                 # ASSUMPTIONS that no longer hold

    def to_dict(self) -> dict:
        return {"id": self.id, "subject": self.subject, "severity": self.severity, "message": self.message,
                "evidence": self.evidence, "blocks": sorted(self.blocks)}


def file_axis(up: str, loaded_axis: int) -> str:
    """The file's axis (e.g. "+Z") that lies along `loaded_axis` (0 x, 1 y, 2 z) once `up` is applied."""
    from reference_shading.meshio import up_rotation

    direction = up_rotation(up).T[:, loaded_axis]       # v' = R v: loaded e_k is R^T e_k in the file
    k = int(np.argmax(np.abs(direction)))
    return ("+" if direction[k] > 0 else "-") + AXIS_NAMES[k]


def lying_axis(geom) -> int | None:
    """The loaded axis (0 x or 2 z) along which a geometry is more than UP_RATIO times longer than
    along +Y (its up once loaded), or None when it stands."""
    extent = geom.bounds[1] - geom.bounds[0]
    across = 0 if extent[0] >= extent[2] else 2
    return across if extent[across] > UP_RATIO * extent[1] else None


def diagnose_geometry(name: str, geom, up: str, roles: dict[str, list[str]]) -> list[Diagnostic]:
    """The geometry diagnostics of one class (module docstring), in a fixed order."""
    out: list[Diagnostic] = []
    faces = np.asarray(geom.faces)
    lo, hi = geom.bounds
    extent = hi - lo
    height = float(extent[1])
    across = lying_axis(geom)
    if across is not None:
        axis = file_axis(up, across)[1]            # most files are +Y or +Z up: offer + first
        other, flip = "+" + axis, "-" + axis
        out.append(Diagnostic(
            "up_axis", name, "warning",
            f"{name} is {extent[across] / max(height, 1e-12):.1f}x longer along the file's {other} axis than "
            f"along its declared up ({up}): it probably lies on the floor; try up = \"{other}\" (or "
            f"\"{flip}\" if it then stands on its head). Checks that read vertical structure are "
            "incomplete for it until then.",
            {"extent_xyz": [float(x) for x in extent], "declared_up": up, "suggested_up": other},
            frozenset({"upright"})))
    if len(faces):
        vol = signed_volume(geom.vertices, faces)
        if vol < 0:
            out.append(Diagnostic(
                "inside_out", name, "warning",
                f"{name}'s faces wind inward (signed volume {vol:.3g} < 0): it renders lit from behind; set "
                f"fix_normals = true in [classes.{name}] (or flip the normals in the file). Shading checks are "
                "incomplete for it until then.",
                {"signed_volume": vol}, frozenset({"outward_normals"})))
    labels = {label for names in roles.values() for label in names}
    if not labels & set(geom.part_names):
        bands = ", ".join(f"{b} {lo_ * 100:.0f}-{hi_ * 100:.0f} %" for b, (lo_, hi_) in HEIGHT_FRACTIONS.items())
        out.append(Diagnostic(
            "no_part_labels", name, "info",
            f"{name} has no part labelled as a role (parts: {', '.join(geom.part_names)}): its regions are "
            f"height bands of the silhouette ({bands}); label the parts (node names or a sidecar) for exact regions.",
            {"parts": list(geom.part_names)}))
    if not SCALE_RANGE[0] <= height <= SCALE_RANGE[1]:
        out.append(Diagnostic("scale", name, "info",
                              f"{name} is {height:.3g} units tall: check the roster's scale (the renders are "
                              "framed to the mesh, so only lights with positions are affected)", {"height": height}))
    if len(faces):
        edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        open_edges = int((counts == 1).sum())
        if open_edges:
            out.append(Diagnostic("open_mesh", name, "info",
                                  f"{name} has {open_edges} edges used by one face only (holes or single-sided "
                                  "parts): back faces may show through", {"open_edges": open_edges}))
        v = np.asarray(geom.vertices, np.float64)
        area2 = np.linalg.norm(np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]]), axis=1)
        zero = int((area2 <= 1e-12 * max(height, 1e-12) ** 2).sum())
        if zero:
            out.append(Diagnostic("degenerate", name, "info", f"{name} has {zero} zero-area faces (ignored by "
                                  "the renderer)", {"zero_area_faces": zero}))
    return out


def diagnose_roster(roster) -> list[Diagnostic]:
    """Geometry diagnostics of every class whose class mesh loads (one that does not is reported by
    the render step as that class's error findings); a team's own mesh is not diagnosed."""
    out = []
    for name, spec in roster.classes.items():
        try:
            geom = roster.geometry(name)
        except ValueError:
            continue
        out.extend(diagnose_geometry(name, geom, spec.up, roster.part_roles(name)))
    return out


def diagnose_image(key: tuple[str, str, str], frame) -> list[Diagnostic]:
    """Diagnostics of one image of an image manifest: a figure that touches the picture's border is
    cut off (its silhouette and its height bands are not the figure's)."""
    mask = frame.mask
    edges = {"top": mask[0].any(), "bottom": mask[-1].any(), "left": mask[:, 0].any(), "right": mask[:, -1].any()}
    touching = [side for side, hit in edges.items() if hit]
    if not mask.any() or not touching:
        return []
    subject = "::".join(key)
    return [Diagnostic("figure_at_border", subject, "warning",
                       f"the figure of {' '.join(key)} touches the image's {', '.join(touching)} edge: it may be cut "
                       "off there (crop with a margin, or check the mask)", {"edges": touching})]


def blocked(diagnostics: list[Diagnostic]) -> dict[str, dict[str, str]]:
    """subject -> assumption -> the message of the first diagnostic that blocks it."""
    out: dict[str, dict[str, str]] = {}
    for d in diagnostics:
        for a in sorted(d.blocks):
            out.setdefault(d.subject, {}).setdefault(a, d.message)
    return out
