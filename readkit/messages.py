"""Error text for people: an exception as one line, paths shown relative to the input file."""
from __future__ import annotations

from pathlib import Path


def one_line(exc: BaseException) -> str:
    """The exception as one line of text (its message, whitespace collapsed; the type if empty)."""
    text = str(exc) or type(exc).__name__
    if isinstance(exc, OSError) and getattr(exc, "filename", None):
        text = f"{exc.filename}: {exc.strerror or text}"
    return " ".join(text.split())


def relative_text(text: str, base: Path) -> str:
    """`text` with the roster folder prefix (absolute or as given) removed from the paths in it,
    so that paths in the report read relative to the roster file."""
    prefixes = {str(base.resolve()), str(base)}
    for p in sorted(prefixes, key=len, reverse=True):
        if p not in ("", "."):
            text = text.replace(p.rstrip("/") + "/", "")
    return text
