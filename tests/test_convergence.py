"""The default integration is converged: every RMS figure of every paper scenario is within 1 %
of a run with a ten times finer plant step.  The references are stored in
tests/data/convergence.json, made by the command it records
(python benchmarks/convergence.py --write tests/data/convergence.json)."""

import json
from pathlib import Path

import numpy as np
import pytest

from tdetsm_cli import load_scenario
from tdetsm_cli.scenarios import UNITS

DATA = json.loads((Path(__file__).parent / "data" / "convergence.json").read_text())


@pytest.mark.parametrize("name", sorted(DATA["scenarios"]))
def test_default_run_is_within_1_percent_of_10x_finer(default_runs, name):
    ref = DATA["scenarios"][name]
    sc = load_scenario(name)
    # the stored reference is for this scenario's plant as it now stands
    assert sc.integrator == ref["integrator"] and sc.plant_step == pytest.approx(ref["step"], rel=1e-12)
    assert ref["reference_step"] == pytest.approx(sc.plant_step / 10.0, rel=1e-12)
    for controller, row in ref["controllers"].items():
        ours = default_runs[name][controller].rms() * UNITS[sc.unit]
        np.testing.assert_allclose(ours, row["reference_rms"], rtol=0.01, atol=0,
                                   err_msg=f"{name} {controller}")
