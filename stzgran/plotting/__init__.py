"""Plotting: draws the arrays and the text (:class:`~stzgran.plotting.figures.FigureText`)
a study hands to it; it computes nothing.
"""
