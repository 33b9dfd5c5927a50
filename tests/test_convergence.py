"""The default integration is converged: the ensemble mean of every RMS figure of every paper
scenario is within 1 % of the same ensemble's mean at a ten times finer plant step.  The
references are stored in tests/data/convergence.json, made by the command it records
(python benchmarks/convergence.py --write tests/data/convergence.json); the default-step
means are computed here.  Why an ensemble: see benchmarks/convergence.py (single runs of a
quantized TSM loop scatter by round-off at any step).  A controller may be left out of a
scenario with its measured reason (benchmarks/convergence.py's EXCLUDED): scara-flex's tsm,
whose single runs scatter by 12 %."""

import json
from pathlib import Path

import numpy as np
import pytest

from tdetsm_cli import load_scenario
from tdetsm_cli.studies.studies import ENSEMBLE, ensemble_rms

DATA = json.loads((Path(__file__).parent / "data" / "convergence.json").read_text())


@pytest.mark.parametrize("name", sorted(DATA["scenarios"]))
def test_default_step_is_within_1_percent_of_10x_finer(name):
    ref = DATA["scenarios"][name]
    sc = load_scenario(name)
    # the stored reference is for this scenario's plant as it now stands
    assert DATA["ensemble"] == ENSEMBLE
    assert sc.integrator == ref["integrator"] and sc.plant_step == pytest.approx(
        ref["step"], rel=1e-12
    )
    assert ref["reference_step"] == pytest.approx(sc.plant_step / 10.0, rel=1e-12)
    # every controller of the comparison is checked, or left out with its measured reason
    assert set(ref["controllers"]) | set(ref.get("excluded", {})) == set(sc.controllers)
    for controller, row in ref["controllers"].items():
        mean = ensemble_rms(name, controller).mean(axis=0)
        np.testing.assert_allclose(
            mean, row["reference_mean"], rtol=0.01, atol=0, err_msg=f"{name} {controller}"
        )
