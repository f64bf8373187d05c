"""Asset diagnostics: what was read, and what looks misread, before anything is graded.

A believable report on a misread asset is worse than none, so each class's geometry (and, in image
mode, each image) is looked at once after loading. A Diagnostic names the subject, a severity
("info", "warning"), a message that says how to act, the numbers behind it, and `blocks`: the
assumptions (Analyzer.assumes) that no longer hold for that subject. The audit marks the findings of
analyzers that rely on a blocked assumption "incomplete" with the diagnostic's message, instead of
grading, say, a figure that lies on the floor.

Geometry (after the roster's `up` and `scale` are applied, +Y up):
- up_axis         another axis is clearly longer than the up axis (UP_RATIO): the figure probably
                  lies down; names the `up` the file probably needs. Blocks "upright" and
                  "upright_silhouettes".
- inside_out      the signed volume (divergence theorem, about the centroid) is negative: faces wind
                  inward, so lit surfaces face away from the lights; `fix_normals = true` flips
                  them. Blocks "outward_normals".
- no_part_labels  none of the class's role labels (feet, chest, ...) is a part of the mesh: the
                  analyzers fall back to height bands of the silhouette (their heights are given).
- scale           an implausible height (outside SCALE_RANGE scene units): information only.
- open_mesh       edges used by only one face (holes, single-sided cards): information only.
- degenerate      zero-area faces: information only.

Every mesh of a class is diagnosed, each named by its roster key (Diagnostic.mesh) and reported
under the class (the subject): the class mesh (`classes.<c>.mesh`), a team's own mesh
(`classes.<c>.teams.<t>.mesh`, shaded like the class mesh: the same checks), and the meshes only
its silhouettes are rendered from, which block only what reads them:
- a pose (`classes.<c>.poses.<p>`): up_axis blocks "upright_silhouettes" only (the shaded checks
  read the class mesh); inside_out is information (coverage does not depend on the winding);
  no_part_labels does not apply (a pose needs no parts).
- a loadout (`classes.<c>.loadouts.<l>`, a weapon alone): inside_out (information), open_mesh,
  degenerate of the weapon; up_axis and scale do not apply (a weapon may well be long and flat);
  instead
- loadout_placement  the weapon's bounding box does not meet the class mesh's, grown by
                  PLACEMENT_MARGIN of the class's height: a loadout is authored in the class
                  model's coordinates, so it was probably exported in other axes or units. Blocks
                  "upright_silhouettes".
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
PLACEMENT_MARGIN = 0.25    # of the class's height: how far a loadout may reach outside the class's box
KINDS = ("class", "team", "pose", "loadout")   # what a diagnosed mesh is to its class


@dataclass(frozen=True)
class Diagnostic:
    id: str
    subject: str                    # class name (or class::team::view for an image)
    severity: str                   # one of SEVERITIES
    message: str
    evidence: dict = field(default_factory=dict)   # JSON-able numbers behind the message
    blocks: frozenset = frozenset()                 # ASSUMPTIONS that no longer hold
    mesh: str = ""                  # the roster key of the mesh diagnosed ("classes.scout.poses.run"), if any

    def to_dict(self) -> dict:
        return {"id": self.id, "subject": self.subject, "severity": self.severity, "message": self.message,
                "evidence": self.evidence, "blocks": sorted(self.blocks), **({"mesh": self.mesh} if self.mesh else {})}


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


def diagnose_geometry(name: str, geom, up: str, roles: dict[str, list[str]], kind: str = "class",
                      mesh: str = "", body=None) -> list[Diagnostic]:
    """The geometry diagnostics of one mesh of class `name` (module docstring), in a fixed order.
    kind: one of KINDS; mesh: its roster key, which the messages of the other kinds name (the class
    mesh's name the class);
    body: the class mesh's Geometry, for a loadout's placement."""
    if kind not in KINDS:
        raise ValueError(f"diagnose_geometry: kind must be one of {KINDS}, got {kind!r}")
    out: list[Diagnostic] = []
    shaded = kind in ("class", "team")
    who = name if kind == "class" else mesh or name        # the class mesh is the class

    def diagnostic(id_, severity, message, evidence, blocks=frozenset()):
        out.append(Diagnostic(id_, name, severity, message, evidence, frozenset(blocks), mesh))

    faces = np.asarray(geom.faces)
    lo, hi = geom.bounds
    extent = hi - lo
    height = float(extent[1])
    across = lying_axis(geom) if kind != "loadout" else None
    if across is not None:
        axis = file_axis(up, across)[1]            # most files are +Y or +Z up: offer + first
        other, flip = "+" + axis, "-" + axis
        fix = (f"try up = \"{other}\" (or \"{flip}\" if it then stands on its head)" if kind == "class" else
               f"export it with the class mesh's up axis ({up}: the class's up applies to all its meshes)")
        fix += (". Checks that read vertical structure are incomplete for it until then." if shaded else
                f". The silhouette check is incomplete for {name} until then.")
        diagnostic("up_axis", "warning",
                   f"{who} is {extent[across] / max(height, 1e-12):.1f}x longer along the file's {other} axis than "
                   f"along its declared up ({up}): it probably lies on the floor; {fix}",
                   {"extent_xyz": [float(x) for x in extent], "declared_up": up, "suggested_up": other},
                   {"upright", "upright_silhouettes"} if shaded else {"upright_silhouettes"})
    if kind == "loadout" and body is not None:
        _placement(diagnostic, who, name, geom, body)
    if len(faces):
        vol = signed_volume(geom.vertices, faces)
        if vol < 0 and shaded:
            diagnostic("inside_out", "warning",
                       f"{who}'s faces wind inward (signed volume {vol:.3g} < 0): it renders lit from behind; set "
                       f"fix_normals = true in [classes.{name}] (or flip the normals in the file). Shading checks are "
                       "incomplete for it until then.",
                       {"signed_volume": vol}, {"outward_normals"})
        elif vol < 0:
            diagnostic("inside_out", "info",
                       f"{who}'s faces wind inward (signed volume {vol:.3g} < 0): only its silhouettes are rendered, "
                       f"which do not depend on that; fix_normals = true in [classes.{name}] flips it too.",
                       {"signed_volume": vol})
    labels = {label for names in roles.values() for label in names}
    if shaded and not labels & set(geom.part_names):
        bands = ", ".join(f"{b} {lo_ * 100:.0f}-{hi_ * 100:.0f} %" for b, (lo_, hi_) in HEIGHT_FRACTIONS.items())
        diagnostic("no_part_labels", "info",
                   f"{who} has no part labelled as a role (parts: {', '.join(geom.part_names)}): its regions are "
                   f"height bands of the silhouette ({bands}); label the parts (node names or a sidecar) for exact "
                   "regions.", {"parts": list(geom.part_names)})
    if kind != "loadout" and not SCALE_RANGE[0] <= height <= SCALE_RANGE[1]:      # a weapon may be flat
        diagnostic("scale", "info",
                   f"{who} is {height:.3g} units tall: check the roster's scale (the renders are "
                   "framed to the mesh, so only lights with positions are affected)", {"height": height})
    if len(faces):
        edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        # each undirected edge (a <= b) as one integer a * V + b: the same groups as np.unique(edges,
        # axis=0), sorted as plain integers (~10x faster than rows)
        n_v = np.int64(max(int(edges.max()) + 1, 1))
        _, counts = np.unique(edges[:, 0].astype(np.int64) * n_v + edges[:, 1], return_counts=True)
        open_edges = int((counts == 1).sum())
        if open_edges:
            diagnostic("open_mesh", "info", f"{who} has {open_edges} edges used by one face only (holes or "
                       "single-sided parts): back faces may show through", {"open_edges": open_edges})
        v = np.asarray(geom.vertices, np.float64)
        area2 = np.linalg.norm(np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]]), axis=1)
        zero = int((area2 <= 1e-12 * max(height, 1e-12) ** 2).sum())
        if zero:
            diagnostic("degenerate", "info", f"{who} has {zero} zero-area faces (ignored by the renderer)",
                       {"zero_area_faces": zero})
    return out


def _placement(diagnostic, who: str, name: str, weapon, body) -> None:
    """loadout_placement (module docstring): the weapon's box does not meet the class's box grown by
    PLACEMENT_MARGIN x the class's height on every side."""
    blo, bhi = (np.asarray(b, float) for b in body.bounds)
    grow = PLACEMENT_MARGIN * float(bhi[1] - blo[1])
    wlo, whi = (np.asarray(b, float) for b in weapon.bounds)
    if np.all(wlo <= bhi + grow) and np.all(whi >= blo - grow):
        return
    diagnostic("loadout_placement", "warning",
               f"{who} lies outside {name}'s body (weapon box {np.round(wlo, 3).tolist()} to "
               f"{np.round(whi, 3).tolist()}, the class's {np.round(blo, 3).tolist()} to {np.round(bhi, 3).tolist()}): "
               "a loadout is authored in the class model's coordinates and takes the class's up and scale, so it was "
               f"probably exported in other axes or units. The silhouette check is incomplete for {name} until then.",
               {"weapon_bounds": [wlo.tolist(), whi.tolist()], "class_bounds": [blo.tolist(), bhi.tolist()]},
               {"upright_silhouettes"})


def diagnose_roster(roster) -> list[Diagnostic]:
    """Geometry diagnostics of every mesh of every class whose class mesh loads (one that does not
    is reported by the render step as that class's error findings): the class mesh, then its
    teams' own meshes, poses and loadouts (module docstring), each named by its roster key. A pose,
    team or loadout mesh that does not load is left to the render step likewise."""
    out = []
    for name, spec in roster.classes.items():
        try:
            body = roster.geometry(name)
        except ValueError:
            continue
        roles = roster.part_roles(name)
        out.extend(diagnose_geometry(name, body, spec.up, roles, "class", f"classes.{name}.mesh"))
        meshes = [("team", f"teams.{t}.mesh", lambda t=t: roster.geometry(name, t)) for t in spec.team_meshes]
        meshes += [("pose", f"poses.{p}", lambda p=p: roster.geometry(name, None, p)) for p in spec.poses]
        meshes += [("loadout", f"loadouts.{lo}", lambda lo=lo: roster.loadout_weapon(name, lo)) for lo in spec.loadouts]
        for kind, key, load in meshes:
            try:
                geom = load()
            except ValueError:
                continue
            out.extend(diagnose_geometry(name, geom, spec.up, roles, kind, f"classes.{name}.{key}", body))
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
