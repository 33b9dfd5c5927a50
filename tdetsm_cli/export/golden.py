"""Golden vectors: a run's controller inputs and torques, for replaying an exported law open
loop (``c/test_law.c`` reads them on a computer and, through semihosting, on an emulated
microcontroller).

The file, ``golden.bin``, little-endian throughout (x86-64 and Arm Cortex-M alike):

    8 bytes        b"TDGOLDEN"
    int32 n        joints
    int32 K        samples
    float64 [n]    tolerance in double, N m per joint
    float64 [n]    tolerance in float, N m per joint
    K records      each FIELDS in order, n float64 apiece

``tau_prev`` of the first record is the start-up torque tau0 (the law is reset with it, and
handed it at the first sample as the simulator does); after it, the torque applied (after
saturation) over the last period.  ``tau`` is the torque the law commanded in the run.
``np.fromfile`` reads it: ``read(path)`` does.

The tolerances (``tolerances``):

- double: 1e-12 of the joint's largest torque in the run.  On the computer that made the run
  the replay is equal to the bit (the same source, compiler flags and libm); elsewhere libm's
  ``pow`` may differ in its last bit, which moves a torque by ~1e-16 of its scale.
- float: the replay in float differs from the run in double by the rounding of float itself,
  and most by eq. (14)'s differences, where the measurement's rounding (eps |y| / 2 per
  sample) is divided by L^2: a bound of m_bar eps |y|max (4 / L^2 + 2 k_d / L + k_p) for
  (14), the velocity's difference and the error, doubled for the operations after them, plus
  eps of the torque's own scale; and where gamma < 1, beta m_bar |ds|^gamma for s's rounding
  ds (Hoelder: sig(s)^gamma moves by at most 2 |ds|^gamma, all of beta m_bar at gamma = 0 when
  s changes sign), with ds = eps times s's terms' scale.  eps = 2^-23, float's epsilon.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ..control.protocol import STEP_INPUTS

MAGIC = b"TDGOLDEN"
FIELDS = (*STEP_INPUTS, "tau")
FLOAT_EPS = float(np.finfo(np.float32).eps)
RELATIVE_DOUBLE = 1e-12  # of a joint's largest torque (module docstring)


def float_unbounded(fields: dict) -> str | None:
    """Why a law's replay in float has no bound against the run in double (None: it has).
    Levant's differentiator switches on the sign of its own error ([L3]): float's rounding
    flips it where double's does not, and the states then follow another path."""
    from ..plant.compiled import ESTIMATOR_KINDS

    if fields["estimator"] == ESTIMATOR_KINDS["levant"]:
        return (
            "the levant estimator switches on a sign, which float's rounding flips where "
            "double's does not: its replay in float has no bound against the run"
        )
    return None


def tolerances(fields: dict, y: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(double, float) per-joint tolerances in N m (module docstring) of a law of ``fields``
    (compiled.law_fields) over measurements ``y`` and torques ``tau`` (K, n)."""
    scale = np.max(np.abs(tau), axis=0)
    double = RELATIVE_DOUBLE * np.maximum(scale, np.finfo(float).tiny)
    L, m_bar = fields["L"], fields["m_bar"]
    k_p, k_d, beta, gamma = fields["k_p"], fields["k_d"], fields["beta"], fields["gamma"]
    y_max = np.max(np.abs(y), axis=0)
    eps = FLOAT_EPS
    differences = 2.0 * m_bar * eps * y_max * (4.0 / L**2 + 2.0 * k_d / L + k_p)
    ds = eps * y_max * (2.0 / L + k_d + k_p * y_max.clip(min=1.0))
    switching = np.where(gamma < 1.0, 2.0 * beta * m_bar * ds**gamma, 0.0)
    return double, differences + switching + 4.0 * eps * scale


def encode(records: dict, tol_double: np.ndarray, tol_float: np.ndarray) -> bytes:
    """The bytes of a golden file of ``records`` (name -> (K, n) float64, FIELDS)."""
    K, n = np.shape(records["y"])
    body = np.stack([np.asarray(records[f], dtype="<f8") for f in FIELDS], axis=1)  # (K, 6, n)
    head = MAGIC + struct.pack("<ii", n, K)
    return (
        head
        + np.asarray(tol_double, dtype="<f8").tobytes()
        + np.asarray(tol_float, dtype="<f8").tobytes()
        + body.tobytes()
    )


def read(path: str | Path) -> tuple[dict, np.ndarray, np.ndarray]:
    """(records name -> (K, n), tolerance in double (n,), in float (n,)) of a golden file."""
    data = Path(path).read_bytes()
    if data[:8] != MAGIC:
        raise ValueError(f"{path}: not a golden file (no {MAGIC!r} at its start)")
    n, K = struct.unpack("<ii", data[8:16])
    tol = np.frombuffer(data, dtype="<f8", count=2 * n, offset=16).reshape(2, n)
    body = np.frombuffer(data, dtype="<f8", count=K * 6 * n, offset=16 + 16 * n).reshape(K, 6, n)
    return {f: body[:, i, :] for i, f in enumerate(FIELDS)}, tol[0], tol[1]
