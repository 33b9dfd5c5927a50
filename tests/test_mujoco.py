"""The shipped URDFs in MuJoCo, unchanged: same joints, same masses, same principal moments.

MuJoCo is not a dependency of tdetsm: where it is not installed (CI) this file is skipped.
MuJoCo's URDF importer is a second, independent reader of the files, and its compiler
refuses what no rigid body can be (A + B < C) and moving bodies without mass or inertia.

Bodies are matched by joint name, on both sides: MuJoCo fuses a link on a fixed joint into
its parent (``fusestatic`` defaults to true for URDF), Pinocchio merges it into the inertia
of its parent's joint, so the body moved by joint ``j`` is the same lump in both models.
"""

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip(
    "mujoco", reason="MuJoCo is not installed (it is no dependency of tdetsm; pip install mujoco)"
)

from tdetsm_cli.model.robots import load_robot  # noqa: E402
from tdetsm_cli.scenario.paths import data_dir  # noqa: E402

URDFS = sorted(data_dir("urdf").glob("*.urdf"))

# Files MuJoCo refuses today, with the start of its message.  Strict: when a file is mended
# so that MuJoCo loads it, its test XPASSes, which fails, and its line here must go.
REFUSED = {
    "planar_2dof": (
        "mass and inertia of moving bodies must be larger than mjMINVAL",
        "point masses: both links have zero inertia, and MuJoCo wants every moving body's "
        "principal moments above mjMINVAL (1e-15)",
    ),
}

HINGE_SLIDE = {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)}


def _cases() -> list:
    return [
        pytest.param(
            path,
            id=path.stem,
            marks=[pytest.mark.xfail(strict=True, raises=ValueError, reason=REFUSED[path.stem][1])]
            if path.stem in REFUSED
            else [],
        )
        for path in URDFS
    ]


def _load(path: Path):
    """The file through MuJoCo's URDF importer, as it is (no compiler option added).  A
    refusal that is not the one expected in REFUSED is a failure, not the expected one."""
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        expected = REFUSED.get(path.stem, ("",))[0]
        if not expected or expected not in str(exc):
            raise AssertionError(f"{path.name}: MuJoCo refused it: {exc}") from None
        raise


def test_the_shipped_urdfs_are_found():
    assert {p.stem for p in URDFS} >= {"planar_2dof", "puma3", "scara", "single_arm"}


@pytest.mark.parametrize("path", _cases())
def test_shipped_urdf_loads_in_mujoco_with_pinocchios_dynamics(path, tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT in the cwd
    m = _load(path)
    out, err = capfd.readouterr()
    assert (out, err) == ("", ""), f"MuJoCo printed while loading {path.name}"
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()

    robot = load_robot(path)
    pm = robot.model

    # joints: the same count, every one a hinge or a slide, the same names
    assert m.njnt == robot.n
    assert set(m.jnt_type.tolist()) <= HINGE_SLIDE
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
    assert sorted(names) == sorted(robot.joint_names)

    # total mass: the same sum of the same decimal numbers, so round-off only (1e-9 relative)
    pin_mass = sum(pm.inertias[i].mass for i in range(pm.njoints))
    assert mujoco.mj_getTotalmass(m) == pytest.approx(pin_mass, rel=1e-9, abs=0.0)

    # each moving body: its mass, and its principal moments (MuJoCo's body_inertia, about the
    # centre of mass, in the body's principal frame) against the eigenvalues of Pinocchio's
    # inertia about the centre of mass.  Tolerance 1e-6 of the body's largest moment: both
    # sides hold float64 and diagonalize a 3x3 symmetric matrix, whose eigenvalues move by at
    # most the perturbation's norm (Weyl), so round-off is ~1e-16 of the largest moment; the
    # margin leaves room for MuJoCo's iterative eig3 and frame composition; a wrong inertia
    # entry or a parallel-axis shift applied or missed would be orders of magnitude outside.
    for j, name in enumerate(names):
        body = int(m.jnt_bodyid[j])
        inertia = pm.inertias[pm.getJointId(name)]
        assert m.body_mass[body] == pytest.approx(inertia.mass, rel=1e-9, abs=0.0), name
        mj_moments = np.sort(m.body_inertia[body])
        pin_moments = np.linalg.eigvalsh(inertia.inertia)  # ascending
        scale = max(pin_moments.max(), np.finfo(float).tiny)
        np.testing.assert_allclose(
            mj_moments, pin_moments, rtol=0.0, atol=1e-6 * scale, err_msg=f"{path.name}: {name}"
        )


ONE_LINK = """<?xml version="1.0"?>
<robot name="one_link">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="{a}" ixy="0" ixz="0" iyy="{b}" iyz="0" izz="{c}"/>
    </inertial>
  </link>
  <joint name="q1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="3"/>
  </joint>
</robot>
"""


def test_mujoco_refuses_a_link_that_breaks_the_triangle_inequality(tmp_path, monkeypatch):
    """The check above means something: MuJoCo loads a physical link and refuses the same
    file with A + B < C (0.01 + 0.02 < 0.05)."""
    monkeypatch.chdir(tmp_path)
    good = tmp_path / "good.urdf"
    good.write_text(ONE_LINK.format(a=0.03, b=0.04, c=0.05))
    assert mujoco.MjModel.from_xml_path(str(good)).njnt == 1
    bad = tmp_path / "bad.urdf"
    bad.write_text(ONE_LINK.format(a=0.01, b=0.02, c=0.05))
    with pytest.raises(ValueError, match=r"inertia must satisfy A \+ B >= C"):
        mujoco.MjModel.from_xml_path(str(bad))
