"""matplotlib, imported only when a figure is drawn and always with the Agg backend.

Commands never need a display, and importing pyplot at module level would make
``stzgran --help`` pay for matplotlib.
"""


def agg_pyplot():
    """Return ``matplotlib.pyplot`` with the non-interactive Agg backend selected."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
