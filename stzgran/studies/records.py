"""Records of a checked statement, and the summary generated from them.

A :class:`Statement` holds what a source claims (in its own words), what stzgran computed
to test it, and a list of :class:`Check` objects, each one number against one criterion.
Its verdict (a :class:`stzgran.status.Check` word) is *derived* from the checks (all pass
→ "agrees"), never set by hand, and the summary (:func:`render_summary`) is generated
from the records alone. Its figure is a :class:`FigureSpec`: which plot, the arrays it
draws and its words; the study's writer hands those to the plotting room.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from stzgran import status
from stzgran.plotting.figures import FigureText


@dataclass(frozen=True)
class Check:
    """One measured number against one criterion.

    Attributes
    ----------
    name : str
        What is measured, e.g. "exponent of ε̇ in σ".
    value : float
        The measured number (NaN fails every criterion).
    criterion : str
        The criterion in words with its numbers, e.g. "|value − 0.5| ≤ 1e-06".
    passed : bool
        Whether ``value`` meets the criterion (computed by the constructors below).
    """

    name: str
    value: float
    criterion: str
    passed: bool

    def to_dict(self) -> dict:
        return {"name": self.name, "value": self.value, "criterion": self.criterion,
                "passed": self.passed}


def _finite(value) -> bool:
    return value is not None and math.isfinite(float(value))


def within(name: str, value: float, target: float, tol: float) -> Check:
    """|value − target| ≤ tol."""
    value = float(value)
    ok = _finite(value) and abs(value - target) <= tol
    return Check(name, value, f"|value − {target:g}| ≤ {tol:g}", bool(ok))


def at_most(name: str, value: float, bound: float) -> Check:
    """value ≤ bound."""
    value = float(value)
    return Check(name, value, f"value ≤ {bound:g}", bool(_finite(value) and value <= bound))


def at_least(name: str, value: float, bound: float) -> Check:
    """value ≥ bound."""
    value = float(value)
    return Check(name, value, f"value ≥ {bound:g}", bool(_finite(value) and value >= bound))


@dataclass(frozen=True)
class FigureSpec:
    """What a statement's PNG draws, handed as it is to the plotting room.

    Attributes
    ----------
    plot : str
        Which figure: a key of :data:`stzgran.plotting.paper.PLOTS`.
    text : FigureText
        File name, title and caption, generated from the statement's numbers and verdict.
    columns : dict of str → array_like, shape (n,) each
        The table the figure draws (the statement's CSV columns).
    arrays : dict of str → array_like or number or str
        Further arrays and numbers the plot function takes by keyword.
    """

    plot: str
    text: FigureText
    columns: dict
    arrays: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Statement:
    """A claim, the computation that tests it, and the verdict the numbers give.

    Attributes
    ----------
    key : str
        File stem of the statement's outputs (``<key>.csv/.png/.json``).
    title : str
        Short title.
    claim : str
        The claim as its source states it (quoted).
    source : str
        Where it is stated (paper section, figure, or another paper).
    computed : str
        What stzgran computes to test it, and how (one paragraph).
    method : str
        Short method label for the sidecar.
    checks : list of Check
        The criteria the verdict is derived from.
    values : dict
        Headline numbers (name → float) for the summary and the sidecar.
    table : dict of str → array, optional
        Columns of the statement's CSV (equal lengths).
    settings : dict
        Method settings for the sidecar.
    notes : list of str
        Caveats and context, shown under the verdict.
    needs : str, optional
        Set when the statement could not be computed: the missing component. Such a
        statement has no numbers and no files.
    wall_time_s : float, optional
        Time spent computing it.
    figure : FigureSpec, optional
        The statement's PNG: which plot, the arrays it draws, and its title and caption
        generated from the numbers and the verdict (:meth:`with_figure`); the sidecar
        records the words.
    """

    key: str
    title: str
    claim: str
    source: str
    computed: str = ""
    method: str = ""
    checks: list = field(default_factory=list)
    values: dict = field(default_factory=dict)
    table: dict | None = None
    settings: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    needs: str | None = None
    wall_time_s: float | None = None
    figure: FigureSpec | None = None

    def with_figure(self, plot: str, title: str, caption: str,
                    arrays: dict | None = None) -> "Statement":
        """The statement with its figure (``<key>.png``): it draws the table.

        Parameters
        ----------
        plot : str
            Which figure (a key of :data:`stzgran.plotting.paper.PLOTS`).
        title, caption : str
            Its words. The title should end with :meth:`verdict_phrase` so that a
            flipped verdict flips the title.
        arrays : dict, optional
            Further arrays and numbers the plot takes by keyword.
        """
        text = FigureText(f"{self.key}.png", title, caption)
        return replace(self, figure=FigureSpec(plot, text, self.table, dict(arrays or {})))

    def verdict_phrase(self) -> str:
        """"agrees (3 of 3 checks)", from the checks."""
        return (f"{self.verdict} ({sum(c.passed for c in self.checks)} of "
                f"{len(self.checks)} checks pass)")

    @property
    def is_computed(self) -> bool:
        return self.needs is None

    @property
    def verdict(self) -> status.Check:
        """"agrees" iff every check passes; "not computed" when a component is missing."""
        if not self.is_computed:
            return status.Check.NOT_COMPUTED
        if not self.checks:
            raise ValueError(f"statement {self.key!r} was computed but has no checks")
        return (status.Check.AGREES if all(c.passed for c in self.checks)
                else status.Check.DISAGREES)

    @property
    def files(self) -> list[str]:
        if not self.is_computed:
            return []
        names = [f"{self.key}.csv"]
        if self.figure is not None:
            names.append(f"{self.key}.png")
        names.append(f"{self.key}.json")
        return names

    def to_dict(self) -> dict:
        """Everything but the table and the figure, for the sidecar."""
        return {
            "key": self.key, "title": self.title, "claim": self.claim,
            "source": self.source, "computed": self.computed, "method": self.method,
            "verdict": self.verdict, "checks": [c.to_dict() for c in self.checks],
            "values": dict(self.values), "notes": list(self.notes), "needs": self.needs,
            "files": self.files, "wall_time_s": self.wall_time_s,
        }


def format_number(value) -> str:
    """Compact, precise formatting for the summary (6 significant digits)."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    value = float(value)
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "∞" if value > 0 else "−∞"
    if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e6):
        return f"{value:.3e}"
    return f"{value:.6g}"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_summary(statements, *, header_lines, parameter_line: str) -> str:
    """The summary.md text, generated from the statements only.

    Parameters
    ----------
    statements : sequence of Statement
    header_lines : sequence of str
        Provenance lines (command line, version, date, wall time).
    parameter_line : str
        The parameters and units used, one line.
    """
    lines = ["# stzgran paper: each statement against the numbers", ""]
    lines += list(header_lines)
    lines += ["", parameter_line, "",
              "Each verdict is derived from the checks listed under it: a statement "
              "*agrees* when every check passes. This file is generated by the command; "
              "do not edit it, rerun the command.", ""]
    lines += ["| # | statement | source | verdict | checks passed |", "|---|---|---|---|---|"]
    for i, st in enumerate(statements, 1):
        passed = (f"{sum(c.passed for c in st.checks)} of {len(st.checks)}"
                  if st.is_computed else "—")
        lines.append(f"| {i} | [{_cell(st.title)}](#{i}) | {_cell(st.source)} | "
                     f"**{st.verdict}** | {passed} |")
    for i, st in enumerate(statements, 1):
        lines += ["", f"<a id=\"{i}\"></a>", f"## {i}. {st.title}", "",
                  f"**Claim** ({st.source}): {st.claim}", ""]
        if not st.is_computed:
            lines += [f"**Not computed:** needs {st.needs}.", ""]
            continue
        lines += [f"**Computed:** {st.computed}", ""]
        if st.values:
            lines += ["| quantity | value |", "|---|---|"]
            lines += [f"| {_cell(k)} | {format_number(v)} |" for k, v in st.values.items()]
            lines.append("")
        lines += ["| check | value | criterion | passes |", "|---|---|---|---|"]
        for c in st.checks:
            lines.append(f"| {_cell(c.name)} | {format_number(c.value)} | "
                         f"{_cell(c.criterion)} | {'yes' if c.passed else '**no**'} |")
        lines += ["", f"**Verdict: {st.verdict}** "
                      f"({sum(c.passed for c in st.checks)} of {len(st.checks)} checks pass).",
                  ""]
        for note in st.notes:
            lines.append(f"- {note}")
        if st.notes:
            lines.append("")
        lines.append("Files: " + ", ".join(f"`{n}`" for n in st.files)
                     + (f"; computed in {st.wall_time_s:.2f} s." if st.wall_time_s else "."))
    return "\n".join(lines) + "\n"
