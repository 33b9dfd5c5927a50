"""The figures: each kind is built with the expected axes, units and legends, and is written
as a valid, non-empty PNG, PDF or SVG."""

import csv
import math
import statistics

import numpy as np
import pytest
from test_batchrun import SMALL, write
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.faces import plots
from tdetsm_cli.results.batchfile import Run
from tdetsm_cli.results.saved import save_run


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


def legend_texts(fig):
    """The entries of the figure's one legend (the panels have none of their own)."""
    assert all(ax.get_legend() is None for ax in fig.axes)
    (legend,) = fig.legends
    return [t.get_text() for t in legend.get_texts()]


def assert_legend_clear_of_the_data(fig):
    """The legend lies outside every panel's data area, drawn."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    (legend,) = fig.legends
    box = legend.get_window_extent(renderer)
    for ax in fig.axes:
        assert not box.overlaps(ax.get_window_extent(renderer)), ax.get_title()


def assert_lines_distinguishable(lines):
    """Overlaid curves differ in colour and dash; each later one is drawn above the ones
    before and narrower, so a curve lying on another leaves both in sight."""
    assert len({(line.get_color(), line.get_linestyle()) for line in lines}) == len(lines)
    assert len({line.get_linestyle() for line in lines}) == len(lines)
    zorders = [line.get_zorder() for line in lines]
    widths = [line.get_linewidth() for line in lines]
    assert zorders == sorted(set(zorders)) and widths == sorted(set(widths), reverse=True)


def test_error_and_torque_overlay_runs_with_units_and_labels(puma_runs):
    folders, results = puma_runs
    fig = plots.figure(folders, "error")
    axes = fig.axes
    assert len(axes) == 3  # one per joint
    # the payload with its unit
    assert legend_texts(fig) == ["tsm, payload = 0 kg", "tsm, payload = 2.15 kg"]
    assert_legend_clear_of_the_data(fig)
    for i, ax in enumerate(axes):
        assert ax.get_xlabel() == "t (s)" and ax.get_ylabel() == f"e q{i + 1} (1e-3 deg)"
        # the curve is the saved error in the report unit
        np.testing.assert_allclose(ax.lines[0].get_ydata(), results[0].error[:, i] * 180e3 / np.pi)
        assert_lines_distinguishable(ax.lines[:2])
    fig = plots.figure(folders, "torque")
    assert_legend_clear_of_the_data(fig)
    assert [ax.get_ylabel() for ax in fig.axes] == ["tau q1 (N m)", "tau q2 (N m)", "tau q3 (N m)"]
    np.testing.assert_array_equal(fig.axes[1].lines[1].get_ydata(), results[1].tau[:, 1])


def test_tde_figure_has_the_three_rows_of_figs_3_and_5(puma_runs):
    fig = plots.figure(puma_runs[0][:1], "tde")
    assert len(fig.axes) == 9  # 3 rows x 3 joints
    titles = [ax.get_title() for ax in fig.axes]
    assert sum("Fig. 3a" in t for t in titles) == 3 and sum("Fig. 5" in t for t in titles) == 3
    assert all(ax.get_ylabel() == "N m" for ax in fig.axes)
    assert all(text.endswith("(N m)") for text in legend_texts(fig))  # 6: two a row
    assert len(legend_texts(fig)) == 6
    assert_legend_clear_of_the_data(fig)


def test_tde_of_several_runs_gives_each_run_its_own_panels(puma_runs):
    """Runs are not overlaid (their TDE errors would fill the axes as one block): a column of
    panels per run, two curves a panel, a joint's row sharing its y axis over the runs."""
    fig = plots.figure(puma_runs[0], "tde")
    assert len(fig.axes) == 18  # 3 rows x 3 joints x 2 runs
    assert all(len(ax.lines) == 2 for ax in fig.axes)
    assert len({round(ax.get_position().x0, 3) for ax in fig.axes}) == 2  # a column per run
    titles = [ax.get_title() for ax in fig.axes]
    assert sum("payload = 2.15 kg" in t for t in titles) == 9
    light, heavy = fig.axes[6], fig.axes[7]  # q2's soft terms (Fig. 3a), run by run
    assert "q2" in light.get_title() and "q2" in heavy.get_title()
    assert light.get_ylim() == heavy.get_ylim()
    assert_legend_clear_of_the_data(fig)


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
    assert legend_texts(fig) == ["desired", "tsm"]
    assert_legend_clear_of_the_data(fig)
    # the desired path is on the circle of scenarios/scara-circle.toml (radius 100 mm)
    x, y = path_ax.lines[1].get_xdata(), path_ax.lines[1].get_ydata()
    radius = np.hypot(x - x.mean(), y - y.mean())
    assert radius.max() < 100.5


@pytest.mark.parametrize(
    "suffix,magic", [(".png", b"\x89PNG\r\n\x1a\n"), (".pdf", b"%PDF"), (".svg", b"<?xml")]
)
def test_images_are_valid_files(puma_runs, tmp_path, suffix, magic):
    path = plots.save(plots.figure(puma_runs[0], "error"), tmp_path / f"e{suffix}")
    data = path.read_bytes()
    assert data.startswith(magic) and len(data) > 10_000


@pytest.fixture(scope="module")
def small_batch(tmp_path_factory):
    """test_batchrun's SMALL batch: hsia and tsm x gamma 0.3, 0.6 x seeds 1, 2 (sim-two)."""
    tmp = tmp_path_factory.mktemp("batch")
    folder = tmp / "res"
    out = tdetsm("batch", str(write(tmp, SMALL)), "--out", str(folder), "--json", cwd=tmp)
    assert out.returncode == 0, out.stderr
    return folder


def seed_spread(folder, column="rms_q1_rad"):
    """{(controller, gamma): sample sd over the seeds} from results.csv, in 1e-3 deg."""
    with open(folder / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    values: dict[tuple, list[float]] = {}
    for r in rows:
        values.setdefault((r["controller"], float(r["gamma"])), []).append(
            float(r[column]) * 180e3 / math.pi
        )
    assert all(len(v) == 2 for v in values.values())  # the two seeds of each grid point
    return {k: statistics.stdev(v) for k, v in values.items()}


def test_sweep_figure_lines_are_distinguishable_with_units(small_batch):
    fig = plots.figure([small_batch], "sweep")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "gamma" and ax.get_ylabel() == "RMS q1 (1e-3 deg)"
    assert legend_texts(fig) == ["hsia", "tsm"]
    assert_legend_clear_of_the_data(fig)
    lines = [c.lines[0] for c in ax.containers]  # the errorbars' data lines
    assert [list(line.get_xdata()) for line in lines] == [[0.3, 0.6], [0.3, 0.6]]
    assert_lines_distinguishable(lines)
    # Hsia's line ignores gamma and may lie on another: a bigger marker under a smaller one
    assert len({line.get_marker() for line in lines}) == 2
    assert lines[0].get_markersize() > lines[1].get_markersize()


def test_batch_figure_bars_are_the_spread_over_the_seeds_at_each_grid_point(small_batch):
    from matplotlib.container import BarContainer

    fig = plots.figure([small_batch], "batch")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["gamma = 0.3", "gamma = 0.6"]
    assert legend_texts(fig) == ["hsia", "tsm"]
    assert_legend_clear_of_the_data(fig)
    bars = [c for c in ax.containers if isinstance(c, BarContainer)]
    assert [b.get_label() for b in bars] == ["hsia", "tsm"] and len(ax.patches) == 4
    spread = seed_spread(small_batch)
    for b in bars:
        segments = b.errorbar.lines[2][0].get_segments()  # one vertical bar per grid point
        half = [(seg[1][1] - seg[0][1]) / 2 for seg in segments]
        want = [spread[(b.get_label(), g)] for g in (0.3, 0.6)]
        np.testing.assert_allclose(half, want, rtol=1e-9)
    # the spread over the seeds, not over the grid: tsm's two gammas differ by far more
    tsm = [p.get_height() for p in bars[1].patches]
    assert abs(tsm[1] - tsm[0]) > 10 * max(spread[("tsm", 0.3)], spread[("tsm", 0.6)])


def test_plot_chooses_the_kind_from_the_folder(tmp_path, puma_runs, small_batch):
    out = tdetsm("plot", str(puma_runs[0][0]), "-o", str(tmp_path / "run.svg"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    svg = (tmp_path / "run.svg").read_text()
    assert svg.startswith("<?xml") and "<svg" in svg and "e q1 (1e-3 deg)" in svg  # error
    out = tdetsm("plot", str(small_batch), cwd=tmp_path)  # a grid over gamma: a sweep
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(small_batch / "sweep.png")
    assert (small_batch / "sweep.png").read_bytes().startswith(b"\x89PNG")
    seeds_only = SMALL.split("[batch.grid]")[0]  # controllers x seeds, no grid: a batch
    batch = tdetsm(
        "batch", str(write(tmp_path, seeds_only)), "--out", str(tmp_path / "b"), cwd=tmp_path
    )
    assert batch.returncode == 0, batch.stderr
    out = tdetsm("plot", str(tmp_path / "b"), "-o", str(tmp_path / "b.pdf"), cwd=tmp_path)
    assert out.returncode == 0 and (tmp_path / "b.pdf").read_bytes().startswith(b"%PDF")
    assert plots.choose_kind([tmp_path / "b"]) == "batch"
    assert plots.choose_kind([small_batch]) == "sweep"
    assert plots.choose_kind(puma_runs[0]) == "error"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--kind", "error"], "not a saved run"),  # an empty folder
        ([], "not a saved run (run.npz) nor a batch folder (results.csv)"),
        (["-o", "x.jpg"], "--output x.jpg: the file must end in .png, .pdf or .svg"),
    ],
)
def test_plot_errors_are_one_line_and_exit_2(tmp_path, args, needle):
    bad = tdetsm("plot", str(tmp_path), *args, cwd=tmp_path)
    assert bad.returncode == 2 and needle in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and bad.stderr.startswith("tdetsm: error:")


def test_a_batch_folder_without_saved_runs_says_which_kinds_it_has(small_batch, tmp_path):
    bad = tdetsm("plot", str(small_batch), "--kind", "tde", cwd=tmp_path)
    assert bad.returncode == 2 and "--kind sweep or batch" in bad.stderr


def test_plot_and_compare_commands_write_images(tmp_path, puma_runs):
    out = tdetsm("plot", str(puma_runs[0][0]), "--kind", "torque", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("torque.png")
    out = tdetsm(
        "compare", "sim-two", "--duration", "0.5", "--plot", str(tmp_path / "cmp.svg"), cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    assert "<svg" in (tmp_path / "cmp.svg").read_text()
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


def test_each_controller_keeps_its_colour_across_figures(tmp_path):
    """hsia and tsm on sim-one: the saved runs' error figure and compare --plot's figure draw
    each controller in its own colour of style.py, the same in both (and in the replay); two
    runs of one controller keep its colour, their dashes and labels telling them apart."""
    from matplotlib.colors import to_hex

    from tdetsm_cli.control.registry import colour
    from tdetsm_cli.loop.engines import run_controllers

    over = {"run.duration": 0.5}
    (a, _), (b, _) = (saved(tmp_path, "sim-one", c, over, c) for c in ("hsia", "tsm"))

    def colour_of(fig, label):
        (line,) = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == label]
        return to_hex(line.get_color())

    runs = plots.error(plots._runs([a, b]))
    outcomes = run_controllers(load_scenario("sim-one", over), ["hsia", "tsm"])
    compared = plots.comparison(load_scenario("sim-one", over), outcomes)
    for name in ("hsia", "tsm"):
        assert colour_of(runs, name) == colour_of(compared, name) == colour(name).lower()
    (c, _) = saved(tmp_path, "sim-one", "tsm", {"run.duration": 0.5, "control.gamma": 0.3}, "g3")
    twice = plots.error(plots._runs([b, c]))
    lines = twice.axes[0].get_lines()[:2]
    assert {to_hex(ln.get_color()) for ln in lines} == {colour("tsm").lower()}
    assert len({ln.get_linestyle() for ln in lines}) == 2


def test_a_sweep_and_a_payload_row_draw_the_controller_in_its_own_colour(tmp_path):
    """plot --kind sweep and compare --payload --plot: the proposed law in its colour, as in
    every other figure (issue 23: they used matplotlib's cycle)."""
    from matplotlib.colors import to_hex

    from tdetsm_cli.control.registry import colour
    from tdetsm_cli.studies import studies

    tsm = colour("tsm").lower()
    sc, outcomes = studies.compare_outcomes(
        "puma", {"run.duration": 0.3}, {}, controllers=["tsm"], payload=1.0
    )
    fig = plots.comparison(sc, outcomes)
    drawn = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("tsm")]
    assert len(drawn) == 2 and {to_hex(ln.get_color()) for ln in drawn} == {tsm}
