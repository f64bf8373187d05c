"""Poses: a class's other meshes (roster `poses`), rendered for its silhouettes and compared pose by pose."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from assets import mini_roster, write_roster
from readkit.analyzers.base import Inputs
from readkit.analyzers.silhouette import ANALYZER
from readkit.audit.plan import RenderPlan
from readkit.audit.render import render_roster
from readkit.examples.tf2_characters import character_parts
from readkit.inputs.roster import DEFAULT_POSE, load_roster
from test_shape_distance import figure


def _with_pose(tmp_path, poses: str):
    text = mini_roster(views=("front", "side"), silhouette_sizes=(32, 16)).replace(
        'mesh = "box.glb"\n', f'mesh = "box.glb"\nposes = {poses}\n')
    path = write_roster(tmp_path, text)
    return path


def _tall_glb(path):
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box((0.2, 1.6, 0.2)), node_name="pole", geom_name="pole")
    scene.export(path)


def test_poses_are_parsed_rendered_and_keyed(tmp_path):
    _tall_glb(tmp_path / "pole.glb")
    roster = load_roster(_with_pose(tmp_path, '{ tall = "pole.glb" }'))
    spec = roster.classes["box"]
    assert spec.poses == {"tall": tmp_path / "pole.glb"}
    assert spec.pose_names == [DEFAULT_POSE, "tall"]
    out = render_roster(roster, RenderPlan(frame_needs=None, thumbnail_needs=None, silhouettes=True))
    assert not out.broken
    assert sorted(out.pose_silhouettes) == sorted(("box", "tall", v, s) for v in ("front", "side") for s in (32, 16))
    pole = out.pose_silhouettes[("box", "tall", "front", 32)]
    rows, cols = np.nonzero(pole)
    # the pole's own framing: 1.6 tall, 0.2 wide -> about 8:1 on screen, unlike the box
    assert (np.ptp(rows) + 1) / (np.ptp(cols) + 1) > 4
    assert not np.array_equal(pole, out.silhouettes[("box", "front", 32)])


@pytest.mark.parametrize("poses, message", [
    ('{ default = "box.glb" }', r"classes.box.poses.default: 'default' is the class mesh's own pose"),
    ('{ run = 3 }', r"classes.box.poses.run: expected a non-empty string, found 3"),
    ('"run.glb"', r"classes.box.poses: expected a table, found str"),
])
def test_bad_poses_name_file_and_key(tmp_path, poses, message):
    path = _with_pose(tmp_path, poses)
    with pytest.raises(ValueError, match=message) as info:
        load_roster(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_missing_pose_mesh_is_that_class_error(tmp_path):
    path = _with_pose(tmp_path, '{ run = "run.glb" }')
    with pytest.raises(ValueError, match=r"classes.box.poses.run: file not found: .*run.glb"):
        load_roster(path)


def _two_class_inputs(pose_of_a: np.ndarray) -> Inputs:
    a, b = figure(arm_deg=-30), figure(broad=True, hat=True, weapon=True, arm_deg=10)
    sil = {(c, "front", s): m for c, m in (("a", a), ("b", b)) for s in (32, 96)}
    return Inputs(silhouettes=sil, pose_silhouettes={("a", "raised", "front", s): pose_of_a for s in (32, 96)})


def test_a_pose_that_collides_with_another_class_fails_and_is_named():
    b = figure(broad=True, hat=True, weapon=True, arm_deg=10)
    res = {m.subject: m for m in ANALYZER.run(_two_class_inputs(b), ANALYZER.thresholds)}
    assert res["a"].status == "fail" and res["a"].value == 0.0
    assert (res["a"].details["pose"], res["a"].details["nearest_pose"]) == ("raised", DEFAULT_POSE)
    assert "a (raised)" in res["a"].reason
    pair = res["roster"].details["most_confusable_pair"]
    assert pair["classes"] == ["a", "b"] and pair["poses"] == ["raised", DEFAULT_POSE] and pair["distance"] == 0.0
    assert res["roster"].details["poses"] == {"a": [DEFAULT_POSE, "raised"], "b": [DEFAULT_POSE]}


def test_a_pose_of_the_same_figure_keeps_the_class_apart():
    res = {m.subject: m for m in ANALYZER.run(_two_class_inputs(figure(arm_deg=40)), ANALYZER.thresholds)}
    free = {m.subject: m for m in ANALYZER.run(_two_class_inputs(figure(arm_deg=-30)), ANALYZER.thresholds)}
    assert res["a"].value > 0.06
    assert res["a"].value <= free["a"].value + 1e-12           # more poses can only bring classes closer
    assert res["roster"].value == 1.0                          # every pose still identified as its class


def test_generator_poses_move_the_parts_they_name():
    still, aim, run = character_parts("heavy"), character_parts("heavy", "aim"), character_parts("scout", "run")
    assert aim["weapon"].bounds[1][1] > still["weapon"].bounds[1][1] + 0.1          # the gun is raised
    assert np.allclose(aim["chest"].vertices, still["chest"].vertices)             # the body is not
    scout = character_parts("scout")
    assert np.ptp(run["feet"].vertices[:, 2]) > np.ptp(scout["feet"].vertices[:, 2]) + 0.3   # a stride
    with pytest.raises(ValueError, match="pose 'dance'"):
        character_parts("heavy", "dance")
