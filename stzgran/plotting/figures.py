"""What every figure shares: matplotlib behind Agg and its words, a :class:`FigureText`."""

import textwrap
from dataclasses import asdict, dataclass

#: Font sizes (points); the most legend entries before a colour bar.
TITLE_SIZE, CAPTION_SIZE, LEGEND_SIZE = 10, 8, 7
MAX_LEGEND_ENTRIES = 8


def agg_pyplot():
    """``matplotlib.pyplot`` with the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@dataclass(frozen=True)
class FigureText:
    """The words one figure carries: its ``file`` name, ``title`` and ``caption``."""

    file: str
    title: str
    caption: str = ""


def _wrap(fig, text: str, size: float) -> str:
    # 0.55: DejaVu Sans' average character width in units of the font size
    width = max(20, int(fig.get_figwidth() * 72.0 / (0.55 * size)))
    return "\n".join(textwrap.wrap(text, width, break_on_hyphens=False,
                                   break_long_words=False))


def draw_text(fig, text: FigureText) -> None:
    """Draw ``text.title`` above the figure and ``text.caption`` under it."""
    fig.suptitle(_wrap(fig, text.title, TITLE_SIZE), fontsize=TITLE_SIZE)
    if text.caption:
        fig.text(0.5, -0.01, _wrap(fig, text.caption, CAPTION_SIZE), ha="center", va="top",
                 fontsize=CAPTION_SIZE)


def add_figures(doc: dict, *texts: FigureText) -> dict:
    """A copy of the sidecar ``doc`` with its ``"figures"`` list set."""
    return {**doc, "figures": [asdict(t) for t in texts]}


def plain_log_ticks(axis, values) -> None:
    """Major ticks at ``values`` written plainly, no minor labels (short log axes)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    axis.set_major_locator(FixedLocator(list(values)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def spaced(values, factor: float = 1.3) -> list:
    """The sorted positive ``values``, each ≥ ``factor`` × the previous one kept."""
    kept = []
    for v in sorted({float(v) for v in values if float(v) > 0}):
        kept += [v] if not kept or v >= factor * kept[-1] else []
    return kept
