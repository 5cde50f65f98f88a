"""Studies: one per command; each runs the numerics, returns one result and writes it."""
