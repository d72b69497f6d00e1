"""The blocks of the HTML report: a figure embedded in the page, and a titled section.

:class:`ReportSection` is what a slot of :mod:`.html_report` returns (the frontiers of
:mod:`.frontier` and :mod:`.run_frontier` are slots); :class:`ReportFigure` is one embedded
PNG.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

__all__ = ["ReportFigure", "ReportSection", "png_bytes"]


@dataclass(frozen=True)
class ReportFigure:
    """A figure embedded in the page.

    Attributes
    ----------
    title : str
        Shown above the image and as its alternative text.
    data_uri : str
        ``data:image/png;base64,...``.
    caption : str
        Optional sentence below the image.
    """

    title: str
    data_uri: str
    caption: str = ""

    @classmethod
    def from_png(cls, path: str | Path, title: str, caption: str = "") -> ReportFigure:
        """Embed a PNG file."""
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        return cls(title, f"data:image/png;base64,{data}", caption)

    @classmethod
    def from_bytes(cls, png: bytes, title: str, caption: str = "") -> ReportFigure:
        """Embed PNG data (the bytes of a ``.png`` file)."""
        data = base64.b64encode(png).decode("ascii")
        return cls(title, f"data:image/png;base64,{data}", caption)

    @classmethod
    def from_matplotlib(cls, fig, title: str, caption: str = "", dpi: float = 80,
                        close: bool = True) -> ReportFigure:
        """Embed a matplotlib figure as PNG (closed afterwards unless ``close=False``)."""
        return cls.from_bytes(png_bytes(fig, dpi, close), title, caption)


def png_bytes(fig, dpi: float, close: bool = True) -> bytes:
    """Render a matplotlib figure to PNG bytes (and close it unless ``close=False``)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    if close:
        plt.close(fig)
    return buffer.getvalue()


@dataclass(frozen=True)
class ReportSection:
    """What a slot returns: a titled block of one scenario's part of the page.

    Attributes
    ----------
    title : str
        Heading of the block.
    text : sequence of str
        Paragraphs (plain text; escaped).
    figures : sequence of ReportFigure
    table : pandas.DataFrame, optional
        Shown as a sortable table (numbers with 4 significant digits, NaN as ``–``).
    """

    title: str
    text: Sequence[str] = ()
    figures: Sequence[ReportFigure] = ()
    table: pd.DataFrame | None = None
