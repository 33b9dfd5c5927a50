"""Scenarios: reading and validating a TOML file into a Scenario (and its variants), the shipped
catalog, the user-facing parameters, and where the data files are.

Here: catalog, params, paths, scenarios.
"""
