"""The figures: each kind is built with the expected axes, units and legends, and is written
as a valid, non-empty PNG or PDF."""

import numpy as np
import pytest
from test_batchrun import SMALL, write
from test_cli import tdetsm

from tdetsm_cli import load_scenario, plots, simulate
from tdetsm_cli.batchfile import Run
from tdetsm_cli.saved import save_run


def saved(tmp_path, name, controller, over, label):
    sc = load_scenario(name, over)
    res = simulate(sc, controller)
    run = Run(
        run_id=label,
        scenario=name,
        path=str(sc.path),
        controller=controller,
        seed=sc.seed,
        params={},
        overrides=dict(over, **{"run.seed": sc.seed}),
    )
    return save_run(tmp_path / label, sc, res, run), res


@pytest.fixture(scope="module")
def puma_runs(tmp_path_factory):
    """The PUMA with and without a payload (Figs. 18-19), 1.5 s."""
    tmp = tmp_path_factory.mktemp("puma")
    a, ra = saved(tmp, "puma", "tsm", {"run.duration": 1.5, "startup.hold": 0.3}, "light")
    b, rb = saved(
        tmp,
        "puma",
        "tsm",
        {"run.duration": 1.5, "startup.hold": 0.3, "robot.payload": 2.15},
        "heavy",
    )
    return [a, b], [ra, rb]


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_error_and_torque_overlay_runs_with_units_and_labels(puma_runs):
    folders, results = puma_runs
    fig = plots.figure(folders, "error")
    axes = fig.axes
    assert len(axes) == 3  # one per joint
    for i, ax in enumerate(axes):
        assert ax.get_xlabel() == "t (s)" and ax.get_ylabel() == f"e q{i + 1} (1e-3 deg)"
        assert legend_texts(ax) == ["tsm, payload = 0", "tsm, payload = 2.15"]
        # the curve is the saved error in the report unit
        np.testing.assert_allclose(ax.lines[0].get_ydata(), results[0].error[:, i] * 180e3 / np.pi)
    fig = plots.figure(folders, "torque")
    assert [ax.get_ylabel() for ax in fig.axes] == ["tau q1 (N m)", "tau q2 (N m)", "tau q3 (N m)"]
    np.testing.assert_array_equal(fig.axes[1].lines[1].get_ydata(), results[1].tau[:, 1])


def test_tde_figure_has_the_three_rows_of_figs_3_and_5(puma_runs):
    fig = plots.figure(puma_runs[0][:1], "tde")
    assert len(fig.axes) == 9  # 3 rows x 3 joints
    titles = [ax.get_title() for ax in fig.axes]
    assert sum("Fig. 3a" in t for t in titles) == 3 and sum("Fig. 5" in t for t in titles) == 3
    assert all(ax.get_ylabel() == "N m" for ax in fig.axes)


def test_tracking_of_an_end_effector_scenario_shows_the_path(tmp_path):
    folder, _res = saved(
        tmp_path, "scara-circle", "tsm", {"run.duration": 1.0, "startup.hold": 0.2}, "c"
    )
    fig = plots.figure([folder], "tracking")
    path_ax = fig.axes[-1]
    assert (
        len(fig.axes) == 3 and path_ax.get_xlabel() == "X (mm)" and path_ax.get_ylabel() == "Y (mm)"
    )
    assert fig.axes[0].get_ylabel() == "q1 (deg)"
    assert legend_texts(path_ax) == ["tsm", "desired"]
    # the desired path is on the circle of scenarios/scara-circle.toml (radius 100 mm)
    x, y = path_ax.lines[1].get_xdata(), path_ax.lines[1].get_ydata()
    radius = np.hypot(x - x.mean(), y - y.mean())
    assert radius.max() < 100.5


@pytest.mark.parametrize("suffix,magic", [(".png", b"\x89PNG\r\n\x1a\n"), (".pdf", b"%PDF")])
def test_images_are_valid_files(puma_runs, tmp_path, suffix, magic):
    path = plots.save(plots.figure(puma_runs[0], "error"), tmp_path / f"e{suffix}")
    data = path.read_bytes()
    assert data.startswith(magic) and len(data) > 10_000


def test_sweep_and_batch_figures_from_a_batch_folder(tmp_path):
    folder = tmp_path / "res"
    assert (
        tdetsm("batch", str(write(tmp_path, SMALL)), "--out", str(folder), cwd=tmp_path).returncode
        == 0
    )
    fig = plots.figure([folder], "sweep")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "gamma" and ax.get_ylabel() == "RMS q1 (1e-3 deg)"
    assert legend_texts(ax) == ["hsia", "tsm"]
    xs = [list(line.get_xdata()) for line in ax.lines if len(line.get_xdata()) > 1]
    assert [0.3, 0.6] in xs
    fig = plots.figure([folder], "batch")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["hsia", "tsm"]
    assert legend_texts(ax) == ["hsia (4 runs)", "tsm (4 runs)"]
    assert len(ax.patches) == 2  # one bar per controller


def test_plot_and_compare_commands_write_images(tmp_path, puma_runs):
    out = tdetsm("plot", str(puma_runs[0][0]), "--kind", "torque", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("torque.png")
    out = tdetsm(
        "compare", "sim-two", "--duration", "0.5", "--plot", str(tmp_path / "cmp.pdf"), cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "cmp.pdf").read_bytes().startswith(b"%PDF")
    bad = tdetsm("plot", str(tmp_path), "--kind", "error", cwd=tmp_path)
    assert bad.returncode == 2 and "not a saved run" in bad.stderr
    bad = tdetsm("compare", "sim-two", "--plot", str(tmp_path / "x.jpg"), cwd=tmp_path)
    assert bad.returncode == 2 and "--plot" in bad.stderr


def test_a_six_joint_arm_is_laid_out_three_panels_a_row(tmp_path):
    """Panels wrap at MAX_COLUMNS: a UR5's six joints in two rows of three, the TDE figure's
    three rows per joint in two blocks, no empty axes."""
    folder, _ = saved(tmp_path, "track", "tsm", {"robot.urdf": "ur5", "run.duration": 0.5}, "ur5")
    fig = plots.figure([folder], "tracking")
    assert len(fig.axes) == 6
    rows = sorted({round(ax.get_position().y0, 3) for ax in fig.axes})
    cols = sorted({round(ax.get_position().x0, 3) for ax in fig.axes})
    assert len(rows) == 2 and len(cols) == 3
    assert [ax.get_title() for ax in fig.axes][3] == "joint wrist_1_joint"
    fig = plots.figure([folder], "tde")
    assert len(fig.axes) == 18 and len({round(ax.get_position().x0, 3) for ax in fig.axes}) == 3
