"""Figure words are computed from the results, drawn as recorded, and the figures follow
docs/figures.md (distinct series, bounded legends, guides only where the verdict holds)."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from stzgran.cli import main
from conftest import drawn_strings
from stzgran.plotting.figures import FigureText, agg_pyplot, draw_text, plain_log_ticks, spaced
from stzgran.parameters import STZParameters
from stzgran.status import Verdict

PAPER = STZParameters()


def _figures(out, name):
    return json.loads((out / name).read_text())["figures"]


def test_drawn_text_is_the_recorded_text_even_when_broken_into_lines():
    plt = agg_pyplot()
    fig = plt.figure(figsize=(3.0, 2.0))
    text = FigureText("x.png", "a title with 1e-08 and Φ − 1° " * 4,
                      "a caption " * 30 + "rtol 1e-10.")
    draw_text(fig, text)
    # The drawing breaks the words into lines (a 3-inch figure) but never inside a
    # word such as 1e-08: joining the lines gives back the strings exactly.
    assert any("\n" in t.get_text() for t in fig.texts)
    assert drawn_strings(fig) == sorted([text.title.strip(), text.caption])
    plt.close(fig)


def test_spaced_ticks_never_closer_than_the_factor():
    ticks = spaced([1.0, 1.1, 1.25, 1.5, 3.0, 3.2, 8.0])
    assert ticks == [1.0, 1.5, 3.0, 8.0]
    plt = agg_pyplot()
    fig, ax = plt.subplots()
    ax.set_xscale("log")
    plain_log_ticks(ax.xaxis, ticks)
    assert [t.get_text() for t in ax.xaxis.get_majorticklabels()] == ["1", "1.5", "3", "8"]
    plt.close(fig)


# ------------------------------------------------------------------------------ hstop

def test_hstop_sidecar_records_the_figure_words_of_this_sweep(tmp_path):
    runner = CliRunner()
    a, b = tmp_path / "a", tmp_path / "b"
    assert runner.invoke(main, ["hstop", "--theta", "24", "--theta", "25", "--quiet",
                                "--out", str(a)]).exit_code == 0
    assert runner.invoke(main, ["hstop", "--theta", "24", "--theta", "25", "--quiet",
                                "--ell", "1e8", "--out", str(b)]).exit_code == 0
    (fa,), (fb,) = _figures(a, "hstop.json"), _figures(b, "hstop.json")
    assert fa["file"] == "hstop.png" and "exact method" in fa["title"]
    assert "ℓ = 0.99" in fa["title"] and "ℓ = 1e+08" in fb["title"]
    assert "squares: hstop_forterre_pouliquen_2003.csv" in fa["caption"]
    # ℓ = 1e8 (the largest the CLI accepts): a table in bead diameters 8 decades from the
    # curve is left out, and the caption says so and why.
    assert "not drawn: its H_stop lies 8 decades from the curve" in fb["caption"]
    assert "not drawn" not in fa["caption"]


def test_hstop_figure_has_error_bars_and_plain_ticks_on_a_short_axis():
    from stzgran.plotting.hstop import hstop_figure_text, plot_hstop
    from stzgran.solvers.thresholds import HstopResult
    from stzgran.status import Status
    from stzgran.studies.hstop import HstopStudy

    rows = tuple(HstopResult(theta, h, Status.CONVERGED, "dynamic", h / 1.012, h * 1.012, 0.012,
                             8, 6, "") for theta, h in ((24.0, 1.733), (25.0, 1.500)))
    study = HstopStudy("dynamic", PAPER, 17.79, rows, None, 0.05, {}, 0.0, 0.0, Status.OK, "")
    text = hstop_figure_text(study)
    fig = plot_hstop(study, text)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.yaxis.get_majorticklabels()]
    assert labels and all("10^" not in x and "times" not in x for x in labels)
    bars = [c for c in ax.containers if c.has_yerr]
    assert len(bars) == 1
    # The bar of the first point spans ±1.2 % of it.
    seg = bars[0].lines[2][0].get_segments()[0]
    assert seg[1][1] - seg[0][1] == pytest.approx(1.733 * (0.012 + 0.012 / 1.012), rel=1e-9)
    assert "largest 0.012 relative" in text.caption
    agg_pyplot().close(fig)


# ---------------------------------------------------------------------------- profile

def test_profile_figure_is_bounded_and_names_jammed_layers(tmp_path):
    from stzgran.model import hstop_exact
    from stzgran.plotting.profile import profile_figure, profile_figure_text
    from stzgran.solvers.steady import steady_profile

    hstop = float(hstop_exact(24.0, PAPER))
    many = [steady_profile(24.0, H, PAPER, 100, model="local") for H in range(20, 60, 2)]
    text = profile_figure_text(many, 24.0, hstop, PAPER)
    fig = profile_figure(many, text)
    assert tuple(fig.get_size_inches()) == (13.0, 4.4)
    assert all(ax.get_legend() is None for ax in fig.axes)  # a colour bar instead
    assert any(ax.get_ylabel().startswith("layer height H") for ax in fig.axes)
    assert "colour: H (colour bar)" in text.caption and "(20 heights)" in text.title
    agg_pyplot().close(fig)

    out = tmp_path / "jam"
    result = CliRunner().invoke(main, ["profile", "--H", "0.5,1", "--quiet", "--out",
                                       str(out)])
    assert result.exit_code == 0, result.output
    (entry,) = _figures(out, "profile.json")
    assert "jammed (H ≤ H_stop" in entry["caption"] and "H = 0.5, 1" in entry["caption"]


def test_jammed_profile_frame_says_so():
    from stzgran.solvers.steady import steady_profile
    from stzgran.plotting.profile import profile_figure, profile_figure_text

    jammed = [steady_profile(24.0, 1.0, PAPER, 100)]
    assert jammed[0].status == Verdict.JAMMED
    fig = profile_figure(jammed, profile_figure_text(jammed, 24.0, 1.74, PAPER))
    inside = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert inside == ["jammed, no curve: H = 1"] * 3
    agg_pyplot().close(fig)


# ----------------------------------------------------------------------------- evolve

def _evolve_inputs(rate_sign=1.0):
    t = np.geomspace(1e-2, 1e4, 40)
    y = np.linspace(0, 1, 9)
    u = 0.1 * (1 + t) ** -2.5
    rate = rate_sign * np.outer(u, 1 - y)
    chi = np.outer(u / u[0], np.ones_like(y))
    q = np.gradient(np.log(u), np.log(t))
    return t, y, rate, chi, u, q


@pytest.mark.parametrize("verdict, guide", [(Verdict.JAMMED, "jamming branch: ∝ t^-3"),
                                            (Verdict.UNDECIDED, "marginal law: ∝ t^-1"),
                                            (Verdict.FLOWING, None)])
def test_evolve_guide_law_only_where_the_verdict_supports_it(verdict, guide):
    from stzgran.plotting.evolve import evolve_figure

    t, y, rate, chi, u, q = _evolve_inputs()
    fig = evolve_figure(t, y, rate, chi, u, q, window=(1e3, 1e4),
                        verdict=verdict,
                        text=FigureText("evolve.png", "t", "c"))
    labels = fig.axes[1].get_legend_handles_labels()[1]
    guides = [x for x in labels if "∝ t^" in x]
    assert guides == ([guide] if guide else [])
    # The guide does not set the axis: the limits come from the data.
    assert fig.axes[1].get_ylim() == pytest.approx((u.min() / 2, u.max() * 2))
    agg_pyplot().close(fig)


def test_evolve_backward_shear_gets_a_diverging_labelled_colour_scale():
    from stzgran.plotting.evolve import evolve_figure, has_backward_shear

    t, y, rate, chi, u, q = _evolve_inputs()
    back = rate.copy()
    back[10:20] *= -1.0  # the layer shears backwards for a while
    assert has_backward_shear(back) and not has_backward_shear(rate)
    fig = evolve_figure(t, y, back, chi, u, q, window=None,
                        verdict=Verdict.FLOWING,
                        text=FigureText("evolve.png", "t", "c"))
    mesh = fig.axes[0].collections[0]
    assert mesh.get_cmap().name == "RdBu_r" and mesh.norm.vmin < 0 < mesh.norm.vmax
    assert "blue: backward shear" in fig.axes[-1].get_ylabel()
    agg_pyplot().close(fig)


def test_evolve_sidecar_records_the_verdict_in_the_title(tmp_path):
    out = tmp_path / "e"
    result = CliRunner().invoke(main, ["evolve", "--out", str(out)])
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "evolve.json").read_text())
    (entry,) = doc["figures"]
    verdict = doc["results"]["verdict"]
    assert entry["title"].endswith(f": {verdict.upper()}")
    assert doc["results"]["reason"] in entry["caption"]
    assert ("u ∝ t^-3" in entry["caption"]) == (verdict == Verdict.JAMMED)


def test_shear_sidecar_has_an_empty_figures_list(tmp_path):
    out = tmp_path / "s"
    assert CliRunner().invoke(main, ["shear", "--theta", "24", "--out", str(out)]).exit_code == 0
    assert _figures(out, "shear.json") == []


def test_a_missed_tolerance_is_written_marked_and_said_in_the_caption(tmp_path):
    out = tmp_path / "miss"
    result = CliRunner().invoke(main, ["hstop", "--theta", "24", "--method", "linear",
                                       "--rtol", "1e-12", "--N", "20", "--no-data",
                                       "--quiet", "--out", str(out)])
    assert result.exit_code == 1, result.output
    doc = json.loads((out / "hstop.json").read_text())
    assert doc["status"] == "tolerance-not-met"
    assert "(tolerance-not-met)" in doc["figures"][0]["caption"]
    assert "Warning: θ = 24°: tolerance-not-met" in result.stderr


# ------------------------------------------------------------------------------ legends

def _covered_points(fig):
    """Points of every line drawn under a legend of the same axes (display coords, each
    segment sampled at 50 points)."""
    fig.canvas.draw()
    weights = np.linspace(0.0, 1.0, 50)[:, None]
    covered = []
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        box = legend.get_window_extent()
        for line in ax.get_lines():
            xy = line.get_transform().transform(line.get_xydata())
            points = [(1 - weights) * a + weights * b for a, b in zip(xy[:-1], xy[1:])]
            covered += [(line.get_label(), p) for p in np.vstack(points or [xy])
                        if box.contains(*p)]
    return covered


def test_velocity_scale_legends_cover_no_line():
    """Issue 22: the legend covered the 28° line (the steepest, at the top left)."""
    from stzgran.studies import paper as study

    st = study.statement_velocity_scale(PAPER, study.paper_settings(quick=True))
    fig = study.draw_statement(st)
    assert all(ax.get_legend() is not None for ax in fig.axes)
    assert _covered_points(fig) == []
    # The legend names every angle drawn, with its fitted slope.
    for ax in fig.axes:
        texts = [t.get_text() for t in ax.get_legend().get_texts()]
        assert len(texts) == len(set(st.table["theta_deg"])) and all("slope" in t for t in texts)
