"""What each H_stop method does and with which settings, for a results sidecar.

Each branch imports its method's constants only when asked, so describing the closed form
loads no solver.
"""

from __future__ import annotations


def method_settings(method: str, *, rtol: float, N: int | None = None,
                    t_end: float | None = None) -> dict:
    """What a method does and with which settings, for a results sidecar.

    Parameters
    ----------
    method : str
        A method name of :mod:`stzgran.thresholds.registry` computed by the sweep.
    rtol : float
        Tolerance on each angle's estimated relative error (the root finder's bracket
        is shrunk to it first).
    N : int, optional
        Mesh intervals (linear, nonlinear, dynamic).
    t_end : float, optional
        Horizon of the dynamic method (model time units).

    Returns
    -------
    dict
        JSON-ready description: root finder, meshes, Richardson levels, predicate,
        error-estimate rule.
    """
    settings = {
        "rtol": rtol,
        "root_finder": "bracket by doubling H from ell (then from the previous angle's "
                       "H_stop), then ITP on log H until hi/lo - 1 <= rtol",
    }
    if method == "exact":
        settings.update(root_finder=None,
                        formula="H_stop = (2 ell/q) arctan(1/q), q = sqrt(A - 1), "
                                "A = gamma tan(theta) tanh(mu tan(theta)); rtol unused")
    elif method == "linear":
        settings.update(N=N, richardson_meshes=[N, 2 * N], error_estimate_mesh=N // 2,
                        mesh="uniform")
    elif method == "nonlinear":
        from stzgran.thresholds.nonlinear import (
            NOISE_SIGMAS, PROBE_HALF_WIDTH, PROBE_POINTS,
        )

        settings.update(N=N, richardson_meshes=[N, 2 * N], error_estimate_mesh=N // 2,
                        noise_probe={"points": PROBE_POINTS,
                                     "relative_half_width": PROBE_HALF_WIDTH,
                                     "sigmas": NOISE_SIGMAS}, mesh="composite",
                        predicate="b = (mean strain rate)^(2/3) of the steady nonlinear "
                                  "problem (stzgran.solvers.steady)",
                        bracket="searched from the linear threshold in steps of 1 %")
    elif method == "dynamic":
        from stzgran.thresholds.dynamic import DYNAMIC_MIN_RTOL
        from stzgran.solvers import dynamics

        settings.update(
            N=N, mesh="graded", t_end=t_end, initial_state="uniform (mean-field flow)",
            predicate="verdict of stzgran.solvers.dynamics.classify_arrest on the time "
                      "integration to t_end (flowing / jammed / undecided)",
            root_finder="bracket grown by factors of 2 from ell (then from the previous "
                        "angle's estimate), then bisection of the gaps either side of the "
                        "undecided band until each is <= max(rtol, DYNAMIC_MIN_RTOL)",
            edge_rtol=max(rtol, DYNAMIC_MIN_RTOL),
            verdict_thresholds={"Q_JAM": dynamics.Q_JAM, "Q_LEVEL": dynamics.Q_LEVEL,
                                "Q_FLOW": dynamics.Q_FLOW, "RISE_MIN": dynamics.RISE_MIN,
                                "window_decades": dynamics.WINDOW_DECADES,
                                "min_window_start": dynamics.MIN_WINDOW_START},
            rel_error_estimate="half the relative width of [largest jammed H, smallest "
                               "flowing H]: the resolution of the horizon")
    return settings
