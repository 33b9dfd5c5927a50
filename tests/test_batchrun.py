"""Batch files, the results file and its resume, saved runs, summaries (issue: batch runs)."""

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_cli import ENV, tdetsm
from textedit import replaced

from tdetsm_cli.errors import UserInputError
from tdetsm_cli.results.batchfile import load_batch
from tdetsm_cli.results.summary import summarize

ISSUE_EXAMPLE = """
[batch]
scenario = "puma"
controllers = ["hsia", "jin", "tsm"]
seeds = [1, 2, 3]

[batch.grid]
gamma = [0.2, 0.4, 0.6]
beta = [10.0, 40.0]
"""

SMALL = """
[batch]
scenario = "sim-two"
controllers = ["hsia", "tsm"]
seeds = [1, 2]

[batch.set]
duration = 0.6
hold = 0.2

[batch.grid]
gamma = [0.3, 0.6]
"""


def write(tmp_path, text, name="study.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def rows_of(folder):
    with open(Path(folder) / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def strip_wall(rows):
    return sorted(
        ({k: v for k, v in r.items() if k != "wall_s"} for r in rows), key=lambda r: r["run_id"]
    )


def test_the_issue_example_is_54_runs(tmp_path):
    b = load_batch(write(tmp_path, ISSUE_EXAMPLE))
    assert len(b.runs) == 54 and b.params == ["gamma", "beta"]
    assert len({r.run_id for r in b.runs}) == 54  # every run has its own identity
    out = tdetsm("batch", str(tmp_path / "study.toml"), "--dry-run", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert rep["count"] == 54
    # Hsia's law ignores gamma and beta but keeps its rows (documented: not collapsed)
    assert sum(r["controller"] == "hsia" for r in rep["runs"]) == 18
    text = tdetsm("batch", str(tmp_path / "study.toml"), "--dry-run", cwd=tmp_path).stdout
    assert "54 runs = 1 scenario(s) x 3 controller(s) x 6 parameter point(s) x 3 seed(s)" in text


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[batch]\nscenario = 'puma'\ncolour = 'red'\n", "batch.colour: unknown key"),
        ("[batch]\nscenario = 'puma'\nseeds = 'many'\n", "batch.seeds: must be"),
        (
            "[batch]\nscenario = 'puma'\n[batch.grid]\ngamma = []\n",
            "batch.grid.gamma: must be a non-empty list",
        ),
        ("[batch]\nscenario = 'no-such-scenario'\n", "batch.scenario"),
        ("[batch]\nscenario = 'puma'\ncontrollers = ['pidd']\n", "unknown controller 'pidd'"),
        ("[batch]\nscenario = 'puma'\n[batch.grid]\ngamma = [0.4, 2.0]\n", "control.gamma"),
        (
            "[batch]\nscenario = 'puma'\n[batch.random]\npayload = { triangular = [0, 1] }\n",
            "batch.random.payload",
        ),
        (
            "[batch]\nscenario = 'puma'\n[batch.grid]\nwhatever = [1]\n",
            "batch.grid.whatever: not a scenario key",
        ),
        ("[batch\n", "not valid TOML"),
    ],
)
def test_bad_batch_files_are_refused_with_file_and_key(tmp_path, text, needle):
    path = write(tmp_path, text)
    with pytest.raises(UserInputError, match=needle.replace("(", r"\(").replace("[", r"\[")):
        load_batch(path)
    out = tdetsm("batch", str(path), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.startswith(f"tdetsm: error: {path}") and len(out.stderr.splitlines()) == 1
    assert not (tmp_path / "out").exists()  # nothing runs, nothing is written


def test_random_draws_are_per_seed_and_shared_by_controllers(tmp_path):
    text = """
[batch]
scenario = "puma"
controllers = ["hsia", "tsm"]
seeds = 40
[batch.random]
payload = { uniform = [0.0, 3.0] }
"friction.coulomb" = { scale = [0.8, 1.2] }
"""
    b = load_batch(write(tmp_path, text))
    base = np.array([5.068, 12.39, 7.925])  # scenarios/puma.toml
    by_seed = {}
    for r in b.runs:
        p = r.params
        assert 0.0 <= p["payload"] <= 3.0
        ratio = np.array(p["friction.coulomb"]) / base
        assert np.all((ratio >= 0.8) & (ratio <= 1.2))
        by_seed.setdefault(r.seed, []).append((p["payload"], tuple(p["friction.coulomb"])))
        assert r.overrides["robot.payload"] == p["payload"] and r.overrides["run.seed"] == r.seed
    for draws in by_seed.values():  # the same plant for both controllers of a seed
        assert len(set(draws)) == 1
    payloads = [d[0][0] for d in by_seed.values()]
    assert len(set(payloads)) == 40  # and another plant for every seed
    again = load_batch(tmp_path / "study.toml")
    assert [r.params for r in again.runs] == [r.params for r in b.runs]  # reproducible


def test_batch_writes_rows_and_a_rerun_skips_them(tmp_path):
    path = write(tmp_path, SMALL)
    out = tdetsm("batch", str(path), "--out", str(tmp_path / "res"), "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    rows = rows_of(tmp_path / "res")
    assert len(rows) == 8 and all(r["status"] == "finished" for r in rows)
    assert {"rms_q1_rad", "max_q2_rad", "tau_rms_q1_Nm", "saturated_q2", "gamma"} <= set(rows[0])
    rep = json.loads(out.stdout)
    assert rep["ran"] == 8 and len(rep["groups"]) == 4  # (controller, gamma) pairs over 2 seeds
    again = tdetsm("batch", str(path), "--out", str(tmp_path / "res"), "--json", cwd=tmp_path)
    assert json.loads(again.stdout)["ran"] == 0 and rows_of(tmp_path / "res") == rows
    # the summary's mean is the mean of the rows
    g = next(
        g
        for g in summarize(tmp_path / "res")["groups"]
        if g["controller"] == "tsm" and g["gamma"] == 0.6
    )
    vals = [
        float(r["rms_q1_rad"]) * 1e3 * 180 / np.pi
        for r in rows
        if r["controller"] == "tsm" and r["gamma"] == "0.6"
    ]
    assert g["rms"]["q1"]["mean"] == pytest.approx(np.mean(vals), rel=1e-12)
    assert g["runs"] == 2 and g["rms"]["q1"]["std"] > 0  # sim-two's noise differs by seed


def test_summarize_by_a_parameter_as_csv_and_json(tmp_path):
    folder = tmp_path / "res"
    assert (
        tdetsm("batch", str(write(tmp_path, SMALL)), "--out", str(folder), cwd=tmp_path).returncode
        == 0
    )
    out = tdetsm("summarize", str(folder), "--by", "gamma", "--csv", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    table = list(csv.DictReader(out.stdout.splitlines()))
    assert [(r["controller"], r["gamma"], r["runs"]) for r in table] == [
        ("hsia", "0.3", "2"),
        ("hsia", "0.6", "2"),
        ("tsm", "0.3", "2"),
        ("tsm", "0.6", "2"),
    ]
    assert {"q1_mean", "q1_std", "q2_mean", "q2_std", "unit"} <= set(table[0])
    rep = json.loads(
        tdetsm("summarize", str(folder), "--by", "seed", "--json", cwd=tmp_path).stdout
    )
    assert rep["group_by"] == ["scenario", "controller", "seed"] and len(rep["groups"]) == 4
    bad = tdetsm("summarize", str(folder), "--by", "colour", cwd=tmp_path)
    assert bad.returncode == 2 and "--by colour" in bad.stderr


def test_a_killed_batch_resumes_without_losing_or_repeating_a_run(tmp_path):
    """Kill -9 in the middle of a batch: every row on disk is whole; the rerun finishes the
    rest, and the file equals that of an uninterrupted batch, row for row."""
    text = """
[batch]
scenario = "puma"
controllers = ["tsm"]
seeds = [1]
[batch.grid]
gamma = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
beta = [5.0, 10.0, 20.0]
"""
    path = write(tmp_path, text)
    exe = Path(sys.executable).with_name("tdetsm")
    folder = tmp_path / "killed"
    proc = subprocess.Popen(
        [str(exe), "batch", str(path), "--out", str(folder), "--workers", "1"],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    results = folder / "results.csv"
    deadline = time.time() + 120
    while time.time() < deadline:
        if results.exists() and results.read_text().count("\n") >= 6:  # header + 5 rows
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    partial = results.read_text()
    assert 5 <= partial.count("\n") - 1 < 30, "the kill came too late to test anything"
    for line in partial.splitlines()[1:]:
        assert line.count(",") == partial.splitlines()[0].count(",")  # whole rows only
    done = tdetsm("batch", str(path), "--out", str(folder), "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["skipped"] == partial.count("\n") - 1
    clean = tdetsm("batch", str(path), "--out", str(tmp_path / "clean"), cwd=tmp_path)
    assert clean.returncode == 0, clean.stderr
    assert strip_wall(rows_of(folder)) == strip_wall(rows_of(tmp_path / "clean"))
    assert len(rows_of(folder)) == 30


def test_a_half_written_row_is_dropped_and_redone(tmp_path):
    path = write(tmp_path, SMALL)
    folder = tmp_path / "res"
    assert tdetsm("batch", str(path), "--out", str(folder), cwd=tmp_path).returncode == 0
    full = (folder / "results.csv").read_text()
    lines = full.splitlines(keepends=True)
    # as a kill in the middle of a write leaves it: 5 whole rows, then half of the 6th
    (folder / "results.csv").write_text("".join(lines[:6]) + lines[6][:25])
    assert tdetsm("batch", str(path), "--out", str(folder), cwd=tmp_path).returncode == 0
    assert strip_wall(rows_of(folder)) == strip_wall(list(csv.DictReader(full.splitlines())))


def test_a_grid_over_robots_gets_every_robots_columns(tmp_path):
    """The header comes from every run's scenario, not the file's default robot."""
    text = """
[batch]
scenario = "track"
controllers = ["tsm"]
[batch.set]
duration = 0.3
hold = 0.1
[batch.grid]
"robot.urdf" = ["planar_2dof", "puma3"]
"""
    folder = tmp_path / "res"
    out = tdetsm("batch", str(write(tmp_path, text)), "--out", str(folder), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    two, three = rows_of(folder)
    assert two["rms_q3_rad"] == "" and float(three["rms_q3_rad"]) > 0
    assert float(three["tau_rms_q3_Nm"]) > 0


def test_failed_runs_are_recorded_and_the_batch_goes_on(tmp_path):
    text = """
[batch]
scenario = "sim-two"
controllers = ["hsia"]
[batch.set]
duration = 1.0
hold = 0.2
[batch.grid]
"actuator.torque_limit" = [[20.0, 9.0], [200.0, 90.0]]
"""
    folder = tmp_path / "res"
    out = tdetsm("batch", str(write(tmp_path, text)), "--out", str(folder), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    weak, strong = rows_of(folder)
    assert weak["status"] == "failed" and "diverged at t =" in weak["reason"]
    assert strong["status"] == "finished" and float(strong["rms_q1_rad"]) > 0


def test_another_batch_in_the_same_folder_is_refused_and_fresh_keeps_a_backup(tmp_path):
    folder = tmp_path / "res"
    assert (
        tdetsm("batch", str(write(tmp_path, SMALL)), "--out", str(folder), cwd=tmp_path).returncode
        == 0
    )
    before = (folder / "results.csv").read_text()
    other = write(tmp_path, replaced(SMALL, ("[0.3, 0.6]", "[0.3, 0.7]")), "other.toml")
    out = tdetsm("batch", str(other), "--out", str(folder), cwd=tmp_path)
    assert out.returncode == 2 and "holds the results of another batch" in out.stderr
    assert (folder / "results.csv").read_text() == before  # untouched
    out = tdetsm("batch", str(other), "--out", str(folder), "--fresh", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (folder / "results.csv.bak").read_text() == before
    assert {r["gamma"] for r in rows_of(folder)} == {"0.3", "0.7"}


def test_saved_run_is_plain_numpy_and_reruns_bit_for_bit(tmp_path):
    folder = tmp_path / "run1"
    out = tdetsm(
        "run", "sim-two", "--duration", "0.5", "--gamma", "0.6", "--out", str(folder), cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    with np.load(folder / "run.npz") as data:  # numpy alone reads it
        assert data["q"].shape == data["q_des"].shape == (1501, 2)
        assert list(data["joint_names"]) == ["q1", "q2"]
        np.testing.assert_array_equal(data["error"], data["q_des"] - data["q"])
    meta = json.loads((folder / "run.json").read_text())
    assert meta["controller"] == "tsm" and meta["overrides"]["control.gamma"] == 0.6
    assert meta["resolved"]["control"]["gamma"] == 0.6 and meta["versions"]["pin"]
    with open(folder / "summary.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["status"] == "finished"
    again = tdetsm("rerun", str(folder), cwd=tmp_path)
    assert again.returncode == 0 and "identical, bit for bit" in again.stdout


def test_save_series_writes_a_folder_per_run(tmp_path):
    path = write(tmp_path, replaced(SMALL, ("seeds = [1, 2]", "seeds = [1]\nsave_series = true")))
    folder = tmp_path / "res"
    assert tdetsm("batch", str(path), "--out", str(folder), cwd=tmp_path).returncode == 0
    rows = rows_of(folder)
    for r in rows:
        with np.load(folder / "runs" / r["run_id"] / "run.npz") as data:
            rms = np.sqrt(np.mean(data["error"][data["t"] >= -1e-12] ** 2, axis=0))
        assert rms[0] == float(r["rms_q1_rad"])


def test_dask_local_cluster_gives_the_local_rows(tmp_path):
    pytest.importorskip("distributed")
    path = write(tmp_path, SMALL)
    local = tdetsm(
        "batch", str(path), "--out", str(tmp_path / "local"), "--workers", "2", cwd=tmp_path
    )
    assert local.returncode == 0, local.stderr
    dask = tdetsm(
        "batch",
        str(path),
        "--out",
        str(tmp_path / "dask"),
        "--executor",
        "dask-local",
        "--workers",
        "2",
        cwd=tmp_path,
    )
    assert dask.returncode == 0, dask.stderr
    assert strip_wall(rows_of(tmp_path / "dask")) == strip_wall(rows_of(tmp_path / "local"))
    bad = tdetsm("batch", str(path), "--executor", "ray://x", cwd=tmp_path)
    assert bad.returncode == 2 and "--executor" in bad.stderr


def test_a_full_disk_during_a_batch_names_results_csv_and_a_rerun_resumes(tmp_path, monkeypatch):
    """ENOSPC from the row's fsync (after two rows are on disk): one line naming
    results.csv, exit 2; running the batch again does the rest, and every run is there once."""
    import errno
    import os

    import tdetsm_cli.results.store as store

    path = write(tmp_path, SMALL)
    res = tmp_path / "res"
    real_fsync, rows_synced = os.fsync, []

    def fsync(fd):
        if str(Path(f"/proc/self/fd/{fd}").readlink()).endswith("results.csv"):
            rows_synced.append(fd)
            if len(rows_synced) > 3:  # the header and two rows
                raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(store.os, "fsync", fsync)
    out = tdetsm("batch", str(path), "--out", str(res), "--workers", "1", cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip() == f"tdetsm: error: {res / 'results.csv'}: No space left on device"
    monkeypatch.setattr(store.os, "fsync", real_fsync)
    again = tdetsm("batch", str(path), "--out", str(res), cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    rows = rows_of(res)
    assert len(rows) == 8 and len({r["run_id"] for r in rows}) == 8
