"""What every figure shares: the error type, an Agg figure without pyplot, saving."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

from interpnav.types import InterpnavError

__all__ = ["DPI", "VizError", "new_figure", "save_figure", "wrap_text"]

#: Resolution of every PNG, dots per inch.
DPI = 110


class VizError(InterpnavError):
    """A figure cannot be drawn from the data given (missing record, bad tree, no decision)."""


def new_figure(width_in: float, height_in: float) -> Any:
    """A matplotlib Figure on the Agg canvas (no pyplot, so no global figure state).

    Parameters
    ----------
    width_in, height_in : float
        Size, inches.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width_in, height_in), dpi=DPI)
    FigureCanvasAgg(figure)
    return figure


def save_figure(figure: Any, path: str | Path) -> Path:
    """Write ``figure`` as PNG to ``path`` (parent folders created); returns the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(target, dpi=DPI, bbox_inches="tight", pad_inches=0.12)
    return target


def wrap_text(text: str, width_chars: int) -> str:
    """Wrap every line of ``text`` to ``width_chars``, keeping its own line breaks."""
    lines: list[str] = []
    for line in text.splitlines():
        lines.extend(textwrap.wrap(line, width_chars, subsequent_indent="    ") or [""])
    return "\n".join(lines)
