"""Plotting: draws the arrays and the words a study hands to it; it computes nothing."""
