"""Scenario specs (validated YAML), distributions, sampling into layouts."""
