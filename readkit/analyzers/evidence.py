"""Evidence kinds: what a finding shows people beside its numbers, as data for the HTML report.

A Measurement's `evidence` is a list of these; its `details` hold the numbers (report.json), these
hold the pictures, tables and plot data (the HTML report only, never report.json). Each kind is a
frozen dataclass with a KIND name. An analyzer declares the KIND names its findings carry
(`Analyzer.evidence`), and the report draws each kind with one renderer of its own, so nothing in
readkit/report/ knows which check made a picture: a new analyzer needs no change there.

Where the report puts them: the evidence of a roster-level finding (subject "roster") opens the
check's section; a class's PlotSeries are overlaid with those of the same class's other findings
(one line per team and view, one plot per position among the finding's series); everything else
is shown with the finding that carries it.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np


@dataclass(frozen=True, eq=False)
class Picture:
    """One image and its caption. `image`: uint8 (H,W), (H,W,3) or (H,W,4) shown as is, a bool mask
    (white where True), or a float (H,W) scalar map drawn through a colour map whose scale the report
    adds to the caption."""

    KIND: ClassVar[str] = "picture"
    image: np.ndarray
    caption: str


@dataclass(frozen=True)
class PictureRow:
    """Pictures side by side under a heading, e.g. two silhouettes and their overlay."""

    KIND: ClassVar[str] = "picture_row"
    title: str
    pictures: tuple[Picture, ...]
    note: str = ""


@dataclass(frozen=True, eq=False)
class MaskSheet:
    """Coverage masks, (class, view, size px) -> bool (H,W): one row per class, one column per view,
    every size of a class and view side by side, largest first."""

    KIND: ClassVar[str] = "mask_sheet"
    title: str
    masks: Mapping[tuple[str, str, int], np.ndarray]


@dataclass(frozen=True)
class Matrix:
    """Numbers by row and column label, each cell shaded red by its value: none at the good end of
    `shade_range` (lo, hi), full at the bad end (`higher_is_worse` says which end is bad). `values`
    [row][col] may hold None (shown as "–", unshaded). The diagonal is outlined; with
    `shade_diagonal` False its cells are not shaded (e.g. the correct answers of a confusion matrix).
    `folded`: shown collapsed under its title."""

    KIND: ClassVar[str] = "matrix"
    title: str
    row_labels: tuple[str, ...]
    col_labels: tuple[str, ...]
    values: tuple[tuple[float | None, ...], ...]
    row_axis: str                   # what the rows are, e.g. "true class"
    col_axis: str                   # what the columns are, e.g. "identified as"
    shade_range: tuple[float, float]
    higher_is_worse: bool
    integer: bool = False           # cells written as whole numbers
    shade_diagonal: bool = True
    note: str = ""
    folded: bool = False


@dataclass(frozen=True)
class PlotSeries:
    """y against x (numbers or categories; None is a gap). `threshold`: a value of y drawn as a
    horizontal line (e.g. the pass point of the threshold the finding was graded with). `spans`:
    labelled ranges of numeric x, drawn as dividers with their labels."""

    KIND: ClassVar[str] = "plot"
    x: tuple
    y: tuple
    xlabel: str
    ylabel: str
    threshold: float | None = None
    spans: tuple = ()               # (x0, x1, label): ranges of x the report marks, e.g. body bands by height


@dataclass(frozen=True)
class ImageGrid:
    """Small pictures in labelled rows and columns; `cells[row][col]` holds the pictures of that cell
    side by side (none: "–"), their captions serving as alt text. "\\n" breaks a column label.
    `max_px`: each picture fitted to this many pixels (small ones enlarged by whole factors, pixelated);
    None shows them at their true size. `folded`: shown collapsed under its title."""

    KIND: ClassVar[str] = "image_grid"
    title: str
    row_labels: tuple[str, ...]
    col_labels: tuple[str, ...]
    cells: tuple[tuple[tuple[Picture, ...], ...], ...]
    max_px: int | None = None
    note: str = ""
    folded: bool = False

    @classmethod
    def by_class(cls, images: Mapping[tuple[str, str, str], np.ndarray], title: str, caption=None,
                 max_px: int | None = None, note: str = "", folded: bool = False) -> "ImageGrid":
        """(class, team, view) -> picture as one row per class and one column per (team, view), in
        first-seen order; caption(class, team, view) is each picture's alt text ("class team view"
        without it)."""
        caption = caption or (lambda c, t, v: f"{c} {t} {v}")
        classes = list(dict.fromkeys(k[0] for k in images))
        cols = list(dict.fromkeys((k[1], k[2]) for k in images))
        cells = tuple(tuple(() if (c, t, v) not in images else (Picture(images[(c, t, v)], caption(c, t, v)),)
                            for t, v in cols) for c in classes)
        return cls(title, tuple(classes), tuple(f"{t}\n{v}" for t, v in cols), cells, max_px=max_px,
                   note=note, folded=folded)


@dataclass(frozen=True)
class Table:
    """Text in columns and rows, e.g. one row per body band."""

    KIND: ClassVar[str] = "table"
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True, eq=False)
class Overlay:
    """Regions drawn over a picture: `image` uint8 (H,W,3|4); `regions` (label, bool (H,W) mask, text)
    each tinted in its own colour with "label text" written on it (e.g. a body band and its mean J');
    the region named `outline` is also outlined (e.g. the chest)."""

    KIND: ClassVar[str] = "overlay"
    image: np.ndarray
    regions: tuple
    caption: str
    outline: str | None = None


KINDS = {k.KIND: k for k in (Picture, PictureRow, MaskSheet, Matrix, PlotSeries, ImageGrid, Table, Overlay)}
