"""The columns of every CSV stzgran writes, in order: the one place a schema is stated.

The studies build their rows with these names, the writers order the columns by them, and
the tests and docs check the files against them.
"""

#: hstop.csv: one row per angle.
HSTOP_COLUMNS = ("theta_deg", "hstop", "status", "method", "bracket_lo", "bracket_hi",
                 "rel_error_estimate", "evaluations", "iterations")

#: profile.csv: one row per mesh node and height.
PROFILE_COLUMNS = ("theta_deg", "H", "y", "y_over_H", "Delta", "T", "strain_rate", "omega",
                   "u", "model", "status")

#: bench's work_precision.csv: one row per (method, variant, case).
WORK_PRECISION_COLUMNS = ("study", "method", "variant", "label", "baseline", "theta_deg", "H",
                          "N", "rtol", "options", "value", "reference", "rel_error",
                          "rel_error_estimate", "time_s", "cpu_s", "repeats", "evaluations",
                          "iterations", "status", "ok", "reference_kind", "message")

#: bench's stability.csv: one row per (point, method) of the stability map.
STABILITY_COLUMNS = ("set", "gamma", "mu", "ell", "coulomb_angle_deg", "theta_deg", "H",
                     "hstop_exact", "H_over_hstop", "method", "verdict", "exact_verdict",
                     "outcome", "status", "iterations", "value", "exact_value", "time_s",
                     "cpu_s", "naive_verdict", "naive_outcome", "message")
