"""Draw docs/silhouette_scale.png: what values of the silhouette distance look like.

Run:  OPENBLAS_NUM_THREADS=1 python docs/silhouette_scale.py
Pairs of drawn figures (the test suite's figure(), tests/test_shape_distance.py), each with its
silhouette_distance, from a small pose change to a different kind of shape.
"""
import os
import sys
from pathlib import Path

os.environ["OPENBLAS_NUM_THREADS"] = "1"
ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from readkit.analyzers.silhouette import silhouette_distance  # noqa: E402
from test_shape_distance import BASE, figure  # noqa: E402

post = np.zeros_like(BASE)
post[20:150, 70:90] = True                                     # a plain post as tall as a figure
PAIRS = [("arm moved 5°", figure(arm_deg=-25)), ("arm raised", figure(arm_deg=45)),
         ("hat added", figure(hat=True)), ("rifle raised", figure(weapon=True, arm_deg=45)),
         ("upside down", BASE[::-1]), ("a post", post)]


def main() -> None:
    fig, axes = plt.subplots(1, len(PAIRS), figsize=(1.55 * len(PAIRS), 1.9), dpi=80)
    for ax, (name, other) in zip(axes, PAIRS):
        d = silhouette_distance(BASE, other)
        h = max(BASE.shape[0], other.shape[0])
        img = np.zeros((h, BASE.shape[1] + other.shape[1]), np.uint8)
        img[:BASE.shape[0], :BASE.shape[1]] = BASE * 255
        img[:other.shape[0], BASE.shape[1]:] = other * 170
        ax.imshow(img, cmap="gray", interpolation="nearest")
        ax.set_title(f"{d:.2f}", fontsize=11)
        ax.set_xlabel(name, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout(pad=0.3)
    out = ROOT / "docs" / "silhouette_scale.png"
    fig.savefig(out)
    print(out, [f"{n}: {silhouette_distance(BASE, o):.3f}" for n, o in PAIRS])


if __name__ == "__main__":
    main()
