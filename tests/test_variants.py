"""Variants are specs, not files (issue 24): ``Scenario.variant`` sets dotted keys on a loaded
scenario without reading its file, gives what ``load_scenario`` with those overrides gives,
takes over the parts the overrides leave alone, and is how the studies build their runs."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from tdetsm_cli import ScenarioError, load_scenario, simulate
from tdetsm_cli.scenario.paths import data_dir
from tdetsm_cli.studies import studies

_watched: dict[str, int] = {}  # resolved path -> opens seen (the hook stays for the session)


def _hook(event: str, args: tuple) -> None:
    if event == "open" and _watched and isinstance(args[0], (str, Path)):
        key = str(Path(args[0]).resolve())
        if key in _watched:
            _watched[key] += 1


sys.addaudithook(_hook)


def opens_of(path: Path, action) -> int:
    """How often ``action()`` opens ``path`` (the audit event every open raises)."""
    key = str(path.resolve())
    _watched[key] = 0
    try:
        action()
        return _watched[key]
    finally:
        _watched.clear()


SHORT = {"run.duration": 0.3}


def test_a_variant_is_the_loaded_scenario_to_the_bit_and_shares_the_untouched_parts():
    base = load_scenario("puma", SHORT)
    over = {"control.gamma": 0.4, "control.beta": [5.0, 6.0, 7.0], "run.seed": 9}
    loaded, variant = load_scenario("puma", {**SHORT, **over}), base.variant(over)
    assert repr(variant.gains) == repr(loaded.gains) and variant.seed == 9
    a, b = simulate(loaded, "tsm"), simulate(variant, "tsm")
    for name in ("q", "tau", "y"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # the arm, the trajectory and the plant step are the base's objects, not rebuilt
    assert variant.robot is base.robot and variant.trajectory is base.trajectory
    assert variant.plant_step == base.plant_step
    # a table the overrides change is read again: a new arm for a payload
    heavier = base.variant({"robot.payload": 1.0})
    assert heavier.robot is not base.robot and heavier.payload == 1.0


def test_a_variant_is_validated_and_names_the_origin_of_its_key():
    base = load_scenario("sim-two", SHORT)
    with pytest.raises(ScenarioError, match=r"control\.gamma \(from --gamma 2\)"):
        base.variant({"control.gamma": 2.0}, {"control.gamma": "--gamma 2"})
    with pytest.raises(ScenarioError, match=r"friction\.coulomb"):
        base.variant({"friction.coulomb": [-1.0, 1.0]})


def test_a_sweep_and_a_calibration_read_the_scenario_file_once():
    """A 10-value gamma sweep and a calibration (its fit and the comparison after it) open
    the scenario's file once each: every run is a variant of the one load."""
    sim_two = data_dir("scenarios") / "sim-two.toml"
    values = [round(0.1 * i, 12) for i in range(10)]
    assert opens_of(sim_two, lambda: studies.sweep("sim-two", "gamma", values, SHORT)) == 1
    puma = data_dir("scenarios") / "puma.toml"
    assert opens_of(puma, lambda: studies.calibrate("puma", SHORT, max_evals=2)) == 1
