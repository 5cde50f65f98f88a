"""What every figure shares: matplotlib behind Agg, and the words a figure carries.

matplotlib is imported only when a figure is drawn and always with the Agg backend:
commands never need a display, and importing pyplot at module level would make
``stzgran --help`` pay for matplotlib.

The words of a figure (its title and caption) are computed by the study that made the
numbers, passed to the plotting function as a :class:`FigureText`, drawn by
:func:`draw_text` and recorded in the command's sidecar by :func:`figures_entry` as
``"figures": [{"file", "title", "caption"}]``: the exact strings drawn (line breaks
inserted by the drawing to fit the width are the only difference). The style every
figure follows is written down in docs/figures.md.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

#: Font sizes (points) of titles, captions and legends, and the most legend entries a
#: panel shows; more curves than this get a colour bar instead (docs/figures.md).
TITLE_SIZE = 10
CAPTION_SIZE = 8
LEGEND_SIZE = 7
MAX_LEGEND_ENTRIES = 8
#: Width of one character, in units of the font size (a DejaVu Sans average), used to
#: break captions and titles into lines that fit the figure's width.
CHAR_WIDTH_EM = 0.55


def agg_pyplot():
    """Return ``matplotlib.pyplot`` with the non-interactive Agg backend selected."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@dataclass(frozen=True)
class FigureText:
    """The words one figure carries, computed from the results it shows.

    Attributes
    ----------
    file : str
        File name the figure is written to (``"<name>.png"``).
    title : str
        Drawn above the panels.
    caption : str
        Drawn under the panels: what is shown and what the numbers say.
    """

    file: str
    title: str
    caption: str = ""

    def to_dict(self) -> dict:
        return {"file": self.file, "title": self.title, "caption": self.caption}


def line_width_chars(fig, size: float) -> int:
    """How many characters of a ``size``-point font fit across the figure."""
    width_pt = fig.get_figwidth() * 72.0
    return max(20, int(width_pt / (CHAR_WIDTH_EM * size)))


def wrap_for(fig, text: str, size: float) -> str:
    """``text`` broken at spaces into lines that fit across ``fig`` at ``size`` points."""
    # Break at spaces only: "1e-08" must not become "1e-" / "08".
    lines = textwrap.wrap(text, line_width_chars(fig, size), break_on_hyphens=False,
                          break_long_words=False)
    return "\n".join(lines)


def draw_text(fig, text: FigureText, *, title_size: float = TITLE_SIZE,
              caption_size: float = CAPTION_SIZE) -> None:
    """Draw ``text.title`` above the figure and ``text.caption`` under it.

    Call before ``tight_layout`` (which makes room for the title). The caption is placed
    below the figure and kept by saving with ``bbox_inches="tight"``.
    """
    fig.suptitle(wrap_for(fig, text.title, title_size), fontsize=title_size)
    if text.caption:
        fig.text(0.5, -0.01, wrap_for(fig, text.caption, caption_size), ha="center",
                 va="top", fontsize=caption_size)


def drawn_strings(fig) -> list[str]:
    """Every figure-level string drawn on ``fig`` (title, caption), line breaks undone.

    For tests: what a reader sees, to compare with what the sidecar records.
    """
    texts = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:  # matplotlib keeps the suptitle apart from fig.texts
        texts.append(fig._suptitle.get_text())
    return sorted({" ".join(t.split("\n")) for t in texts if t})


def figures_entry(*texts: FigureText) -> list[dict]:
    """The sidecar's top-level ``"figures"`` list."""
    return [t.to_dict() for t in texts]


def add_figures(doc: dict, *texts: FigureText) -> dict:
    """A copy of the sidecar ``doc`` with its ``"figures"`` list set (``doc`` is left as
    it was)."""
    return {**doc, "figures": figures_entry(*texts)}


def plain_log_ticks(axis, values) -> None:
    """Major ticks at ``values`` written plainly (``f"{v:g}"``), no minor labels: on
    short log axes matplotlib's default labels (1.8×10⁰, …) overlap or say nothing."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    axis.set_major_locator(FixedLocator(list(values)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def spaced(values, factor: float = 1.3) -> list:
    """The sorted unique ``values`` keeping only those ≥ ``factor`` × the previous kept
    one: tick positions on a log axis whose labels do not collide."""
    import numpy as np

    kept = []
    for v in np.unique(np.asarray(values, dtype=float)):
        if v > 0 and (not kept or v >= factor * kept[-1]):
            kept.append(float(v))
    return kept
