"""Shared, expensive fixtures: each paper scenario's default comparison, run once per session."""

import pytest

from tdetsm_cli import load_scenario
from tdetsm_cli.loop.engines import run_controllers

PAPER_SCENARIOS = ("sim-one", "sim-two", "scara-circle", "scara-chaotic", "puma")


@pytest.fixture(scope="session")
def default_runs():
    """{scenario: {controller: SimulationResult}} with every scenario's own defaults."""
    cache = {}

    class Runs(dict):
        def __missing__(self, name):
            self[name] = run_controllers(load_scenario(name))
            return self[name]

    return Runs(cache)
