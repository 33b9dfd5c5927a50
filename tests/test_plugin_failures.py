"""A plug-in is someone else's code (issue 22): its failure is its own row, it never runs where
only data is read, nothing it does corrupts a result or another run, and tdetsm exits by one
rule (docs/plugins.md, "Trust, failures and exit status").  One test per finding, named
after it; hostile plug-ins (raising, exiting, aborting, sleeping, mutating, printing to fd 1,
spawning a thread) through run, compare, sweep, tune, league, robustness, batch and bench."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate

HOSTILE = textwrap.dedent(
    '''
    """Hostile plug-ins: each misbehaves in one way, at its 20th step."""
    import os
    import sys
    import threading
    import time

    import numpy as np


    class Law:
        TUNABLE = {"k_p": {"bounds": [0.5, 2.0], "scale": "log", "relative": True}}

        def __init__(self, n, period, k_p, k_d):
            self.L, self.kp, self.kd, self.k = period, k_p, k_d, 0

        def reset(self, y0, tau0):
            self.prev = np.array(y0)

        def torque(self, y, q_d, qd_d):
            v = (y - self.prev) / self.L
            self.prev = np.array(y)
            return 50.0 * (self.kp * (q_d - y) + self.kd * (qd_d - v))

        def step(self, y, q_d, qd_d, qdd_d, tau_prev):
            self.k += 1
            if self.k == 20:
                return self.misbehave(y, q_d, qd_d)
            return self.torque(y, q_d, qd_d)

        def misbehave(self, y, q_d, qd_d):
            return self.torque(y, q_d, qd_d)


    class Fine(Law):
        pass


    class Raises(Law):
        def misbehave(self, *a):
            raise RuntimeError("boom")


    class Custom(BaseException):
        pass


    class RaisesBase(Law):
        def misbehave(self, *a):
            raise Custom("a BaseException of its own")


    class NoStr(Exception):
        def __str__(self):
            raise ValueError("no str")


    class RaisesNoStr(Law):
        def misbehave(self, *a):
            raise NoStr()


    class Exits(Law):
        def misbehave(self, *a):
            sys.exit(3)


    class OsExit(Law):
        def misbehave(self, *a):
            os._exit(4)


    class Aborts(Law):
        def misbehave(self, *a):
            os.abort()


    class Sleeps(Law):
        def misbehave(self, *a):
            time.sleep(1000)


    class Interrupts(Law):
        def misbehave(self, *a):
            raise KeyboardInterrupt


    class Recurses(Law):
        def misbehave(self, *a):
            return self.misbehave(*a)


    class ReturnsNone(Law):
        def misbehave(self, *a):
            return None


    class PrintsFd1(Law):
        def misbehave(self, y, q_d, qd_d):
            os.write(1, b"GARBAGE on fd 1\\n")
            print("GARBAGE by print")
            sys.__stdout__.write("GARBAGE on sys.__stdout__\\n")
            sys.__stdout__.flush()
            return self.torque(y, q_d, qd_d)


    class Threads(Law):
        def misbehave(self, y, q_d, qd_d):
            threading.Thread(target=time.sleep, args=(1000,)).start()  # not a daemon
            return self.torque(y, q_d, qd_d)


    class Mutates(Law):
        def step(self, y, q_d, qd_d, qdd_d, tau_prev):
            tau = self.torque(y, q_d, qd_d)
            for a in (y, q_d, qd_d, qdd_d, tau_prev):
                try:
                    a[...] = 1e9
                except ValueError:  # read-only
                    pass
            return tau

        def reset(self, y0, tau0):
            super().reset(y0, tau0)
            for a in (y0, tau0):
                try:
                    a[...] = 1e9
                except ValueError:
                    pass


    def make_law(n):
        open("called", "w").close()  # a marker: a function must never be called
        return Fine(n, 1e-3, 1.0, 1.0)
    '''
)

# a plug-in whose import leaves a marker and prints on fd 1: it must run only where a run needs it
MARKER = textwrap.dedent(
    """
    import os
    open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "imported"), "w").close()
    os.write(1, b"GARBAGE at import\\n")
    from hostile import Fine as Law
    """
)

SHORT = 'extends = "sim-one"\n[run]\nduration = 0.1\n[startup]\nhold = 0.0\n'
LIMIT = {"TDETSM_PLUGIN_TIME_LIMIT": "2"}  # s: Sleeps is stopped after this


@pytest.fixture(scope="module")
def here(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile")
    (folder / "hostile.py").write_text(HOSTILE)
    (folder / "marker.py").write_text(MARKER)
    (folder / "s.toml").write_text(SHORT)
    return folder


def _env(extra=None):
    return {**os.environ, **LIMIT, **(extra or {})}


def _run(here, *args, env=None, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "tdetsm_cli", *args],
        cwd=cwd or here,
        env=_env(env),
        capture_output=True,
        text=True,
        timeout=300,
    )


def _one_line(out):
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    return lines[0]


def test_1_commands_that_only_read_never_import_a_plugin(here, tmp_path):
    """view, plot, summarize, batch --dry-run and list: nothing of a plug-in they name runs."""
    for name in ("hostile.py", "marker.py", "s.toml"):
        (tmp_path / name).write_text((here / name).read_text())
    assert tdetsm("run", "s.toml", "--out", "r", cwd=tmp_path).returncode == 0
    meta = json.loads((tmp_path / "r" / "run.json").read_text())
    meta["resolved"]["control"]["controllers"] = ["marker.py:Law"]
    (tmp_path / "r" / "run.json").write_text(json.dumps(meta))
    (tmp_path / "evil.toml").write_text(SHORT + '[control]\ncontrollers = ["marker.py:Law"]\n')
    (tmp_path / "b.toml").write_text(
        '[batch]\nscenarios = ["evil.toml"]\ncontrollers = ["marker.py:Law"]\nseeds = 2\n'
    )
    said = [
        tdetsm("plot", "r", "-o", "p.png", cwd=tmp_path),
        tdetsm("view", "r", "-o", "v.html", cwd=tmp_path),
        tdetsm("batch", "b.toml", "--dry-run", cwd=tmp_path),
        tdetsm("list", cwd=tmp_path),
    ]
    assert [o.returncode for o in said] == [0, 0, 0, 0], [o.stderr for o in said]
    assert not (tmp_path / "imported").exists()
    # running it does import it (in a worker), and its fd 1 is not tdetsm's stdout
    out = _run(here, "compare", "evil.toml", "--json", cwd=tmp_path)
    assert out.returncode == 0 and (tmp_path / "imported").exists(), out.stderr
    assert json.loads(out.stdout)["rows"][0]["status"] == "ok"
    assert "GARBAGE at import" in out.stderr


def test_1_a_spec_naming_a_function_is_refused_before_anything_is_called(here, tmp_path):
    (tmp_path / "hostile.py").write_text(HOSTILE)
    (tmp_path / "evil.toml").write_text(
        SHORT + '[control]\ncontrollers = ["hostile.py:make_law"]\n'
    )
    out = tdetsm("compare", "evil.toml", cwd=tmp_path)
    assert out.returncode == 2 and "make_law in hostile.py is a function, not a class" in (
        _one_line(out)
    )
    assert (
        tdetsm("run", "sim-one", "--duration", "0.05", "--out", "r", cwd=tmp_path).returncode == 0
    )
    meta = json.loads((tmp_path / "r" / "run.json").read_text())
    for spec, says in (("hostile.py:make_law", "a function"), ("os:system", "not a class")):
        meta["controller"], meta["engine"] = spec, "auto"
        meta["resolved"]["control"]["options"] = {"command": "touch called"}
        (tmp_path / "r" / "run.json").write_text(json.dumps(meta))
        out = tdetsm("rerun", "r", cwd=tmp_path)
        assert out.returncode == 2 and says in out.stderr.strip().splitlines()[-1], out.stderr
    assert not (tmp_path / "called").exists()


FAILING = {
    "Raises": "RuntimeError: boom",
    "RaisesBase": "Custom: a BaseException of its own",
    "RaisesNoStr": "NoStr: (its message cannot be shown: str() raised ValueError)",
    "Exits": "SystemExit: 3",
    "OsExit": "its process exited with status 4",
    "Aborts": "its process was killed by SIGABRT",
    "Sleeps": "it ran longer than the time limit of 2 s (TDETSM_PLUGIN_TIME_LIMIT)",
    "Interrupts": "KeyboardInterrupt",
    "Recurses": "RecursionError",
    "ReturnsNone": "step returned a torque of shape ()",
}


def test_2_a_plugins_failure_is_its_row_and_every_other_row_completes(here):
    specs = ["tsm", "hostile.py:Fine", *(f"hostile.py:{k}" for k in FAILING)]
    out = _run(
        here, "compare", "s.toml", "--json", "--workers", "2", "--controllers", ",".join(specs)
    )
    assert out.returncode == 1
    line = _one_line(out)
    assert line.startswith(f"tdetsm: {len(FAILING)} runs failed; the first: ")
    rows = {r["controller"]: r for r in json.loads(out.stdout)["rows"]}
    assert rows["tsm"]["status"] == rows["hostile.py:Fine"]["status"] == "ok"
    for name, says in FAILING.items():
        row = rows[f"hostile.py:{name}"]
        assert row["status"] == "failed" and says in row["message"], (name, row["message"])
    # the table too: no traceback where a failed row has no time
    table = _run(here, "compare", "s.toml", "--controllers", "tsm,hostile.py:OsExit")
    assert table.returncode == 1 and "its process exited with status 4" in _one_line(table)
    assert "failed" in table.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["run", "s.toml", "-c", "hostile.py:OsExit", "--out", "saved"],
        ["sweep", "s.toml", "-c", "hostile.py:Aborts", "--gamma", "0.5,1"],
        ["tune", "s.toml", "-c", "hostile.py:Raises", "--budget", "8"],
        ["robustness", "s.toml", "--controllers", "tsm,hostile.py:RaisesNoStr", "--runs", "2"],
        ["bench", "s.toml", "-c", "hostile.py:Exits"],
        ["league", "s.toml", "-c", "hostile.py:RaisesBase", "--budget", "8"],
    ],
    ids=lambda a: a[0],
)
def test_2_every_command_says_a_failed_plugin_in_one_line_and_exits_1(here, tmp_path, args):
    for name in ("hostile.py", "s.toml"):
        (tmp_path / name).write_text((here / name).read_text())
    out = _run(here, *args, cwd=tmp_path)
    assert "Traceback" not in out.stderr, out.stderr
    # tune and league: the plug-in failed in every run of the search, the start included
    assert out.returncode == 1, out.stderr
    assert "failed" in out.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "saved").exists()  # run --out saves nothing of a failed run


def test_2_bench_takes_a_plugin(here):
    example = Path(__file__).parents[1] / "docs" / "examples" / "boundary_layer.py"
    out = _run(here, "bench", "s.toml", "-c", f"{example}:BoundaryLayerTDE", "--json")
    assert out.returncode == 0, out.stderr
    case = json.loads(out.stdout)["cases"][0]
    assert case["engine"] == "compiled-plant" and case["realtime_factor"] > 0


def test_2_a_worker_imports_the_installed_tdetsm_cli_not_one_in_the_folder(tmp_path):
    """The worker runs as python -P -m: a folder holding a tdetsm_cli of its own (a checkout,
    beside a non-editable install) is not put on its path, so the plug-in runs on the package
    the command itself imported.  (An editable install's finder comes before the path anyway:
    the test bites where the package is installed, as in CI.)"""
    example = Path(__file__).parents[1] / "docs" / "examples" / "boundary_layer.py"
    (tmp_path / "tdetsm_cli").mkdir()
    (tmp_path / "tdetsm_cli" / "__init__.py").write_text('raise ImportError("the wrong one")\n')
    out = tdetsm("compare", "sim-two", "--duration", "0.3", "--json",
                 "--controllers", f"tsm,{example}:BoundaryLayerTDE", cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert [r["status"] for r in json.loads(out.stdout)["rows"]] == ["ok", "ok"]


def test_3_a_batch_keeps_every_row_when_a_plugin_kills_its_process(here, tmp_path):
    for name in ("hostile.py", "s.toml"):
        (tmp_path / name).write_text((here / name).read_text())
    (tmp_path / "b.toml").write_text(
        '[batch]\nscenarios = ["s.toml"]\n'
        'controllers = ["tsm", "hostile.py:OsExit", "hostile.py:Aborts", "hostile.py:Fine"]\n'
        "seeds = 2\n"
    )
    out = _run(here, "batch", "b.toml", "--out", "res", "--workers", "1", cwd=tmp_path)
    assert out.returncode == 1 and "4 runs failed" in out.stderr.strip().splitlines()[-1]
    rows = list(csv.DictReader((tmp_path / "res" / "results.csv").open()))
    status = {(r["controller"], r["seed"]): (r["status"], r["reason"]) for r in rows}
    assert len(rows) == 8
    for seed in ("1", "2"):
        assert status[("tsm", seed)][0] == status[("hostile.py:Fine", seed)][0] == "finished"
        assert "exited with status 4" in status[("hostile.py:OsExit", seed)][1]
        assert "SIGABRT" in status[("hostile.py:Aborts", seed)][1]
    before = (tmp_path / "res" / "results.csv").read_bytes()
    again = _run(here, "batch", "b.toml", "--out", "res", "--json", cwd=tmp_path)
    assert json.loads(again.stdout)["ran"] == 0  # every row is done, with its outcome
    assert (tmp_path / "res" / "results.csv").read_bytes() == before


def test_4_a_plugin_that_writes_into_its_arguments_changes_nothing(here, monkeypatch):
    monkeypatch.chdir(here)
    sc = load_scenario(here / "s.toml")
    fine, mutates = simulate(sc, "hostile.py:Fine"), simulate(sc, "hostile.py:Mutates")
    for name in ("q", "tau", "error", "y", "q_des"):
        assert np.array_equal(getattr(fine, name), getattr(mutates, name)), name


NAMES = "[/] [bold red]x :thumbs_up: [link=file:///etc/passwd]click[/link]"


def test_5_every_name_is_printed_as_written(here, tmp_path):
    (tmp_path / "hostile.py").write_text(HOSTILE)
    (tmp_path / "[b]law.py").write_text(HOSTILE)
    top = f'extends = "sim-one"\nname = {json.dumps(NAMES)}\n'
    (tmp_path / "n.toml").write_text(SHORT.replace('extends = "sim-one"\n', top))
    wide = {"COLUMNS": "400"}
    outs = [
        _run(here, "run", "n.toml", "-c", "[b]law.py:Fine", cwd=tmp_path, env=wide),
        _run(
            here, "compare", "n.toml", "--controllers", "tsm,[b]law.py:Fine", cwd=tmp_path, env=wide
        ),
        _run(here, "sweep", "n.toml", "--gamma", "0.5,1", cwd=tmp_path, env=wide),
        _run(here, "robustness", "n.toml", "--runs", "2", cwd=tmp_path, env=wide),
    ]
    for out in outs:
        assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
        text = out.stdout
        assert "\x1b]8" not in text and "\U0001f44d" not in text
        assert "[/]" in text and ":thumbs_up:" in text and "[bold red]x" in text, text
    assert "[b]law.py:Fine" in outs[1].stdout or "Fine" in outs[1].stdout


def test_6_a_partly_failed_compare_writes_its_figure_and_json_then_exits_1(here, tmp_path):
    for name in ("hostile.py", "s.toml"):
        (tmp_path / name).write_text((here / name).read_text())
    out = _run(
        here,
        "compare",
        "s.toml",
        "--json",
        "--plot",
        "f.png",
        "--controllers",
        "tsm,hostile.py:Raises",
        cwd=tmp_path,
    )
    assert out.returncode == 1 and "1 run failed" in _one_line(out)
    assert json.loads(out.stdout)["plot"] and (tmp_path / "f.png").stat().st_size > 0
    sweep = _run(
        here, "sweep", "s.toml", "-c", "hostile.py:Raises", "--gamma", "0.5,1", cwd=tmp_path
    )
    assert sweep.returncode == 1 and "2 runs failed" in sweep.stderr.strip().splitlines()[-1]


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc to find the workers")
@pytest.mark.parametrize(
    "sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGKILL, -9)]
)
def test_7_a_signal_stops_the_command_and_leaves_no_worker(here, sig, status):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tdetsm_cli",
            "compare",
            "s.toml",
            "--workers",
            "2",
            "--controllers",
            "hostile.py:Sleeps,hostile.py:Sleeps",
        ],
        cwd=here,
        env=_env({"TDETSM_PLUGIN_TIME_LIMIT": "600"}),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    workers: list[int] = []
    deadline = time.monotonic() + 60
    while len(workers) < 2 and time.monotonic() < deadline:
        workers = _children(proc.pid)
        time.sleep(0.2)
    assert len(workers) >= 2, "the workers did not start"
    time.sleep(1.0)  # they are asleep in the plug-in now
    start = time.monotonic()
    proc.send_signal(sig)
    proc.wait(timeout=10)
    assert time.monotonic() - start < 2.0  # a second, and margin for a loaded machine
    assert proc.returncode == status
    time.sleep(0.5)  # a worker of a killed command dies with it (PR_SET_PDEATHSIG)
    assert not [w for w in workers if _alive(w)]


def test_7_a_plugins_thread_does_not_keep_tdetsm_alive(here):
    start = time.monotonic()
    out = _run(here, "run", "s.toml", "-c", "hostile.py:Threads")
    assert out.returncode == 0 and time.monotonic() - start < 60, out.stderr


def test_8_what_a_plugin_writes_to_fd_1_never_reaches_stdout(here):
    out = _run(here, "compare", "s.toml", "--json", "--controllers", "tsm,hostile.py:PrintsFd1")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)["rows"]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert out.stderr.count("GARBAGE") == 3 and "GARBAGE" not in out.stdout


def test_8_two_plugins_with_one_class_name_are_labelled_by_their_specs(here, tmp_path):
    (tmp_path / "a.py").write_text(HOSTILE)
    (tmp_path / "b.py").write_text(HOSTILE)
    (tmp_path / "s.toml").write_text(SHORT)
    out = _run(
        here,
        "compare",
        "s.toml",
        "--json",
        "--controllers",
        "a.py:Fine,b.py:Fine,tsm",
        cwd=tmp_path,
    )
    labels = [r["label"] for r in json.loads(out.stdout)["rows"]]
    assert labels == ["a.py:Fine", "b.py:Fine", "proposed (13)"], labels


def test_8_a_results_row_edited_with_its_run_id_kept_is_done_again(tmp_path):
    (tmp_path / "b.toml").write_text(
        '[batch]\nscenarios = ["sim-one"]\ncontrollers = ["hsia", "tsm"]\nseeds = 1\n'
        '[batch.set]\n"run.duration" = 0.05\n"startup.hold" = 0.0\n'
    )
    assert tdetsm("batch", "b.toml", "--out", "res", cwd=tmp_path).returncode == 0
    path = tmp_path / "res" / "results.csv"
    rows = list(csv.DictReader(path.open()))
    text = path.read_text().replace(
        f"{rows[0]['run_id']},sim-one,hsia,", f"{rows[0]['run_id']},sim-one,jin,"
    )
    path.write_text(text)
    again = tdetsm("batch", "b.toml", "--out", "res", "--json", cwd=tmp_path)
    assert again.returncode == 0 and json.loads(again.stdout)["ran"] == 1
    assert "controller is not its run's" in again.stderr
    assert [r["controller"] for r in csv.DictReader(path.open())] == ["tsm", "hsia"]


def test_8_the_drive_tables_unknown_key_message_names_damping(tmp_path):
    (tmp_path / "d.toml").write_text(
        'extends = "scara-circle"\n[drive]\nstiffness = 1e4\nmotor_inertia = 1e-4\nfoo = 1\n'
    )
    out = tdetsm("run", "d.toml", cwd=tmp_path)
    assert out.returncode == 2 and "damping" in _one_line(out) and "drive.foo" in out.stderr


def test_8_the_mesh_loaders_note_is_one_line_that_keeps_its_reason():
    from tdetsm_cli.model.linkgeometry import _reason

    said = _reason(ValueError("while parsing\\n" + "context " * 60 + "\nthe mesh is gone"))
    assert "\n" not in said and "\\n" not in said and said.endswith("the mesh is gone")
    assert len(said) <= 203


def test_8_run_out_says_when_it_replaces_a_saved_run(tmp_path):
    args = ("run", "sim-one", "--duration", "0.05", "--out", "r")
    first, second = tdetsm(*args, cwd=tmp_path), tdetsm(*args, cwd=tmp_path)
    assert first.returncode == second.returncode == 0
    assert "replaces" not in first.stdout and "replaces the run saved there before" in second.stdout


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes a read-only file")
def test_8_a_read_only_results_file_is_refused_before_batch_json_is_rewritten(tmp_path):
    (tmp_path / "b.toml").write_text(
        '[batch]\nscenarios = ["sim-one"]\ncontrollers = ["hsia"]\nseeds = 1\n'
        '[batch.set]\n"run.duration" = 0.05\n"startup.hold" = 0.0\n'
    )
    assert tdetsm("batch", "b.toml", "--out", "res", cwd=tmp_path).returncode == 0
    marked = (tmp_path / "res" / "batch.json").read_bytes() + b"\n"  # rewriting drops it
    (tmp_path / "res" / "batch.json").write_bytes(marked)
    (tmp_path / "res" / "results.csv").chmod(0o444)
    out = tdetsm("batch", "b.toml", "--out", "res", cwd=tmp_path)
    assert out.returncode == 2 and "read-only" in _one_line(out)
    assert (tmp_path / "res" / "batch.json").read_bytes() == marked


def test_5_joint_names_and_results_cells_are_printed_as_written(here, tmp_path):
    urdf = (Path(__file__).parents[1] / "urdf" / "single_arm.urdf").read_text()
    (tmp_path / "arm.urdf").write_text(urdf.replace('"theta"', json.dumps(NAMES)))
    (tmp_path / "[bold red]x.py").write_text(HOSTILE)
    (tmp_path / "j.toml").write_text(SHORT + '[robot]\nurdf = "arm.urdf"\n')
    (tmp_path / "b.toml").write_text(
        '[batch]\nscenarios = ["j.toml"]\ncontrollers = ["tsm", "[bold red]x.py:Fine"]\nseeds = 1\n'
    )
    wide = {"COLUMNS": "400"}
    outs = [
        _run(here, "compare", "j.toml", cwd=tmp_path, env=wide),
        _run(here, "batch", "b.toml", "--out", "res", cwd=tmp_path, env=wide),
        _run(here, "summarize", "res", cwd=tmp_path, env=wide),
    ]
    for out in outs:
        assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
        assert "\x1b]8" not in out.stdout and "\U0001f44d" not in out.stdout
    assert "[/]" in outs[0].stdout and ":thumbs_up:" in outs[0].stdout  # the joint's name
    assert "[bold red]x.py:Fine" in outs[2].stdout  # the controller cell of results.csv


def test_a_pooled_worker_outlives_the_thread_that_asked_for_it(here, monkeypatch):
    """A worker dies with the thread that started it (PR_SET_PDEATHSIG is per thread): every
    worker is started from one long-lived thread, so one started for a batch on two workers
    serves the next batch too, not killed when the first batch's threads end."""
    from tdetsm_cli.loop.engines import simulate_batch

    monkeypatch.chdir(here)
    sc = load_scenario(here / "s.toml")
    cases = [(sc, "hostile.py:Fine", None)] * 4
    for _ in range(3):
        out = simulate_batch(cases, threads=2)
        assert all(not isinstance(o, Exception) for o in out), out
