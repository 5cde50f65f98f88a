"""What every figure shares: matplotlib behind Agg, and the words a figure carries.

matplotlib is imported only when a figure is drawn, always with the Agg backend
(commands never need a display, and ``stzgran --help`` must not pay for it). The words
of a figure (title, caption) are computed from the numbers it shows, passed to the
drawing as a :class:`FigureText`, drawn by :func:`draw_text` and recorded in the
command's sidecar by :func:`add_figures` as ``"figures": [{"file", "title", "caption"}]``:
the strings drawn, up to the line breaks that fit them to the figure's width.
"""

from __future__ import annotations

import textwrap
from dataclasses import asdict, dataclass

#: Font sizes (points) of titles, captions and legends, and the most legend entries a
#: panel shows; more curves than this get a colour bar instead (docs/figures.md).
TITLE_SIZE, CAPTION_SIZE, LEGEND_SIZE = 10, 8, 7
MAX_LEGEND_ENTRIES = 8
#: Width of one character in units of the font size (a DejaVu Sans average): how many
#: characters of a title or caption fit across the figure.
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
        return asdict(self)


def _wrap(fig, text: str, size: float) -> str:
    """``text`` broken at spaces (never inside "1e-08") into lines that fit across ``fig``."""
    width = max(20, int(fig.get_figwidth() * 72.0 / (CHAR_WIDTH_EM * size)))
    return "\n".join(textwrap.wrap(text, width, break_on_hyphens=False,
                                   break_long_words=False))


def draw_text(fig, text: FigureText, *, title_size: float = TITLE_SIZE,
              caption_size: float = CAPTION_SIZE) -> None:
    """Draw ``text.title`` above the figure and ``text.caption`` under it.

    Call before ``tight_layout`` (which makes room for the title). The caption is placed
    below the figure and kept by saving with ``bbox_inches="tight"``.
    """
    fig.suptitle(_wrap(fig, text.title, title_size), fontsize=title_size)
    if text.caption:
        fig.text(0.5, -0.01, _wrap(fig, text.caption, caption_size), ha="center",
                 va="top", fontsize=caption_size)


def drawn_strings(fig) -> list[str]:
    """Every figure-level string drawn on ``fig`` (title, caption), line breaks undone:
    what a reader sees, for tests to compare with what the sidecar records."""
    texts = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:  # matplotlib keeps the suptitle apart from fig.texts
        texts.append(fig._suptitle.get_text())
    return sorted({" ".join(t.split("\n")) for t in texts if t})


def add_figures(doc: dict, *texts: FigureText) -> dict:
    """A copy of the sidecar ``doc`` with its ``"figures"`` list set (``doc`` unchanged)."""
    return {**doc, "figures": [t.to_dict() for t in texts]}


def plain_log_ticks(axis, values) -> None:
    """Major ticks at ``values`` written plainly (``f"{v:g}"``), no minor labels: on
    short log axes matplotlib's default labels (1.8×10⁰, …) overlap or say nothing."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    axis.set_major_locator(FixedLocator(list(values)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def spaced(values, factor: float = 1.3) -> list:
    """The sorted unique positive ``values``, keeping only those ≥ ``factor`` × the
    previous kept one: tick positions on a log axis whose labels do not collide."""
    kept = []
    for v in sorted({float(v) for v in values if float(v) > 0}):
        if not kept or v >= factor * kept[-1]:
            kept.append(v)
    return kept
