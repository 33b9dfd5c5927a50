"""The paper's Lemma 2 condition, ||I - M(q)^-1 M_bar|| < 1, reported from the plant side."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario
from tdetsm_cli.model.condition import lemma2_norms, tde_condition


def _inertia(sc) -> float:
    """sim-one's one joint: its inertia about the axis, armature included (constant in q)."""
    model = sc.robot.model
    return float(pin.crba(model, model.createData(), np.zeros(1))[0, 0])


@pytest.mark.parametrize("scale", [0.5, 1.0, 1.5, 2.5])
def test_on_one_joint_it_is_one_minus_m_bar_over_the_inertia(scale):
    """1-DOF: M is the constant inertia I, so the norm is |1 - M_bar / I| at every instant
    (to round-off of the solve, 1e-12), below 1 exactly when 0 < M_bar < 2 I."""
    base = load_scenario("sim-one")
    inertia = _inertia(base)
    sc = load_scenario("sim-one", {"control.m_bar": scale * inertia})
    c = tde_condition(sc)
    assert c["max"] == pytest.approx(abs(1.0 - scale), abs=1e-12)
    assert c["share_below_1"] == (1.0 if scale < 2.0 else 0.0)


def test_the_norm_is_the_largest_singular_value_of_i_minus_m_inverse_m_bar():
    """sim-two (2 joints, M depends on q2): each instant's figure is numpy's SVD of the matrix
    written out, and it changes along the trajectory (the arm moves)."""
    sc = load_scenario("sim-two")
    rng = np.random.default_rng(15)
    q = rng.uniform(-1.0, 1.0, size=(20, 2))
    model = sc.robot.model
    data = model.createData()
    for qk, got in zip(q, lemma2_norms(sc, q), strict=True):
        M = pin.crba(model, data, qk)
        M = np.triu(M) + np.triu(M, 1).T
        A = np.eye(2) - np.linalg.inv(M) @ np.diag(sc.gains.m_bar)
        assert got == pytest.approx(np.linalg.svd(A, compute_uv=False)[0], rel=1e-12)
    c = tde_condition(sc)
    assert 1.0 < c["max"] < 1.1 and 0.4 < c["share_below_1"] < 0.7  # fails on part of it
    assert np.ptp(lemma2_norms(sc, q)) > 0.01  # and it changes with the pose


def test_run_and_compare_report_it(tmp_path):
    out = tdetsm("run", "puma", "--duration", "1", "--json", cwd=tmp_path)
    rep = json.loads(out.stdout)
    assert set(rep["tde_condition"]) == {"max", "share_below_1"}
    assert rep["tde_condition"] == tde_condition(load_scenario("puma", {"run.duration": 1.0}))
    text = tdetsm("compare", "sim-one", cwd=tmp_path).stdout
    assert "TDE condition (Lemma 2, from the plant's M): max ||I - M^-1 M_bar|| = 0.5" in text
