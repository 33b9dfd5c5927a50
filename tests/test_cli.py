"""The command line as a user runs it, from a folder outside the repo: in this process through
click's CliRunner (``tdetsm``), and as the installed console script in a subprocess where a
fresh interpreter matters (``tdetsm_process``: the smoke test, start-up imports, completion)."""

import contextlib
import json
import os
import subprocess
import sys
import traceback
from importlib.metadata import version
from pathlib import Path
from types import SimpleNamespace

import click
import pytest
from click.testing import CliRunner
from textedit import replaced

import tdetsm_cli
from tdetsm_cli.faces.cli import cli, main
from tdetsm_cli.scenario.scenarios import scenario_names

ENV = {**os.environ, "NO_COLOR": "1", "COLUMNS": "120"}
RUNNER_ENV = {"NO_COLOR": "1", "COLUMNS": "120"}


def tdetsm(*args, cwd, env=None):
    """``tdetsm ARGS`` run by the console script's entry point (``cli.main``, which turns
    errors into one line and an exit status) in this process, from ``cwd``: returncode,
    stdout and stderr as a subprocess would give them.  An exception that escapes ``main``
    is what a user would see as a traceback: it is put on stderr, with returncode 1."""
    runner = CliRunner()
    code = 0
    with contextlib.chdir(cwd), runner.isolation(env={**RUNNER_ENV, **(env or {})}) as streams:
        out, err, _ = streams
        try:
            main(list(args))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except Exception:
            sys.stderr.write(traceback.format_exc())
            code = 1
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
        stdout, stderr = out.getvalue().decode(), err.getvalue().decode()
    return SimpleNamespace(returncode=code, stdout=stdout, stderr=stderr)


def tdetsm_process(*args, cwd, env=None):
    """``tdetsm ARGS`` as the installed console script, in a subprocess."""
    exe = Path(sys.executable).with_name("tdetsm")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "tdetsm_cli"]
    return subprocess.run(
        [*cmd, *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**ENV, **(env or {})},
        timeout=300,
    )


def test_console_script_is_installed():
    assert Path(sys.executable).with_name("tdetsm").exists()


def test_the_console_script_runs_a_comparison_in_its_own_process(tmp_path):
    """The smoke test: the installed script, a fresh interpreter, a real comparison."""
    out = tdetsm_process("compare", "sim-two", "--duration", "0.5", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert [r["controller"] for r in json.loads(out.stdout)["rows"]] == ["hsia", "jin", "tsm"]


def test_list_names_every_scenario(tmp_path):
    out = tdetsm("list", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    names = [line.split()[0] for line in out.stdout.splitlines()]
    assert {"sim-one", "sim-one-soft", "sim-two"} <= set(names)


def test_run_json_has_the_documented_shape(tmp_path):
    out = tdetsm(
        "run", "sim-two", "--duration", "0.5", "--controller", "jin", "--json", cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)  # one JSON object and nothing else
    assert rep["scenario"] == "sim-two" and rep["unit"] == "1e-3 deg"
    assert rep["columns"] == ["q1", "q2"]
    (row,) = rep["rows"]
    assert row["controller"] == "jin" and len(row["rms"]) == 2 and len(row["max"]) == 2
    assert all(m >= r > 0 for m, r in zip(row["max"], row["rms"], strict=True))


def test_compare_json_rows_and_ratios(tmp_path):
    out = tdetsm("compare", "sim-two", "--duration", "1", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert [r["controller"] for r in rep["rows"]] == ["hsia", "jin", "tsm"]
    tsm = rep["rows"][2]
    assert tsm["ratio"] == [1.0, 1.0]
    assert rep["paper_order"] == ["hsia", "jin", "tsm"] and isinstance(
        rep["order_reproduced"], bool
    )


def test_compare_table_is_readable(tmp_path):
    out = tdetsm("compare", "sim-one", "--duration", "2", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    for text in (
        "Hsia (31)",
        "Jin (32)",
        "proposed (13)",
        "1e-3 rad",
        "true joint error",
        "after start-up (t >= 1 s)",
    ):
        assert text in out.stdout, text


@pytest.mark.parametrize(
    "args, needle",
    [
        (["run", "no-such"], "unknown scenario 'no-such'"),
        (["run", "sim-two", "--gamma", "1.5"], "--gamma"),
        (["run", "sim-two", "--m-bar", "0.1,0.2,0.3"], "--m-bar"),
        (["run", "sim-two", "--gamma", "abc"], "--gamma"),
        (["run", "sim-two", "--controller", "pidd"], "--controller"),
        (["run", "sim-two", "--plant-step", "3e-4"], "--plant-step"),
        (["compare", "sim-two", "--controllers", "hsia,pidd"], "--controllers"),
        (["run", "missing.toml"], "missing.toml"),
        (["run", "puma", "--payload", "3.5"], "--payload"),
        (["compare", "puma", "--payload", "-1"], "--payload"),
        (["run", "sim-two", "--duration", "-1"], "--duration"),
        (["sweep", "sim-two", "--gamma", "0:1.5:0.5"], "--gamma"),
        (["sweep", "sim-two", "--gamma", "0;1"], "--gamma"),
        (["sweep", "sim-two"], "--gamma"),
        (["sweep", "sim-two", "--m-bar", "0,1"], "--m-bar"),
        (["calibrate", "sim-two"], "paper.rms.hsia"),
    ],
)
def test_user_errors_exit_2_with_one_line_and_no_traceback(tmp_path, args, needle):
    out = tdetsm(*args, cwd=tmp_path)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert needle in out.stderr
    assert "Traceback" not in out.stderr + out.stdout
    assert len(out.stderr.strip().splitlines()) == 1 and out.stdout == ""


def test_bad_scenario_file_names_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "sim-two"\n[control]\ngama = 0.5\n')
    out = tdetsm("run", str(bad), cwd=tmp_path)
    assert out.returncode == 2
    assert "bad.toml" in out.stderr and "control.gama" in out.stderr and "unknown key" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_divergence_exits_1_and_says_when_and_where(tmp_path):
    out = tdetsm(
        "run", "sim-two", "--m-bar", "30", "--controller", "hsia", "--duration", "5", cwd=tmp_path
    )
    assert out.returncode == 1
    assert "diverged at t =" in out.stderr and "joint" in out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize("command", sorted(cli.commands))
def test_every_command_has_help_with_an_example(tmp_path, command):
    out = tdetsm(command, "--help", cwd=tmp_path)
    assert out.returncode == 0
    assert "Example:" in out.stdout


def test_the_command_list_gives_each_summary_whole_at_80_columns(tmp_path):
    """`tdetsm --help` lists every command with its one-line summary, not cut at a period
    ("Figs.", "Sec.") nor at the width."""
    out = tdetsm("--help", cwd=tmp_path, env={"COLUMNS": "80"})
    listed = out.stdout.split("Commands:")[1]
    for name, command in cli.commands.items():
        summary = command.short_help
        assert summary and summary.endswith(".") and "..." not in summary, name
        assert f"{name} " in listed and summary in " ".join(listed.split()), (name, listed)
    assert "..." not in listed


def test_bench_prints_figures(tmp_path):
    out = tdetsm(
        "bench",
        "sim-one",
        "--duration",
        "1",
        "--batch",
        "3",
        "--workers",
        "1",
        "--json",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    row, batch = json.loads(out.stdout)["cases"]
    assert batch["runs"] == 3 and batch["workers"] == 1 and batch["finished"] == 3
    assert batch["sim_seconds"] == 3.0 and batch["realtime_factor"] > 0
    assert row["name"] == "sim-one" and row["sim_seconds"] == 1.0
    assert row["realtime_factor"] == pytest.approx(
        row["sim_seconds"] / row["wall_seconds"], rel=1e-12
    )
    assert row["controller_us_per_step"] > 0 and abs(sum(row["shares"].values()) - 1.0) < 1e-9


def test_robots_lists_the_four_urdfs_and_example_robot_data_arms(tmp_path):
    out = tdetsm("robots", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    rows = {r["name"]: r for r in json.loads(out.stdout)["robots"]}
    assert {"single_arm", "planar_2dof", "scara", "puma3"} <= set(rows)
    assert {"ur3", "ur5", "ur10", "panda"} <= set(rows)  # example-robot-data 6 ships these
    assert rows["ur5"]["source"] == "example-robot-data" and len(rows["ur5"]["joints"]) == 6
    assert rows["planar_2dof"]["mass"] == pytest.approx(2.0, rel=1e-12)
    assert rows["scara"]["effort_limit"] == pytest.approx([239.0, 73.6], rel=1e-12)


def test_installed_package_carries_urdfs_and_scenarios(tmp_path):
    """Run from a folder outside the repository, the package finds its own data files."""
    code = (
        "import tdetsm_cli, tdetsm_cli.scenario.paths as p, pathlib; "
        "pkg = pathlib.Path(tdetsm_cli.__file__).parent; "
        "print(*(p.data_dir(k).is_relative_to(pkg) for k in ('urdf', 'scenarios', 'examples')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.stdout.split() == ["True", "True", "True"], out.stdout + out.stderr


def test_lpf_controller_without_cutoff_is_a_user_error(tmp_path):
    f = tmp_path / "nolpf.toml"
    src = (Path(__file__).parent.parent / "scenarios" / "sim-one.toml").read_text()
    f.write_text(replaced(src, ("lpf_cutoff = 4000.0", "")))
    out = tdetsm("run", str(f), "--controller", "tsm-lpf", "--duration", "0.1", cwd=tmp_path)
    assert out.returncode == 2 and "control.lpf_cutoff" in out.stderr
    assert "Traceback" not in out.stderr


def test_sweep_json_has_the_documented_shape(tmp_path):
    out = tdetsm("sweep", "sim-one", "--gamma", "0.5,1", "--duration", "1", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert rep["scenario"] == "sim-one" and rep["param"] == "gamma" and rep["values"] == [0.5, 1.0]
    assert rep["columns"] == ["theta"] and len(rep["rms"]) == 2 and len(rep["rms"][0]) == 1
    assert rep["best_overall"] in (0.5, 1.0) and rep["unit"] == "1e-3 rad"


@pytest.mark.parametrize(
    "urdf, needle",
    [
        ("<robot name='x'><link name='a'/>", "not valid XML"),
        ("<?xml version='1.0'?><robot name='x'><link name='a'/></robot>", "no movable joint"),
        (
            "<?xml version='1.0'?><robot name='x'><link name='a'/><joint name='j' type='revolute'>"
            "<parent link='a'/><child link='zz'/><axis xyz='0 0 1'/>"
            "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>",
            "bad.urdf",
        ),
    ],
)
def test_bad_urdf_is_one_line(tmp_path, urdf, needle):
    (tmp_path / "bad.urdf").write_text(urdf)
    (tmp_path / "s.toml").write_text('extends = "sim-one"\n[robot]\nurdf = "bad.urdf"\n')
    out = tdetsm("run", str(tmp_path / "s.toml"), cwd=tmp_path)
    assert out.returncode == 2 and needle in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_workers_do_not_change_the_numbers(tmp_path):
    """Each run is independent and deterministic: one worker or two, the same figures."""
    args = ("sweep", "sim-one", "--gamma", "0.4,0.8", "--duration", "1", "--json")
    one = json.loads(tdetsm(*args, "--workers", "1", cwd=tmp_path).stdout)
    two = json.loads(tdetsm(*args, "--workers", "2", cwd=tmp_path).stdout)
    assert one["rms"] == two["rms"] and one["max"] == two["max"]


def test_compare_keeps_going_when_a_row_diverges(tmp_path):
    """A divergence in a worker process comes back as that row's status; the table still prints."""
    out = tdetsm(
        "compare",
        "sim-two",
        "--m-bar",
        "30",
        "--duration",
        "2",
        "--controllers",
        "hsia,jin",
        "--workers",
        "2",
        "--json",
        cwd=tmp_path,
    )
    rows = json.loads(out.stdout)["rows"]  # the whole table still prints
    assert [r["status"] for r in rows] == ["diverged", "diverged"]
    assert all("diverged at t =" in r["message"] and r["rms"] is None for r in rows)
    # every row diverged: exit 1, one line saying so; the negative time is explained
    assert out.returncode == 1 and len(out.stderr.strip().splitlines()) == 1
    assert out.stderr.startswith("tdetsm: every run diverged; hsia: diverged at t = -")
    assert "t < 0 is the start-up hold" in out.stderr


def test_compare_with_one_row_finished_exits_0(tmp_path):
    """Exit 1 is for a comparison where nothing finished; one diverged row is a result."""
    (tmp_path / "wild.py").write_text(
        "class Wild:\n"
        "    def __init__(self, n): pass\n"
        "    def reset(self, y0, tau0): pass\n"
        "    def step(self, y, q_d, qd_d, qdd_d, tau_prev): return 1e4 * (y - q_d) + 50.0\n"
    )
    out = tdetsm(
        "compare", "sim-two", "--duration", "1", "--controllers", "tsm,wild.py:Wild", "--json",
        cwd=tmp_path,
    )  # fmt: skip
    rows = json.loads(out.stdout)["rows"]
    assert [r["status"] for r in rows] == ["ok", "diverged"] and out.returncode == 0, out.stderr


def test_a_file_that_cannot_be_written_is_one_line_and_exit_2(tmp_path):
    """An OS error on an output path (here a folder under a regular file) names the path and
    the reason, with no traceback."""
    (tmp_path / "plain").write_text("a file, not a folder")
    out = tdetsm(
        "run",
        "sim-one",
        "--duration",
        "0.1",
        "--out",
        str(tmp_path / "plain" / "run"),
        cwd=tmp_path,
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.startswith("tdetsm: error: ") and "plain" in out.stderr
    assert (tmp_path / "plain").read_text() == "a file, not a folder"


HEAVY = ("numpy", "pinocchio", "yourdfpy", "scipy", "matplotlib")


def imported_after(argv, cwd, env=None):
    """Which of HEAVY a fresh interpreter holds after importing the CLI and, unless argv is
    None, running ``tdetsm ARGV`` in that same process."""
    run = (
        ""
        if argv is None
        else f"try:\n    main({argv!r})\n"
        "except SystemExit as exc:\n    assert not exc.code, exc.code\n"
    )
    code = (
        f"import json, sys\nfrom tdetsm_cli.faces.cli import main\n{run}"
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**ENV, **(env or {})},
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    return set(json.loads(out.stdout.splitlines()[-1]))


@pytest.mark.parametrize(
    "argv, env, allowed",
    [
        (None, None, set()),
        (["--help"], None, set()),
        (["--version"], None, set()),
        (["list"], None, {"numpy"}),  # the controllers' module (their descriptions) imports numpy
        (
            [],
            {
                "_TDETSM_COMPLETE": "bash_complete",
                "COMP_WORDS": "tdetsm run sim-two --robot u",
                "COMP_CWORD": "4",
            },
            set(),
        ),
        (
            ["robots"],
            None,
            {"numpy", "pinocchio"},
        ),  # Pinocchio parses the URDFs; yourdfpy is not needed
    ],
)
def test_the_quick_commands_import_no_heavy_module(tmp_path, argv, env, allowed):
    """Starting, --help, list and the completion load neither numpy nor Pinocchio, nor yourdfpy
    (0.7 s with trimesh), scipy or matplotlib; the commands import what they use."""
    assert imported_after(argv, tmp_path, env) <= allowed


def test_version_is_the_installed_distributions(tmp_path):
    out = tdetsm("--version", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout == f"tdetsm {version('tdetsm')}\n"
    assert version("tdetsm") == tdetsm_cli.__version__  # pyproject.toml and __init__.py agree


def complete(words, cwd):
    """What `tdetsm`'s bash completion offers for the last of ``words``."""
    exe = Path(sys.executable).with_name("tdetsm")
    env = {
        **ENV,
        "_TDETSM_COMPLETE": "bash_complete",
        "COMP_WORDS": words,
        "COMP_CWORD": str(len(words.split()) - 1),
    }
    out = subprocess.run([str(exe)], capture_output=True, text=True, cwd=cwd, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    pairs = [line.split(",", 1) for line in out.stdout.splitlines()]
    assert all(kind == "plain" for kind, _ in pairs), pairs
    return [value for _, value in pairs]


def test_completion_of_a_scenario_gives_the_shipped_names_and_toml_files(tmp_path):
    (tmp_path / "sim-mine.toml").write_text("")
    (tmp_path / "sim-notes.txt").write_text("")
    shipped = [n for n in scenario_names() if n.startswith("sim-")]
    assert {"sim-one", "sim-two"} <= set(shipped)
    assert complete("tdetsm run sim-", tmp_path) == [*shipped, "sim-mine.toml"]
    assert complete("tdetsm compare sim-t", tmp_path) == ["sim-two"]


def test_completion_of_robot_gives_the_robot_names(tmp_path):
    assert complete("tdetsm run sim-two --robot u", tmp_path) == ["ur3", "ur5", "ur10"]
    assert complete("tdetsm tune pu", tmp_path) == ["puma", "puma3"]  # a scenario or a robot


def test_run_with_the_paper_payload_reports_table_5(tmp_path):
    """`run puma --payload 2.15` is Table 5's case: its paper values are Table 5's, not Table
    4's; at a payload the paper never ran there are none."""
    out = tdetsm("run", "puma", "--payload", "2.15", "--duration", "0.5", "--json", cwd=tmp_path)
    (row,) = json.loads(out.stdout)["rows"]
    assert row["paper_rms"] == [1.1, 1.2, 1.5]
    out = tdetsm("run", "puma", "--payload", "1.0", "--duration", "0.5", "--json", cwd=tmp_path)
    assert json.loads(out.stdout)["rows"][0]["paper_rms"] is None
    out = tdetsm("run", "puma", "--duration", "0.5", "--json", cwd=tmp_path)
    assert json.loads(out.stdout)["rows"][0]["paper_rms"] == [1.1, 1.2, 1.4]


@pytest.mark.parametrize(
    "args, near",
    [(["run", "sim-tow"], "did you mean 'sim-two'?"),
     (["run", "track", "--robot", "ur55"], "did you mean 'ur5'?"),
     (["run", "pumaa"], "did you mean 'puma'?")],
)  # fmt: skip
def test_a_misspelled_scenario_or_robot_gets_the_near_name(tmp_path, args, near):
    out = tdetsm(*args, cwd=tmp_path)
    assert out.returncode == 2 and near in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    far = tdetsm("run", "zzzz", cwd=tmp_path)
    assert far.returncode == 2 and "did you mean" not in far.stderr


def test_a_seed_that_cannot_change_the_run_is_said(tmp_path):
    """puma has no sensor noise: --seed changes nothing, and tdetsm says so (stderr, one line,
    the run still made); sim-two has noise and no warning."""
    quiet = tdetsm("run", "puma", "--seed", "3", "--duration", "0.3", "--json", cwd=tmp_path)
    assert quiet.returncode == 0 and json.loads(quiet.stdout)["rows"]
    assert quiet.stderr.startswith("tdetsm: warning: --seed 3: puma has no sensor noise")
    noisy = tdetsm("run", "sim-two", "--seed", "3", "--duration", "0.3", cwd=tmp_path)
    assert noisy.returncode == 0 and "warning" not in noisy.stderr
    a = tdetsm("run", "puma", "--seed", "1", "--duration", "0.3", "--json", cwd=tmp_path)
    rms = [json.loads(o.stdout)["rows"][0]["rms"] for o in (a, quiet)]
    assert rms[0] == rms[1]  # truly the same run
    batch = tmp_path / "seeds.toml"
    batch.write_text('[batch]\nscenarios = ["puma"]\ncontrollers = ["tsm"]\nseeds = [1, 2]\n'
                     "[batch.set]\nduration = 0.2\n")  # fmt: skip
    out = tdetsm("batch", str(batch), "--dry-run", cwd=tmp_path)
    assert out.returncode == 0 and "batch.seeds: 2 seeds, but no run has sensor noise" in out.stderr
    drawn = tmp_path / "drawn.toml"
    drawn.write_text(batch.read_text() + "[batch.random]\npayload = { uniform = [0.0, 1.0] }\n")
    out = tdetsm("batch", str(drawn), "--dry-run", cwd=tmp_path)
    assert out.returncode == 0 and "warning" not in out.stderr


def test_list_fits_80_columns_with_every_name_first_on_its_line(tmp_path):
    out = tdetsm("list", cwd=tmp_path, env={"COLUMNS": "80"})
    lines = out.stdout.splitlines()
    assert max(len(line) for line in lines) <= 80
    starts = {line.split()[0] for line in lines if not line.startswith(" ")}
    assert set(scenario_names()) <= starts


@pytest.mark.parametrize("command", sorted(cli.commands))
def test_every_commands_usage_errors_are_one_line_and_exit_2(tmp_path, command):
    """click's own errors (an unknown option, a missing argument, a value of the wrong type)
    are one line on stderr naming the command, exit 2, nothing on stdout, nothing written."""
    cmd = cli.commands[command]
    cases = [[command, "--no-such-option"]]
    if any(isinstance(p, click.Argument) and p.required for p in cmd.params):
        cases.append([command])  # the argument missing
    numeric = [p for p in cmd.params if isinstance(p, click.Option) and p.type.name == "integer"]
    cases += [[command, "x", p.opts[0], "not-a-number"] for p in numeric[:1]]
    for args in cases:
        out = tdetsm(*args, cwd=tmp_path)
        assert out.returncode == 2, (args, out.stderr)
        assert out.stdout == "" and "Traceback" not in out.stderr, args
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("tdetsm: error: "), (args, lines)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["run", "compare"])
def test_json_results_are_the_same_bytes_once_the_timing_is_dropped(tmp_path, command):
    """Run times live in one "timing" object apart from the results: two runs of the same
    inputs and seed print the same results, byte for byte, without it."""
    args = (command, "sim-two", "--duration", "0.3", "--seed", "4", "--json")
    a, b = (json.loads(tdetsm(*args, cwd=tmp_path).stdout) for _ in range(2))
    assert set(a["timing"]["wall_s"]) == {r["controller"] for r in a["rows"]}
    assert all(w > 0.0 for w in a["timing"]["wall_s"].values())
    a.pop("timing"), b.pop("timing")
    assert json.dumps(a) == json.dumps(b)


def test_plot_and_compare_make_no_folder_they_were_not_asked_for(tmp_path):
    """An output in a folder that does not exist is refused before anything runs (one line,
    exit 2) and the folder is not made."""
    for args in (
        ["compare", "sim-two", "--duration", "0.2", "--plot", "nowhere/deep/x.png"],
        ["plot", str(tmp_path), "-o", "nowhere/deep/x.png"],
    ):
        out = tdetsm(*args, cwd=tmp_path)
        assert out.returncode == 2 and "no folder nowhere/deep" in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1 and out.stdout == ""
        assert not (tmp_path / "nowhere").exists()


def test_a_full_disk_names_the_file_and_leaves_no_temporary_file(tmp_path, monkeypatch):
    """ENOSPC comes without a file name: the writer names its file; nothing half-written
    stays (the figure is drawn to a temporary file that is removed)."""
    import errno

    from matplotlib.figure import Figure

    def full(self, fname, **kw):
        with open(fname, "wb") as fh:  # a partial file, as a full disk leaves
            fh.write(b"\x89PNG partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    run = tmp_path / "run"
    assert (
        tdetsm("run", "sim-one", "--duration", "0.1", "--out", str(run), cwd=tmp_path).returncode
        == 0
    )
    before = sorted(p.name for p in run.iterdir())
    monkeypatch.setattr(Figure, "savefig", full)
    out = tdetsm("plot", str(run), "-o", "fig.png", cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == "tdetsm: error: fig.png: No space left on device"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no fig.png, no .fig.png.tmp
    assert sorted(p.name for p in run.iterdir()) == before


def test_a_full_disk_while_saving_a_run_names_run_npz_and_leaves_no_temporary(
    tmp_path, monkeypatch
):
    import errno

    import tdetsm_cli.results.saved as saved

    def full(path, **arrays):
        Path(path).write_bytes(b"PK partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(saved.np, "savez_compressed", full)
    out = tdetsm("run", "sim-one", "--duration", "0.1", "--out", "r", cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == "tdetsm: error: r/run.npz: No space left on device"
    assert not (tmp_path / "r" / "run.tmp.npz").exists()


EXITING = """
import sys
class ExitInit:
    def __init__(self, n): sys.exit(0)
    def reset(self, y0, tau0): pass
    def step(self, y, q_d, qd_d, qdd_d, tau_prev): return 0.0 * y
class ExitStep:
    def __init__(self, n): self.k = 0
    def reset(self, y0, tau0): pass
    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        self.k += 1
        if self.k > 5:
            raise SystemExit("bye")
        return 0.0 * y
"""


@pytest.mark.parametrize(
    "cls, says",
    [("ExitInit", "SystemExit"), ("ExitStep", "step raised at t = ")],
)  # fmt: skip
def test_a_plugin_calling_sys_exit_is_its_failure_not_a_silent_success(tmp_path, cls, says):
    (tmp_path / "ex.py").write_text(EXITING)
    out = tdetsm("run", "sim-two", "--duration", "0.2", "-c", f"ex.py:{cls}", cwd=tmp_path)
    # its run failed: one line, exit 1 (docs/plugins.md, the exit status rule)
    assert out.returncode == 1 and out.stdout == "", (out.returncode, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "ex.py:" + cls in lines[0] and says in lines[0], lines


@pytest.mark.parametrize(
    "text, says",
    [('extends = "sim-two"\n[paper]\norder = [["tsm"]]\n', "paper.order"),
     ('extends = "scara-chaotic"\n[trajectory]\na = 1e308\n', "cannot be built"),
     ('extends = "scara-chaotic"\n[trajectory]\nblend = 1e308\n', "cannot be built"),
     ('extends = "scara-circle"\n[trajectory]\nperiod = 1e308\n', "cannot be built")],
)  # fmt: skip
def test_values_the_physics_cannot_take_are_one_line_not_a_traceback(tmp_path, text, says):
    (tmp_path / "x.toml").write_text(text)
    out = tdetsm("run", "x.toml", "--duration", "0.2", cwd=tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and says in out.stderr, out.stderr


def test_a_run_out_that_fails_keeps_the_run_saved_there_whole(tmp_path, monkeypatch):
    """The three files are written aside and renamed: a write that fails (a file that cannot
    be replaced, a full disk) leaves the earlier run as it was and no temporary file."""
    assert tdetsm("run", "sim-two", "--duration", "0.2", "--out", "r", cwd=tmp_path).returncode == 0
    before = {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()}
    real = Path.write_text

    def failing(self, *args, **kw):
        if self.name == ".run.json.tmp":
            raise PermissionError(1, "Operation not permitted")
        return real(self, *args, **kw)

    monkeypatch.setattr(Path, "write_text", failing)
    out = tdetsm("run", "sim-two", "--duration", "0.3", "-c", "jin", "--out", "r", cwd=tmp_path)
    assert out.returncode == 2 and out.stderr.strip() == (
        "tdetsm: error: r/run.json: Operation not permitted"
    )
    assert {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()} == before


def test_an_empty_controller_list_and_a_symlink_loop_are_named_for_what_they_are(tmp_path):
    out = tdetsm("compare", "sim-two", "--controllers", "", cwd=tmp_path)
    assert out.returncode == 2 and "--controllers: empty" in out.stderr
    (tmp_path / "loop.toml").symlink_to("loop.toml")
    (tmp_path / "gone.toml").symlink_to("nowhere.toml")
    for name in ("loop.toml", "gone.toml"):
        out = tdetsm("run", name, cwd=tmp_path)
        assert out.returncode == 2 and "a symbolic link to nothing, or in a loop" in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


ZERO_LAW = """
from pathlib import Path
Path("imported").touch()  # a side effect: the plug-in's code ran
class Zero:
    def __init__(self, n): self.n = n
    def reset(self, y0, tau0): pass
    def step(self, y, q_d, qd_d, qdd_d, tau_prev): return 0.0 * y
"""


def test_rerun_refuses_an_engine_that_cannot_run_its_plugin_before_importing_it(tmp_path):
    """run.json's engine is checked against the controller before the plug-in is loaded (its
    import runs its code): 'compiled' takes only the built-in laws."""
    (tmp_path / "zero.py").write_text(ZERO_LAW)
    run = tmp_path / "run"
    out = tdetsm(
        "run", "sim-one", "-c", "zero.py:Zero", "--duration", "0.1", "--out", str(run),
        cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    (tmp_path / "imported").unlink()
    meta = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(json.dumps({**meta, "engine": "compiled"}))
    out = tdetsm_process("rerun", str(run), cwd=tmp_path)  # a fresh process: no module cached
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith(f"tdetsm: error: {run}/run.json: engine: engine 'compiled':")
    assert len(out.stderr.splitlines()) == 1
    assert not (tmp_path / "imported").exists()


NOISY_LAW = """
import numpy as np
print("importing")
class Talks:
    def __init__(self, n): self.n = n; print("built")
    def reset(self, y0, tau0): print("reset")
    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        print("step")
        return 50.0 * (q_d - y)
"""
QUIET_LAWS = """
import numpy as np
class Complex:
    def __init__(self, n): self.n = n
    def reset(self, y0, tau0): pass
    def step(self, y, q_d, qd_d, qdd_d, tau_prev): return np.zeros(self.n) + 1e-3j
class CtrlC:
    def __init__(self, n): self.k = 0
    def reset(self, y0, tau0): pass
    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        self.k += 1
        if self.k > 3:
            raise KeyboardInterrupt
        return 0.0 * y
"""


def test_what_a_plugin_prints_goes_to_stderr_and_stdout_stays_the_results(tmp_path):
    (tmp_path / "noisy.py").write_text(NOISY_LAW)
    out = tdetsm_process(  # a process: the plug-in's worker writes to its stderr
        "run", "sim-one", "-c", "noisy.py:Talks", "--duration", "0.05", "--json", cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    json.loads(out.stdout)  # nothing but the JSON document
    assert {"importing", "built", "reset", "step"} <= set(out.stderr.splitlines())
    assert tdetsm("--help", cwd=tmp_path).stdout.startswith("Usage: tdetsm")  # help: stdout


def test_a_complex_torque_is_the_plugins_error_not_a_warning(tmp_path):
    """np.asarray(complex, float) drops the imaginary part with a ComplexWarning: refused."""
    (tmp_path / "quiet.py").write_text(QUIET_LAWS)
    out = tdetsm("run", "sim-one", "-c", "quiet.py:Complex", cwd=tmp_path)
    assert out.returncode == 1 and out.stdout == ""
    assert len(out.stderr.splitlines()) == 1
    assert "step returned complex numbers, not real torques at t = " in out.stderr


def test_a_plugin_raising_keyboardinterrupt_is_its_failure_not_a_ctrl_c(tmp_path):
    """A plug-in's own KeyboardInterrupt is what it does, its run's failure (exit 1); a real
    Ctrl-C (SIGINT) exits 130 (tests/test_plugin_failures.py)."""
    (tmp_path / "quiet.py").write_text(QUIET_LAWS)
    out = tdetsm("run", "sim-one", "-c", "quiet.py:CtrlC", cwd=tmp_path)
    assert out.returncode == 1 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and "raised KeyboardInterrupt" in out.stderr


@pytest.mark.parametrize(
    "args, says",
    [
        (
            ("run", "sim-two", "-c", "pl.py:Base:Base"),
            "'pl.py:Base:Base': expected FILE.py:Class or module:Class (one class name after",
        ),
        (
            ("run", "sim-two", "--seed", "12345678901234567890123"),
            "tdetsm run: Invalid value for '--seed': 12345678901234567890123 is not in the range",
        ),
    ],
)  # fmt: skip
def test_messages_name_what_is_wrong(tmp_path, args, says):
    out = tdetsm(*args, cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "" and len(out.stderr.splitlines()) == 1
    assert says in out.stderr, out.stderr


def test_effort_fractions_need_an_effort_limit_and_the_message_names_the_joint(tmp_path):
    urdf = (Path(__file__).parents[1] / "urdf" / "planar_2dof.urdf").read_text()
    assert urdf.count('effort="') >= 2
    head, _, tail = urdf.partition('effort="')
    (tmp_path / "arm.urdf").write_text(head + 'effort="0' + tail[tail.index('"') :])
    (tmp_path / "s.toml").write_text(
        'extends = "sim-two"\n[robot]\nurdf = "arm.urdf"\n[friction]\ncoulomb = { effort = 0.1 }\n'
    )
    out = tdetsm("run", "s.toml", cwd=tmp_path)
    assert out.returncode == 2 and len(out.stderr.splitlines()) == 1
    assert "{ effort = F } needs an effort limit > 0 on every joint; joint" in out.stderr
    assert "has 0 N m in arm.urdf" in out.stderr
