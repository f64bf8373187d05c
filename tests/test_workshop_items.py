"""examples/workshop_items on examples/tf2_roster: every planted flaw fails its own check and only
that one; the good items fail nothing; the audit exits 1."""
from __future__ import annotations

import pytest

from assets import EXAMPLE, EXAMPLES
from readkit.audit.items import run_items

ITEMS = EXAMPLES / "workshop_items" / "items.toml"
FLAWS = {"giant_hat": "item_silhouette", "black_coat": "item_palette", "red_on_both": "item_team",
         "noisy_scarf": "item_noise", "dense_minigun": "item_technical", "huge_texture_cap": "item_technical"}
GOOD = ("team_cap", "chest_badge", "rocket_reskin", "medic_cap")


@pytest.fixture(scope="module")
def result():
    return run_items(ITEMS, EXAMPLE, in_process=True)


def test_each_flaw_fails_its_own_check_only(result):
    checks = result.report["checks"]
    assert not [c["key"] for c in checks if c["status"] == "error"]
    failing = {(c["subject"].split("::")[0], c["id"]) for c in checks if c["status"] == "fail"}
    assert failing == set(FLAWS.items())
    items = {c["subject"].split("::")[0] for c in checks}
    assert items == set(FLAWS) | set(GOOD)
    assert result.exit_code() == 1


def test_the_giant_hat_names_the_class_it_resembles(result):
    c = next(c for c in result.report["checks"] if c["key"] == "giant_hat::soldier::-::front::item_silhouette")
    assert c["details"]["nearest_class"] == "heavy" and "resembles heavy" in c["reason"]


def test_the_source_item_was_read_from_smd_vmt_vtf(result):
    tech = next(c for c in result.report["checks"] if c["key"] == "chest_badge::soldier::-::-::item_technical")
    assert tech["details"]["textures"] == ["64x64"] and tech["details"]["triangles"] > 0
