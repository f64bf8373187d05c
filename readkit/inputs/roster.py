"""The roster file: which classes, which teams, which rig, views, sizes, thresholds and quality.

A roster is the main thing a user writes (docs/roster_format.md has a full annotated example).
`load_roster(path)` reads and validates it completely — unknown keys, wrong types, out-of-range
values, missing meshes, unreadable textures are ValueErrors of the one-line form

    <file>: <dotted.key>: <what was expected, what was found>

Materials, lights and the ambient cube use the same table readers as scene files
(reference_shading.scene_io), so a material written for `readkit render` works in a roster.

Layout (top level):

    name, generate, views, silhouette_sizes, checks     scalars / lists
    [quality]            height_px, spp, thumbnail_px, colour_space, threads
    [viewing]            white_cd_m2, background, surround (readkit.colour.ViewingConditions)
    [thresholds.<id>]    good, poor   (and/or [thresholds.<id>.<metric>] good, poor)
    [rig]                ambient = {...}; [[rig.lights]] ...
    [roles]              default role -> part labels for every class
    [material_defaults]  Material keys every material starts from (its own keys replace them)
    [materials.<name>]   shared material library (Material field names)
    [teams.<team>]       colour; [teams.<team>.materials.<name>] overrides over the library
    [classes.<class>]    mesh, labels, sidecar, up, scale, material; roles, parts, teams.<team>.parts,
                         thresholds, ambient, lights, override (Material keys applied to all its
                         materials), file_albedo, fix_normals; teams.<team>.mesh; poses = { name =
                         mesh } (more meshes of the class, rendered for its silhouettes); loadouts =
                         { name = weapon mesh } (a weapon in the class model's coordinates that
                         replaces the class's "weapon" role, rendered for its silhouettes)
"""
from __future__ import annotations

import dataclasses
import importlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from readkit.analyzers import all_analyzers
from readkit.analyzers.base import Grading, Threshold
from readkit.colour import DEFAULT_VIEWING, SURROUNDS, ViewingConditions
from readkit.inputs.environments import default_checks, roster_environments
from reference_shading.meshio import default_sidecar, orient_outward
from reference_shading.scene import VIEW_YAW, AmbientCube, Light, Material, Scene
from reference_shading.scene_io import (ambient_from_dict, check_keys, light_from_dict,
                                        material_from_dict, parse_bool, parse_choice, parse_colour,
                                        parse_number, parse_scale,
                                        read_toml)
from reference_shading.textures import UnreadableImage, read_image

COLOUR_SPACES = ("cam16ucs", "oklab", "cielab")
LABEL_SOURCES = ("auto", "node", "material", "sidecar")
UP_AXES = ("+Y", "+Z", "-Y", "-Z", "+X", "-X")
DEFAULT_VIEWS = ("front", "three_quarter", "side", "back")
DEFAULT_SILHOUETTE_SIZES = (256, 64, 32)
DEFAULT_ROLES = {"feet": ["feet"], "legs": ["legs"], "waist": ["waist"], "chest": ["chest"],
                 "weapon": ["weapon"], "head": ["head"]}
GENERATOR_PREFIX = "readkit.examples."
DEFAULT_POSE = "default"           # the class mesh's pose, beside the [classes.<c>] poses table
_MATERIAL_KEYS = {f.name for f in dataclasses.fields(Material)} - {"name"}

_TOP_KEYS = {"name", "generate", "views", "silhouette_sizes", "checks", "quality", "viewing", "thresholds",
             "rig", "roles", "material_defaults", "materials", "teams", "classes", "environments", "notes"}
_VIEWING_KEYS = {"white_cd_m2", "background", "surround"}
_QUALITY_KEYS = {"height_px", "spp", "thumbnail_px", "colour_space", "threads"}
_RIG_KEYS = {"lights", "ambient", "turntable"}
_TEAM_KEYS = {"colour", "materials"}
_CLASS_KEYS = {"mesh", "labels", "sidecar", "up", "scale", "material", "roles", "parts", "teams",
               "thresholds", "ambient", "override", "lights", "file_albedo", "fix_normals", "poses", "loadouts",
               "notes"}
_CLASS_TEAM_KEYS = {"parts", "mesh"}


@dataclass(frozen=True)
class Quality:
    """Quality settings: analysis render height (px), samples per pixel, thumbnail height (px),
    perceptual colour space for every analyzer, render threads (0 = all cores)."""

    height_px: int = 128                  # readkit bench: 128 px at 16 spp is within tolerance of the reference
    spp: int = 16                         # (README, "What accuracy costs in time"); 256 px for a final review
    thumbnail_px: int = 48
    colour_space: str = "cam16ucs"
    threads: int = 0

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class UnreadableMaterial:
    """Stands in a material library for a material whose texture or warp image cannot be read
    (load_roster with check_meshes=False): a class that uses it is that class's error,
    Roster.materials_for raises `reason`; the classes that do not use it never see it."""

    name: str
    reason: str       # "<file>: materials.<m>.albedo_texture: file not found: <path>"


@dataclass
class Team:
    """A team: its nominal colour (linear RGB, and the "#RRGGBB" written, if any) and its resolved
    material library (roster [materials] with the team's overrides applied), name -> Material
    (or UnreadableMaterial)."""

    name: str
    colour: tuple[float, float, float] | None
    colour_hex: str | None
    materials: dict[str, Material | UnreadableMaterial]
    material_tables: dict[str, dict] = field(default_factory=dict, repr=False)  # merged TOML tables


@dataclass
class Rig:
    """The light rig shared by every class: lights (key first) and one ambient cube.

    turntable (default true): the rig turns with the view, as if the character stood on a turntable
    in front of a fixed camera and fixed lights, so every view is lit as the front view is. False:
    the lights stay fixed in the world while the camera orbits.
    """

    lights: list[Light]
    ambient: AmbientCube
    turntable: bool = True

    def lights_for_view(self, view: str, lights: list[Light] | None = None) -> list[Light]:
        """The lights (the rig's, or `lights`) for one view: rotated about +Y by the view's yaw when
        turntable is on."""
        lights = list(self.lights if lights is None else lights)
        yaw = VIEW_YAW[view]
        if not self.turntable or yaw == 0.0:
            return lights
        return [_turn_light(light, yaw) for light in lights]


@dataclass
class ClassSpec:
    """One class: its mesh (absolute path), where part labels come from, role -> labels, part ->
    material name (with per-team overrides), threshold overrides, and an optional ambient override."""

    name: str
    mesh: Path
    mesh_ref: str = ""              # the mesh path as written in the roster (relative to it)
    labels: str = "auto"
    sidecar: Path | None = None
    up: str = "+Y"
    scale: float = 1.0
    default_material: str | None = None
    roles: dict[str, list[str]] = field(default_factory=dict)
    parts: dict[str, str] = field(default_factory=dict)
    team_parts: dict[str, dict[str, str]] = field(default_factory=dict)
    thresholds: dict[str, dict[str, Threshold]] = field(default_factory=dict)
    ambient: AmbientCube | None = None
    override: dict = field(default_factory=dict)       # Material keys applied to all the class's materials
    lights: list[Light] | None = None                  # replaces the rig's lights for this class
    team_meshes: dict[str, Path] = field(default_factory=dict)   # team -> its own mesh (e.g. texture variants)
    file_albedo: bool = False                          # albedo colour/texture per part from the mesh file
    fix_normals: bool = False                          # flip bodies whose faces wind inward (meshio.orient_outward)
    # team -> library, when overridden
    materials: dict[str, dict[str, Material | UnreadableMaterial]] = field(default_factory=dict)
    poses: dict[str, Path] = field(default_factory=dict)   # pose name -> mesh, besides the class mesh (DEFAULT_POSE)
    loadouts: dict[str, Path] = field(default_factory=dict)   # loadout name -> weapon mesh (class model space)

    def mesh_for(self, team: str | None, pose: str | None = None) -> Path:
        """The mesh file for `team`: the team's own mesh when given, else the class mesh; a pose's
        mesh when `pose` names one of `poses` (poses are one mesh for every team)."""
        if pose is not None and pose != DEFAULT_POSE:
            return self.poses[pose]
        return self.team_meshes.get(team, self.mesh) if team is not None else self.mesh

    @property
    def pose_names(self) -> list[str]:
        """DEFAULT_POSE (the class mesh), then the roster's `poses` in their order."""
        return [DEFAULT_POSE, *self.poses]

    def parts_for(self, team: str) -> dict[str, str]:
        """part label -> material name for `team` (class parts, then the team's overrides)."""
        return {**self.parts, **self.team_parts.get(team, {})}


@dataclass
class Roster:
    name: str
    path: Path
    teams: dict[str, Team]
    classes: dict[str, ClassSpec]
    rig: Rig
    views: list[str] = field(default_factory=lambda: list(DEFAULT_VIEWS))
    silhouette_sizes: list[int] = field(default_factory=lambda: list(DEFAULT_SILHOUETTE_SIZES))
    thresholds: dict[str, dict[str, Threshold]] = field(default_factory=dict)
    quality: Quality = field(default_factory=Quality)
    viewing: ViewingConditions = DEFAULT_VIEWING        # how the colours are seen ([viewing])
    checks: list[str] = field(default_factory=lambda: default_checks(all_analyzers(), []))
    generate: str | None = None
    environments: list = field(default_factory=list)   # readkit.inputs.environments.Environment
    _geometry: dict = field(default_factory=dict, repr=False, compare=False)
    missing: dict[str, str] = field(default_factory=dict)   # class -> "<file>: classes.<c>.<key>: file not found: ..."
    # what the roster says about itself, shown in the report beside a relaxed threshold or a known
    # failure: {"roster": {check id: text}, "classes": {class: {"*" (the class) or check id: text}}}
    notes: dict = field(default_factory=dict)

    @property
    def team_names(self) -> list[str]:
        return list(self.teams)

    @property
    def class_names(self) -> list[str]:
        return list(self.classes)

    def _class(self, class_name: str) -> ClassSpec:
        if class_name not in self.classes:
            raise ValueError(f"{self.path}: classes.{class_name}: no such class "
                             f"(classes: {', '.join(self.classes)})")
        return self.classes[class_name]

    def part_roles(self, class_name: str) -> dict[str, list[str]]:
        """role -> part labels counted as that role (feet, legs, waist, chest, weapon, head ...)."""
        return {k: list(v) for k, v in self._class(class_name).roles.items()}

    def thresholds_for(self, class_name: str | None, check_id: str,
                       defaults: dict[str, Threshold] | None = None) -> dict[str, Threshold]:
        """metric -> Threshold of one check for one class (None: the roster level): the analyzer's
        defaults, then the roster's [thresholds.<id>], then the class's [classes.<c>.thresholds.<id>]."""
        out = {**(defaults or {}), **self.thresholds.get(check_id, {})}
        if class_name is not None:
            out.update(self._class(class_name).thresholds.get(check_id, {}))
        return out

    def grading(self, analyzer) -> Grading:
        """The Grading of one analyzer: roster-level thresholds, and each class that has its own."""
        defaults = analyzer.thresholds
        own = {c: self.thresholds_for(c, analyzer.id, defaults) for c, spec in self.classes.items()
               if analyzer.id in spec.thresholds}
        return Grading(self.thresholds_for(None, analyzer.id, defaults), own)

    def geometry(self, class_name: str, team: str | None = None, pose: str | None = None):
        """The class's Geometry (the team's own mesh when the class gives one, the pose's mesh for a
        pose), loaded once and cached on the roster (do not modify it)."""
        spec = self._class(class_name)
        mesh = spec.mesh_for(team, pose)
        key = (f"poses.{pose}" if pose not in (None, DEFAULT_POSE) else
               f"teams.{team}.mesh" if mesh != spec.mesh else "mesh")
        return self._load(spec, mesh, key)

    def _load(self, spec: ClassSpec, mesh: Path, key: str, labels: str | None = None):
        """One mesh file of a class, loaded with the class's labels (or `labels`), up and scale (the
        class's sidecar for the class mesh only; fix_normals applied), cached by path; errors name
        `key`."""
        if spec.name in self.missing:
            raise ValueError(self.missing[spec.name])
        if mesh not in self._geometry:
            from reference_shading.meshio import SidecarError, load_geometry

            try:
                geom = load_geometry(mesh, labels=labels or spec.labels,
                                     sidecar=spec.sidecar if mesh == spec.mesh else None,
                                     up=spec.up, scale=spec.scale)
            except ValueError as exc:
                where = "sidecar" if isinstance(exc, SidecarError) else key
                raise ValueError(f"{self.path}: classes.{spec.name}.{where}: {exc}") from None
            if spec.fix_normals:
                geom = orient_outward(geom)
            self._geometry[mesh] = geom
        return self._geometry[mesh]

    def loadout_weapon(self, class_name: str, loadout: str):
        """The loadout's weapon mesh alone, in the class's model space: loaded as the class mesh is
        (its up axis and scale: a loadout is authored on the class model, as a Workshop weapon is,
        so this is readkit.inputs.items.placed with no extra rotation, scale or offset)."""
        spec = self._class(class_name)
        if loadout not in spec.loadouts:
            raise ValueError(f"{self.path}: classes.{class_name}.loadouts.{loadout}: no such loadout "
                             f"(loadouts: {', '.join(spec.loadouts) or 'none'})")
        # its faces all become the one part "item" (worn_geometry): its own labels do not matter
        return self._load(spec, spec.loadouts[loadout], f"loadouts.{loadout}", labels="auto")

    def loadout_geometry(self, class_name: str, loadout: str):
        """The class mesh carrying one loadout: the faces of its "weapon" role's parts dropped and the
        loadout's weapon added (readkit.inputs.worn.worn_geometry, the merge a worn Workshop
        weapon uses), built once and cached on the roster (do not modify it)."""
        from readkit.inputs.worn import worn_geometry

        key = ("loadout", class_name, loadout)
        if key not in self._geometry:
            weapon = self.loadout_weapon(class_name, loadout)
            body = self.geometry(class_name)
            self._geometry[key] = worn_geometry(body, len(body.material_names), weapon,
                                                self.part_roles(class_name).get("weapon", []))
        return self._geometry[key]

    def materials_for(self, class_name: str, team: str):
        """(Geometry copy with face_material set per part, Scene.materials) for class × team; a
        ValueError naming the key when a material it uses is an UnreadableMaterial."""
        from reference_shading.scene_io import assign_materials

        spec = self._class(class_name)
        if team not in self.teams:
            raise ValueError(f"{self.path}: teams.{team}: no such team (teams: {', '.join(self.teams)})")
        source = self.geometry(class_name, team)
        geom = dataclasses.replace(source, face_material=source.face_material.copy(),
                                   material_names=list(source.material_names))
        where = f"{self.path}: classes.{class_name}"
        library = spec.materials.get(team) or self.teams[team].materials
        materials = assign_materials(geom, library, spec.default_material,
                                     spec.parts_for(team), where)
        for material in materials:
            if isinstance(material, UnreadableMaterial):
                raise ValueError(material.reason)
        if spec.file_albedo:
            materials = _with_file_albedo(source, geom, library, spec, team, where)
        return geom, materials

    def scene(self, class_name: str, team: str, view: str = "front", height_px: int | None = None,
              spp: int | None = None) -> Scene:
        """The Scene for one class, team and view: orthographic orbit camera around the mesh bounds,
        the roster's rig (or the class's ambient override), materials per part for the team."""
        from reference_shading.camera import orbit_camera

        if view not in VIEW_YAW:
            raise ValueError(f"{self.path}: views: unknown view {view!r} (known: {', '.join(VIEW_YAW)})")
        geom, materials = self.materials_for(class_name, team)
        spec = self.classes[class_name]
        camera = orbit_camera(geom.bounds, view=view, projection="orthographic",
                              height_px=int(height_px or self.quality.height_px),
                              spp=int(spp or self.quality.spp))
        ambient = spec.ambient if spec.ambient is not None else self.rig.ambient
        return Scene(geometry=geom, materials=materials, lights=self.rig.lights_for_view(view, spec.lights), ambient=ambient,
                     camera=camera, name=f"{self.name}/{class_name}/{team}/{view}")

    def pose_scene(self, class_name: str, pose: str, view: str, height_px: int,
                   loadout: str | None = None) -> Scene:
        """A coverage-only Scene of one of the class's poses (or, with `loadout`, of the class mesh
        carrying that loadout: loadout_geometry), framed as scene() frames the class mesh, with one
        plain material (a silhouette needs no shading, and a pose mesh need not carry the class's
        parts)."""
        from reference_shading.camera import orbit_camera

        source = (self.loadout_geometry(class_name, loadout) if loadout is not None
                  else self.geometry(class_name, None, pose))
        pose = pose if loadout is None else f"loadout {loadout}"
        geom = dataclasses.replace(source, face_material=np.zeros_like(source.face_material),
                                   material_names=["default"])
        camera = orbit_camera(geom.bounds, view=view, projection="orthographic", height_px=int(height_px),
                              spp=int(self.quality.spp))
        return Scene(geometry=geom, materials=[Material()], lights=self.rig.lights_for_view(view),
                     ambient=self.rig.ambient, camera=camera, name=f"{self.name}/{class_name}/{pose}/{view}")

    def settings(self) -> dict:
        """JSON-able settings for reports: quality, viewing conditions, views, sizes, checks, notes."""
        return {**self.quality.to_dict(), "viewing": self.viewing.to_dict(), "views": list(self.views),
                "silhouette_sizes": list(self.silhouette_sizes), "checks": list(self.checks),
                **({"notes": self.notes} if self.notes else {})}


# ----------------------------------------------------------------------------------------- loading

def load_roster(path, check_meshes: bool = True) -> Roster:
    """Read and validate a roster TOML file (see the module docstring and docs/roster_format.md).

    Meshes are resolved relative to the roster file; when one is missing and the roster names a
    `generate` module (only under readkit.examples.), its build_roster_meshes(dir) is called first.
    A mesh, team mesh or sidecar file still missing then is a ValueError
    "<file>: classes.<c>.<key>: file not found: <path>" — raised here when check_meshes is true
    (the default), else recorded in Roster.missing and raised by Roster.geometry(<c>) for that class
    only (the audit turns it into error findings and audits the other classes). A texture or warp
    image that cannot be read ("<file>: materials.<m>.<key>: file not found: <path>", or the team's
    or class's override key) likewise: raised here when check_meshes is true, else the material is
    an UnreadableMaterial and Roster.materials_for raises for the classes that use it.
    """
    path = Path(path)
    doc = read_toml(path, _TOP_KEYS)
    f = str(path)
    base = path.parent

    name, generate = name_and_generator(doc, path)

    views = _string_list(doc.get("views", list(DEFAULT_VIEWS)), f"{f}: views", nonempty=True)
    for i, v in enumerate(views):
        parse_choice(v, f"{f}: views[{i}]", tuple(VIEW_YAW))
    _unique(views, f"{f}: views")

    sizes_doc = doc.get("silhouette_sizes", list(DEFAULT_SILHOUETTE_SIZES))
    if not isinstance(sizes_doc, list) or not sizes_doc:
        raise ValueError(f"{f}: silhouette_sizes: expected a non-empty list of integers, found {sizes_doc!r}")
    sizes = [parse_number(s, f"{f}: silhouette_sizes[{i}]", 2, 4096, integer=True) for i, s in enumerate(sizes_doc)]
    _unique(sizes, f"{f}: silhouette_sizes")

    registry = all_analyzers()
    checks = None
    if "checks" in doc:
        checks = _string_list(doc["checks"], f"{f}: checks", nonempty=True)
        for i, c in enumerate(checks):
            parse_choice(c, f"{f}: checks[{i}]", tuple(registry))
        _unique(checks, f"{f}: checks")

    quality = _quality(doc.get("quality", {}), f"{f}: quality")
    viewing = viewing_conditions(doc.get("viewing", {}), f"{f}: viewing")
    thresholds = _thresholds(doc.get("thresholds", {}), f"{f}: thresholds")
    rig = _rig(doc.get("rig", {}), f"{f}: rig")
    default_roles = _roles(doc.get("roles", DEFAULT_ROLES), f"{f}: roles")

    parse_material = _material_parser(base, defer=not check_meshes)
    defaults = _table(doc.get("material_defaults", {}), f"{f}: material_defaults")
    if defaults:                                     # its own mistakes name its own keys
        parse_material(defaults, f"{f}: material_defaults", "material_defaults")
    library_doc = {mname: {**defaults, **_table(mdoc, f"{f}: materials.{mname}")}   # whole values replaced
                   for mname, mdoc in _table(doc.get("materials", {}), f"{f}: materials").items()}
    for mname, mdoc in library_doc.items():          # first: texture errors name the library's key
        parse_material(mdoc, f"{f}: materials.{mname}", mname)
    teams = _teams(doc.get("teams"), library_doc, defaults, f, parse_material)

    classes_doc = doc.get("classes")
    if classes_doc is None:
        raise ValueError(f"{f}: classes: missing; expected at least one [classes.<name>] table")
    classes_doc = _table(classes_doc, f"{f}: classes")
    if not classes_doc:
        raise ValueError(f"{f}: classes: expected at least one [classes.<name>] table, found none")
    classes = {cname: _class_spec(cname, cdoc, f, base, teams, default_roles, parse_material)
               for cname, cdoc in classes_doc.items()}

    environments = roster_environments(doc.get("environments"), f, base, list(teams))
    if checks is None:               # without environments, the checks that read them are left out
        checks = default_checks(registry, environments)
    missing = _missing_files(classes, generate, f)
    if missing and check_meshes:
        raise ValueError(next(iter(missing.values())))
    return Roster(name=name, path=path, teams=teams, classes=classes, rig=rig, views=views,
                  silhouette_sizes=sizes, thresholds=thresholds, quality=quality, checks=checks,
                  generate=generate, missing=missing, viewing=viewing,
                  environments=environments, notes=_all_notes(doc, classes_doc, f, tuple(registry)))


def _notes(value, where, check_ids, whole: bool) -> dict[str, str]:
    """`notes`: a table check id -> text, or (with `whole`, for a class) one text about the class,
    kept under "*"."""
    if whole and isinstance(value, str):
        return {"*": value}
    if not isinstance(value, dict):
        raise ValueError(f"{where}: expected {'a string or ' if whole else ''}a table of check id = text, "
                         f"found {type(value).__name__}")
    for k, v in value.items():
        parse_choice(k, f"{where}.{k}", check_ids)
        if not isinstance(v, str):
            raise ValueError(f"{where}.{k}: expected a string, found {type(v).__name__}")
    return dict(value)


def _all_notes(doc, classes_doc, f, check_ids) -> dict:
    out = {}
    if "notes" in doc:
        out["roster"] = _notes(doc["notes"], f"{f}: notes", check_ids, whole=False)
    per = {c: _notes(d["notes"], f"{f}: classes.{c}.notes", check_ids, whole=True)
           for c, d in classes_doc.items() if isinstance(d, dict) and "notes" in d}
    if per:
        out["classes"] = per
    return out


def _quality(d, where) -> Quality:
    """[quality]: a missing key keeps Quality's default (the one place the defaults are written)."""
    check_keys(d, _QUALITY_KEYS, where)
    q = Quality()
    height = parse_number(d.get("height_px", q.height_px), f"{where}.height_px", 2, 8192, integer=True)
    spp = parse_number(d.get("spp", q.spp), f"{where}.spp", 1, 1024, integer=True)
    thumb = parse_number(d.get("thumbnail_px", q.thumbnail_px), f"{where}.thumbnail_px", 2, 8192, integer=True)
    space = parse_choice(d.get("colour_space", q.colour_space), f"{where}.colour_space", COLOUR_SPACES)
    threads = parse_number(d.get("threads", q.threads), f"{where}.threads", 0, 1024, integer=True)
    return Quality(height_px=height, spp=spp, thumbnail_px=thumb, colour_space=space, threads=threads)


def viewing_conditions(d, where) -> ViewingConditions:
    """[viewing] (roster or image manifest): a missing key keeps ViewingConditions' default."""
    d = _table(d, where)
    check_keys(d, _VIEWING_KEYS, where)
    v = DEFAULT_VIEWING
    white = parse_number(d.get("white_cd_m2", v.white_cd_m2), f"{where}.white_cd_m2", 0.1, 10000)
    background = parse_number(d.get("background", v.background), f"{where}.background", 0.1, 100)
    surround = parse_choice(d.get("surround", v.surround), f"{where}.surround", tuple(SURROUNDS))
    return ViewingConditions(white_cd_m2=float(white), background=float(background), surround=surround)


def _threshold(d, where) -> Threshold:
    check_keys(d, {"good", "poor"}, where)
    for key in ("good", "poor"):
        if key not in d:
            raise ValueError(f"{where}.{key}: missing; expected a number (a threshold needs good and poor)")
    good = parse_number(d["good"], f"{where}.good")
    poor = parse_number(d["poor"], f"{where}.poor")
    if good == poor:
        raise ValueError(f"{where}: expected good != poor, found good = poor = {good}")
    return Threshold(good, poor)


def _thresholds(d, where, registry=None) -> dict[str, dict[str, Threshold]]:
    """check id -> metric -> Threshold, from [thresholds.<id>.<metric>] good/poor tables, or a flat
    [thresholds.<id>] good/poor for a check with one metric (the analyzers declare their metrics).
    `registry`: id -> Analyzer of the checks allowed (default: the roster's, all_analyzers())."""
    d = _table(d, where)
    registry = all_analyzers() if registry is None else registry
    out: dict[str, dict[str, Threshold]] = {}
    for check_id, t in d.items():
        at = f"{where}.{check_id}"
        if check_id not in registry:
            raise ValueError(f"{at}: unknown check id (expected one of {', '.join(registry)})")
        metrics = registry[check_id].metrics
        t = _table(t, at)
        entry: dict[str, Threshold] = {}
        flat = {k: v for k, v in t.items() if not isinstance(v, dict)}
        if flat:
            if len(metrics) != 1:
                raise ValueError(f"{at}: expected one [{at.split(': ', 1)[1]}.<metric>] table per metric "
                                 f"({', '.join(metrics)}), found good/poor for the whole check")
            entry[next(iter(metrics))] = _threshold(flat, at)
        for metric, sub in t.items():
            if isinstance(sub, dict):
                if metric not in metrics:
                    raise ValueError(f"{at}.{metric}: unknown metric (metrics of {check_id}: {', '.join(metrics)})")
                entry[metric] = _threshold(sub, f"{at}.{metric}")
        if not entry:
            raise ValueError(f"{at}: expected good and poor numbers, found an empty table")
        out[check_id] = entry
    return out


def _rig(d, where) -> Rig:
    check_keys(d, _RIG_KEYS, where)
    lights_doc = d.get("lights", [])
    if not isinstance(lights_doc, list) or not all(isinstance(x, dict) for x in lights_doc):
        raise ValueError(f"{where}.lights: expected [[rig.lights]] tables, found {type(lights_doc).__name__}")
    lights = [light_from_dict(t, f"{where}.lights[{i}]") for i, t in enumerate(lights_doc)]
    ambient = ambient_from_dict(d.get("ambient", {}), f"{where}.ambient")
    turntable = parse_bool(d.get("turntable", True), f"{where}.turntable")
    return Rig(lights=lights, ambient=ambient, turntable=turntable)


def _turn_light(light: Light, yaw_deg: float) -> Light:
    """The light rotated about +Y by yaw (the same turn that takes the front eye to the view's eye;
    the ambient cube is left as it is: it stands for the surroundings)."""
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))

    def turn(v):
        x, y, z = v
        return (c * x + s * z, y, -s * x + c * z)

    return dataclasses.replace(light, direction=turn(light.direction), position=turn(light.position))


def _roles(d, where) -> dict[str, list[str]]:
    d = _table(d, where)
    return {role: _string_list(labels, f"{where}.{role}", nonempty=True) for role, labels in d.items()}


def _material_parser(base: Path, defer: bool):
    """material_from_dict(table, where, base, name) reading each texture file once per roster: a
    material that names a file read before shares its image, or its error (the [materials] library
    is parsed first, so a team or class that overrides only a material's colour is told the library
    key of the texture that cannot be read). defer: such a material is an UnreadableMaterial
    instead of an error."""
    images: dict = {}                                # (path, colour) -> image, or the error text

    def read(path, where, colour):
        key = (path, colour)
        if key not in images:
            try:
                images[key] = read_image(path, where, colour=colour)
            except UnreadableImage as exc:
                images[key] = str(exc)
        if isinstance(images[key], str):
            raise UnreadableImage(images[key])
        return images[key]

    def parse(table: dict, where: str, name: str):
        try:
            return material_from_dict(table, where, base, name, read_image=read)
        except UnreadableImage as exc:
            if not defer:
                raise
            return UnreadableMaterial(name, str(exc))

    return parse


def _teams(d, library_doc: dict, defaults: dict, f: str, parse_material) -> dict[str, Team]:
    if d is None:
        raise ValueError(f"{f}: teams: missing; expected [teams.<name>] tables (e.g. red and blu)")
    d = _table(d, f"{f}: teams")
    if not d:
        raise ValueError(f"{f}: teams: expected at least one [teams.<name>] table, found none")
    teams = {}
    for tname, tdoc in d.items():
        at = f"{f}: teams.{tname}"
        check_keys(tdoc, _TEAM_KEYS, at)
        colour_hex = tdoc.get("colour") if isinstance(tdoc.get("colour"), str) else None
        colour = parse_colour(tdoc["colour"], f"{at}.colour") if "colour" in tdoc else None
        overrides = _table(tdoc.get("materials", {}), f"{at}.materials")
        materials, tables = {}, {}
        for mname in list(library_doc) + [m for m in overrides if m not in library_doc]:
            merged = dict(library_doc.get(mname, defaults))
            where = f"{f}: materials.{mname}"
            if mname in overrides:
                merged.update(_table(overrides[mname], f"{at}.materials.{mname}"))
                where = f"{at}.materials.{mname}"
            materials[mname] = parse_material(merged, where, mname)
            tables[mname] = merged
        teams[tname] = Team(name=tname, colour=colour, colour_hex=colour_hex, materials=materials,
                            material_tables=tables)
    return teams


def _class_spec(cname: str, d, f: str, base: Path, teams: dict[str, Team], default_roles,
                parse_material) -> ClassSpec:
    at = f"{f}: classes.{cname}"
    check_keys(d, _CLASS_KEYS, at)
    if "mesh" not in d:
        raise ValueError(f"{at}.mesh: missing; expected a mesh file path (OBJ, GLB, glTF, PLY)")
    mesh = base / _string(d["mesh"], f"{at}.mesh")
    labels = parse_choice(d.get("labels", "auto"), f"{at}.labels", LABEL_SOURCES)
    sidecar = None
    if "sidecar" in d:
        sidecar = base / _string(d["sidecar"], f"{at}.sidecar")   # existence: _missing_files
    if labels == "sidecar" and sidecar is None:
        sidecar = Path(default_sidecar(mesh))        # the one meshio looks for: a missing one is named
    up = parse_choice(d.get("up", "+Y"), f"{at}.up", UP_AXES)
    scale = parse_scale(d.get("scale", 1.0), f"{at}.scale")
    roles = _roles(d["roles"], f"{at}.roles") if "roles" in d else {k: list(v) for k, v in default_roles.items()}

    all_materials = set().union(*(t.materials for t in teams.values()))
    default_material = None
    if "material" in d:
        default_material = _string(d["material"], f"{at}.material")
        _known_material(default_material, teams, f"{at}.material")

    def part_map(table, where):
        table = _table(table, where)
        out = {}
        for part, mat in table.items():
            out[part] = _string(mat, f"{where}.{part}")
            _known_material(out[part], teams, f"{where}.{part}")
        return out

    parts = part_map(d.get("parts", {}), f"{at}.parts")
    if not parts and default_material is None and not all_materials:
        raise ValueError(f"{at}.parts: expected part = material entries (or a class material), "
                         f"and the roster has no [materials]")
    team_parts, team_meshes = {}, {}
    for tname, tdoc in _table(d.get("teams", {}), f"{at}.teams").items():
        if tname not in teams:
            raise ValueError(f"{at}.teams.{tname}: no such team (teams: {', '.join(teams)})")
        check_keys(tdoc, _CLASS_TEAM_KEYS, f"{at}.teams.{tname}")
        team_parts[tname] = part_map(tdoc.get("parts", {}), f"{at}.teams.{tname}.parts")
        if "mesh" in tdoc:
            team_meshes[tname] = base / _string(tdoc["mesh"], f"{at}.teams.{tname}.mesh")
    file_albedo = parse_bool(d.get("file_albedo", False), f"{at}.file_albedo")
    fix_normals = parse_bool(d.get("fix_normals", False), f"{at}.fix_normals")
    thresholds = _thresholds(d.get("thresholds", {}), f"{at}.thresholds")
    ambient = ambient_from_dict(d["ambient"], f"{at}.ambient") if "ambient" in d else None
    lights = None
    if "lights" in d:
        if not isinstance(d["lights"], list) or not all(isinstance(x, dict) for x in d["lights"]):
            raise ValueError(f"{at}.lights: expected [[classes.{cname}.lights]] tables")
        lights = [light_from_dict(t, f"{at}.lights[{i}]") for i, t in enumerate(d["lights"])]
    override = dict(_table(d.get("override", {}), f"{at}.override"))
    poses = _poses(d.get("poses", {}), f"{at}.poses", base)
    materials = {}
    if override:
        check_keys(override, _MATERIAL_KEYS, f"{at}.override")
        for tname, team in teams.items():
            materials[tname] = {m: parse_material({**t, **override}, f"{at}.override", m)
                                for m, t in team.material_tables.items()}
    return ClassSpec(name=cname, mesh=mesh, mesh_ref=d["mesh"], labels=labels, sidecar=sidecar, up=up, scale=scale,
                     default_material=default_material, roles=roles, parts=parts, team_parts=team_parts,
                     thresholds=thresholds, ambient=ambient, override=override, materials=materials,
                     lights=lights, team_meshes=team_meshes, file_albedo=file_albedo,
                     fix_normals=fix_normals, poses=poses,
                     loadouts=_loadouts(d.get("loadouts", {}), f"{at}.loadouts", base, poses))


def _poses(table, where: str, base: Path) -> dict[str, Path]:
    """`poses = { idle = "idle.obj", run = "run.obj" }`: pose name -> mesh path (existence:
    _missing_files). The class mesh is the pose DEFAULT_POSE, which a roster cannot redefine."""
    out = {}
    for name, mesh in _table(table, where).items():
        if name == DEFAULT_POSE:
            raise ValueError(f"{where}.{name}: {DEFAULT_POSE!r} is the class mesh's own pose; "
                             f"expected another pose name")
        out[name] = base / _string(mesh, f"{where}.{name}")
    return out


def _loadouts(table, where: str, base: Path, poses: dict) -> dict[str, Path]:
    """`loadouts = { shotgun = "soldier_shotgun.glb" }`: loadout name -> weapon mesh path (existence:
    _missing_files). Poses and loadouts are named in one namespace (a silhouette finding names a pose
    or a loadout by its name alone), so a loadout may not take DEFAULT_POSE or a pose's name."""
    out = {}
    for name, mesh in _table(table, where).items():
        if name == DEFAULT_POSE:
            raise ValueError(f"{where}.{name}: {DEFAULT_POSE!r} is the class mesh's own pose; "
                             f"expected another loadout name")
        if name in poses:
            raise ValueError(f"{where}.{name}: also the name of a pose (poses: {', '.join(poses)}); expected a "
                             f"name of its own (findings name a pose or a loadout by its name)")
        out[name] = base / _string(mesh, f"{where}.{name}")
    return out


def _with_file_albedo(source, geom, library, spec: ClassSpec, team: str, where: str) -> list[Material]:
    """One material slot per part: the part's roster material with its albedo colour and texture
    taken from the mesh file's material that most of the part's faces use (MTL Kd/map_Kd, glTF
    baseColor). Rewrites geom.face_material/material_names in place."""
    parts = spec.parts_for(team)
    out = []
    for i, part in enumerate(geom.part_names):
        name = parts.get(part, spec.default_material)
        template = library.get(name) if name else (next(iter(library.values())) if library else Material())
        faces = source.face_material[source.face_part == i]
        kw = {"name": part}
        if len(faces) and source.material_names:
            file_name = source.material_names[int(np.bincount(faces).argmax())]
            fm = source.file_materials.get(file_name, {})
            if fm.get("albedo") is not None:
                kw["albedo"] = tuple(float(x) for x in fm["albedo"])
            if fm.get("albedo_texture") is not None:
                kw["albedo_texture"] = fm["albedo_texture"]
        out.append(dataclasses.replace(template, **kw))
    geom.face_material = geom.face_part.astype(np.int32).copy()
    geom.material_names = list(geom.part_names)
    return out


def _known_material(name: str, teams: dict[str, Team], where: str) -> None:
    for t in teams.values():
        if name not in t.materials:
            raise ValueError(f"{where}: no material {name!r} for team {t.name} "
                             f"(materials: {', '.join(t.materials) or 'none'})")


def _missing_files(classes: dict[str, ClassSpec], generate: str | None, f: str) -> dict[str, str]:
    """Run the roster's generator where a mesh is missing or where it built the files before (its
    stamp file is there: the builder itself skips the work while the stamp matches, and rebuilds
    meshes made by an older builder), then class -> the one-line error for its first file still
    missing (mesh, then sidecar, then team meshes), in roster order."""
    if generate:
        from readkit.examples import builder as example_builder

        builder = example_builder(generate, "build_roster_meshes", f)
        stamp = getattr(importlib.import_module(generate), "STAMP_NAME", None)
        for out_dir in sorted({c.mesh.parent for c in classes.values()
                               if not c.mesh.is_file() or (stamp and (c.mesh.parent / stamp).is_file())}):
            builder(out_dir)
    hint = f" (after running generate = {generate!r})" if generate else ""
    missing = {}
    for c in classes.values():
        files = [("mesh", c.mesh, hint)]
        if c.sidecar is not None:
            files.append(("sidecar", c.sidecar, ""))
        files += [(f"teams.{t}.mesh", m, "") for t, m in c.team_meshes.items()]
        files += [(f"poses.{p}", m, hint) for p, m in c.poses.items()]
        files += [(f"loadouts.{name}", m, hint) for name, m in c.loadouts.items()]
        for key, file, extra in files:
            if not file.is_file():
                what = "not a file" if file.exists() else "file not found"
                missing[c.name] = f"{f}: classes.{c.name}.{key}: {what}: {file}{extra}"
                break
    return missing


def _table(value, where) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{where}: expected a table, found {type(value).__name__} {value!r}")
    return value


def name_and_generator(doc: dict, path: Path) -> tuple[str, str | None]:
    """A roster's or item file's `name` (default: its folder's name, or the file's stem) and
    `generate` (a module under readkit.examples., or None), validated."""
    f = str(path)
    name = _string(doc.get("name", path.parent.name or path.stem), f"{f}: name")
    generate = doc.get("generate")
    if generate is not None:
        generate = _string(generate, f"{f}: generate")
        if not generate.startswith(GENERATOR_PREFIX) or generate == GENERATOR_PREFIX:
            raise ValueError(f"{f}: generate: expected a module under {GENERATOR_PREFIX}, found {generate!r}")
    return name, generate


def _string(value, where) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where}: expected a non-empty string, found {value!r}")
    return value


def _string_list(value, where, nonempty=False) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(x, str) and x for x in value):
        raise ValueError(f"{where}: expected a list of strings, found {value!r}")
    if nonempty and not value:
        raise ValueError(f"{where}: expected a non-empty list of strings, found []")
    return list(value)


def _unique(items, where) -> None:
    seen = set()
    for x in items:
        if x in seen:
            raise ValueError(f"{where}: expected distinct entries, found {x!r} twice")
        seen.add(x)


__all__ = ["COLOUR_SPACES", "ClassSpec", "Quality", "Rig", "Roster", "Team", "UnreadableMaterial", "load_roster"]
