"""Broken inputs say what is wrong in words, and one broken class never stops the others
(ARCHITECTURE.md, "Inputs are untrusted"): unreadable textures, damaged meshes, bad sidecars.
"""
from __future__ import annotations

import numpy as np
import pytest

from hard_helpers import png_bytes
from reference_shading.textures import UnreadableImage, read_image


# ------------------------------------------------------------------------------ texture files

def _random_png(width=32, height=32) -> bytes:
    rows = np.random.default_rng(0).integers(0, 256, (height, width, 3))
    return png_bytes(width, height, 8, 2, rows)


@pytest.mark.parametrize("data, message", [
    (None, "w: file not found: {p}"),
    (b"hello\n", "w: {p}: cannot read image: not an image file (or not a format Pillow reads)"),
    (b"", "w: {p}: cannot read image: not an image file (or not a format Pillow reads)"),
    (_random_png()[:200], "w: {p}: cannot read image: truncated or corrupt (image file is truncated)"),
], ids=["missing", "text", "empty", "truncated png"])
def test_read_image_says_what_is_wrong(tmp_path, data, message):
    p = tmp_path / "t.png"
    if data is not None:
        p.write_bytes(data)
    with pytest.raises(UnreadableImage) as info:
        read_image(p, "w")
    assert str(info.value) == message.format(p=p)


def test_read_image_without_where_leads_with_the_path(tmp_path):
    with pytest.raises(UnreadableImage, match=r"^/.*nope\.png: file not found$"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "d.png").mkdir()
    with pytest.raises(UnreadableImage, match=r"^w: not a file: /.*d\.png$"):
        read_image(tmp_path / "d.png", "w")
