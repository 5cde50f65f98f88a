"""Input and output: configuration files, reference data, CSV/JSON/PNG results."""
