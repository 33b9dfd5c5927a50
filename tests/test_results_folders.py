"""Saved runs and results folders that cannot crash a reader, and one writer per folder.

A generated corpus of damaged folders (from one real saved run and one real batch folder,
made once per module with the CLI): files cut at several offsets, each required field of
run.json and batch.json dropped or of the wrong type, each required array of run.npz dropped,
misshapen or of the wrong type, bytes that are not UTF-8, bad cells, missing columns, torn
rows.  Each goes through ``rerun``, ``plot`` and ``summarize`` (and ``batch``, the writer,
where it must refuse): exit status 2, one line on stderr that begins "tdetsm: error:", no
traceback, nothing on stdout, and the folder byte for byte as it was.

Then the writer: a second ``tdetsm batch`` on a folder another one is writing is refused
(naming the folder and the pid); the lock of a killed batch is taken over; torn rows that end
in a newline are removed on resume; a Dask batch whose only worker is killed stops after
``--worker-timeout`` with exit status 1, its rows kept, and a rerun resumes.
"""

import contextlib
import csv
import io
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from test_batchrun import rows_of, strip_wall
from test_cli import ENV, tdetsm

from tdetsm_cli.results.saved import ADDED, SERIES

TINY = """
[batch]
scenario = "sim-two"
controllers = ["hsia", "tsm"]
seeds = [1, 2]
[batch.set]
duration = 0.2
hold = 0.1
[batch.grid]
gamma = [0.3, 0.6]
"""
# the header of TINY's results.csv (checked against the real one in the fixture)
HEADER = [
    "run_id",
    "scenario",
    "controller",
    "seed",
    "duration",
    "hold",
    "gamma",
    "status",
    "reason",
    "report_unit",
    "rms_q1_rad",
    "max_q1_rad",
    "rms_q2_rad",
    "max_q2_rad",
    "tau_rms_q1_Nm",
    "tau_rms_q2_Nm",
    "saturated_q1",
    "saturated_q2",
    "wall_s",
]
RUN_FIELDS = (
    "scenario",
    "scenario_file",
    "overrides",
    "controller",
    "seed",
    "params",
    "run_id",
    "unit",
    "space",
    "columns",
    "joints",
    "resolved",
    "engine",
    "workers",
    "versions",
)
ARRAYS = (*SERIES, "joint_names", "columns")
EXE = Path(sys.executable).with_name("tdetsm")


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A real saved run (sim-two, 0.2 s) and a real batch folder (TINY, 8 runs)."""
    tmp = tmp_path_factory.mktemp("base")
    out = tdetsm("run", "sim-two", "--duration", "0.2", "--out", str(tmp / "run"), cwd=tmp)
    assert out.returncode == 0, out.stderr
    (tmp / "tiny.toml").write_text(TINY)
    out = tdetsm("batch", str(tmp / "tiny.toml"), "--out", str(tmp / "batch"), cwd=tmp)
    assert out.returncode == 0, out.stderr
    with open(tmp / "batch" / "results.csv", newline="") as fh:
        assert next(csv.reader(fh)) == HEADER
    assert sorted(p.name for p in (tmp / "batch").iterdir()) == ["batch.json", "results.csv"]
    return tmp


def snapshot(folder: Path) -> dict:
    """Every file's bytes (a named pipe: its kind, unread)."""
    return {
        str(p.relative_to(folder)): p.read_bytes() if p.is_file() else p.stat().st_mode
        for p in folder.rglob("*")
    }


def assert_refused(out, what=""):
    assert out.returncode == 2, (out.returncode, out.stdout[-300:], out.stderr[-2000:])
    assert "Traceback" not in out.stderr and out.stdout == ""
    lines = out.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("tdetsm: error:"), out.stderr
    assert what in lines[0], (what, lines[0])


# -- damage -----------------------------------------------------------------------------------


def cut(name, at):
    """The file cut at byte ``at`` (a fraction of its size, or from its end when < 0)."""

    def damage(folder):
        p = folder / name
        data = p.read_bytes()
        n = int(len(data) * at) if isinstance(at, float) else at if at >= 0 else len(data) + at
        p.write_bytes(data[:n])

    return damage


def insert(name, at, junk=b"\xff\xfe"):
    """Bytes that are not UTF-8 put in the file at ``at`` (a fraction of its size)."""

    def damage(folder):
        p = folder / name
        data = p.read_bytes()
        n = int(len(data) * at)
        p.write_bytes(data[:n] + junk + data[n:])

    return damage


def edit_json(name, change):
    def damage(folder):
        p = folder / name
        doc = json.loads(p.read_text())
        doc = change(doc)
        p.write_text(json.dumps(doc))

    return damage


def drop(key):
    def change(doc):
        del doc[key]
        return doc

    return change


def put(path, value):
    """Set a (dotted, list indices as numbers) path of a JSON document."""

    def change(doc):
        *parents, last = path.split(".")
        node = doc
        for k in parents:
            node = node[int(k)] if isinstance(node, list) else node[k]
        node[int(last) if isinstance(node, list) else last] = value
        return doc

    return change


def whole(value):
    return lambda doc: value


def edit_npz(change):
    def damage(folder):
        p = folder / "run.npz"
        with np.load(p) as data:
            arrays = {k: data[k] for k in data.files}
        change(arrays)
        np.savez_compressed(p, **arrays)

    return damage


def without_array(name):
    return edit_npz(lambda a: a.pop(name))


def reshape(name):
    def change(a):
        x = a[name]
        a[name] = x[:-1] if x.ndim == 1 else x[:, :-1]

    return edit_npz(change)


def retype(name, value):
    def change(a):
        a[name] = value(a[name])

    return edit_npz(change)


def flip_member(member):
    """Bytes flipped in the middle of one member's compressed data."""

    def damage(folder):
        p = folder / "run.npz"
        data = bytearray(p.read_bytes())
        with zipfile.ZipFile(p) as zf:
            info = zf.getinfo(member)
        at = info.header_offset
        n, e = (
            int.from_bytes(data[at + 26 : at + 28], "little"),
            int.from_bytes(data[at + 28 : at + 30], "little"),
        )
        start = at + 30 + n + e + info.compress_size // 2
        for i in range(start, start + 8):
            data[i] ^= 0xFF
        p.write_bytes(bytes(data))

    return damage


def lying_header(folder):
    """q.npy's header claims 10**9 rows; its bytes hold the real ones."""
    p = folder / "run.npz"
    with zipfile.ZipFile(p) as zf:
        members = {i.filename: zf.read(i) for i in zf.infolist()}
    with np.load(p) as data:
        q = data["q"]
    buf = io.BytesIO()
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**9, q.shape[1])}
    np.lib.format.write_array_header_1_0(buf, header)
    members["q.npy"] = buf.getvalue() + q.tobytes()
    with zipfile.ZipFile(p, "w") as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)


def remove(name):
    return lambda folder: (folder / name).unlink()


def fifo(name):
    """The file replaced by a named pipe (a reader that opened it would wait forever)."""

    def damage(folder):
        (folder / name).unlink()
        os.mkfifo(folder / name)

    return damage


def deep_params(folder):
    p = folder / "run.json"
    text = p.read_text().replace('"params": {}', '"params": ' + "[" * 100000 + "]" * 100000)
    p.write_text(text)


def edit_csv(change):
    def damage(folder):
        p = folder / "results.csv"
        with open(p, newline="") as fh:
            table = list(csv.reader(fh))
        table = change(table)
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(table)
        p.write_text(buf.getvalue())

    return damage


def cell(column, value, row=2):
    def change(table):
        table[row][HEADER.index(column)] = value
        return table

    return edit_csv(change)


def without_column(column):
    i = HEADER.index(column)
    return edit_csv(lambda table: [r[:i] + r[i + 1 :] for r in table])


def raw_line(line, text):
    """Line ``line`` (1 is the header) of results.csv replaced by ``text`` (its newline kept)."""

    def damage(folder):
        p = folder / "results.csv"
        lines = p.read_text().splitlines(keepends=True)
        lines[line - 1] = text + "\n"
        p.write_text("".join(lines))

    return damage


def add_line(text, at=None):
    def damage(folder):
        p = folder / "results.csv"
        lines = p.read_text().splitlines(keepends=True)
        lines.insert(len(lines) if at is None else at, text + "\n")
        p.write_text("".join(lines))

    return damage


def row_text(folder, line):
    return (folder / "results.csv").read_text().splitlines()[line - 1]


def duplicate_row(folder):
    add_line(row_text(folder, 3))(folder)


def torn_with_newline(folder):
    raw_line(4, row_text(folder, 4)[:40])(folder)


def too_many_fields(folder):
    raw_line(4, row_text(folder, 4) + ",1.0")(folder)


def open_quote(folder):
    raw_line(4, row_text(folder, 4).replace("sim-two", '"sim-two', 1))(folder)


def unknown_column(table):
    return [[*r[:-1], "colour" if i == 0 else "red", r[-1]] for i, r in enumerate(table)]


def an_extra_run(folder):
    add_line(row_text(folder, 3).replace(row_text(folder, 3).split(",")[0], "ffffffffffff", 1))(
        folder
    )


# -- the corpus ---------------------------------------------------------------------------------

POOL = (None, True, -1, 2.5, "", "x", [], {}, [1], 2**70)
VALID = {  # values of the pool that are right for a field (its semantics are tested apart)
    "scenario": ("x",),
    "scenario_file": ("x",),
    "run_id": ("x",),
    "controller": ("x",),  # a name: checked when rerun resolves it (below)
    "overrides": ({},),
    "params": ({},),
    "engine": (None,),
    "workers": (None, ""),  # "" : a result that never said where it ran
}


def _saved_run_cases():
    cases = []
    for at in (0, 1, 4, 30, 0.25, 0.5, 0.9, -22, -1):
        cases.append((f"npz-cut-{at}", cut("run.npz", at)))
    for at in (0, 1, 0.5, -2):
        cases.append((f"json-cut-{at}", cut("run.json", at)))
    for field in RUN_FIELDS:
        if field not in ("engine", "workers"):  # where it ran: may be left out (null)
            cases.append((f"json-no-{field}", edit_json("run.json", drop(field))))
        for v in POOL:
            if not any(v == ok and type(v) is type(ok) for ok in VALID.get(field, ())):
                cases.append(
                    (f"json-{field}={json.dumps(v)}", edit_json("run.json", put(field, v)))
                )
    for name, value in (
        ("seed", 7),  # not the resolved scenario's
        ("unit", "deg"),
        ("unit", "mm"),
        ("space", "cartesian"),
        ("columns", ["q1", "q3"]),
        ("joints", ["q2", "q1"]),
        ("engine", "warp"),
        ("workers", "gpu"),
        ("versions", {"numpy": 2}),
        ("versions", {"python": "3.11.2", "tdetsm": "0.1.0", "pin": None}),  # one missing
        ("versions", {"python": None, "tdetsm": "0.1.0", "pin": None, "numpy": None}),
        ("params", {"gamma": {"a": 1}}),
        ("params", {"gamma": [[1]]}),
        ("overrides", {"gamma": 0.5}),  # not a dotted key
        ("overrides", {"control.": 0.5}),
        ("scenario_file", "a\u0000b"),
        ("scenario_file", "x" * 5000),
        ("resolved.run.duration", 1e9),  # refused before the scenario is built
        ("resolved.run.duration", 0.3),
        ("resolved.run.duration", "x"),
        ("resolved.control.period", 1e-12),
        ("resolved.control.period", 1e308),
        ("resolved.startup.hold", -1.0),
        ("resolved.control.gamma", "x"),
        ("resolved.paper.order.0", []),
        ("resolved.robot.urdf", "no-such-robot"),
        ("resolved.robot", 5),
    ):
        cases.append((f"json-{name}={json.dumps(value)}", edit_json("run.json", put(name, value))))
    for doc in ([], None, "x", 1, True):
        cases.append((f"json-is-{json.dumps(doc)}", edit_json("run.json", whole(doc))))
    for at in (0.0, 0.5, 0.97):
        cases.append((f"json-not-utf8-{at}", insert("run.json", at)))
    cases.append(("json-nested-too-deep", deep_params))
    for name in ARRAYS:
        if name != ADDED:  # a run saved before K was logged still reads (below)
            cases.append((f"npz-no-{name}", without_array(name)))
        cases.append((f"npz-shape-{name}", reshape(name)))
    for name in (*SERIES[:-2], "error"):
        cases.append((f"npz-int-{name}", retype(name, lambda x: np.nan_to_num(x).astype(np.int32))))
    for name, value in (
        ("saturated", lambda x: x.astype(float)),
        ("joint_names", lambda x: np.arange(len(x))),
        ("columns", lambda x: np.array(["X", "Y"])),
        ("t", lambda x: x[::-1].copy()),
        ("t", lambda x: np.where(np.arange(len(x)) == 5, np.nan, x)),
        ("t", lambda x: x + 1e-9),
        ("q", lambda x: x.astype(object)),
        ("q", lambda x: x[None]),
        *(  # a finished run's state, reference and torques are numbers (view's JSON needs it)
            (name, lambda x: np.where(np.arange(len(x))[:, None] == 3, np.inf, x))
            for name in ("q", "q_des", "tau", "error")
        ),
    ):
        cases.append((f"npz-bad-{name}-{len(cases)}", retype(name, value)))
    for member in ("q.npy", "t.npy", "columns.npy"):
        cases.append((f"npz-flipped-{member}", flip_member(member)))
    cases.append(("npz-lying-header", lying_header))
    cases.append(("no-run.json", remove("run.json")))
    cases.append(("no-run.npz", remove("run.npz")))
    cases.append(("fifo-run.json", fifo("run.json")))
    cases.append(("fifo-run.npz", fifo("run.npz")))
    return cases


# which commands read a results folder: the reader's refusal, and whether the writer refuses
# too (it repairs torn rows instead: those are tested below)
def _results_cases():
    cases = []  # (id, damage, writer refuses)
    for at in (0, 1, 10, len(",".join(HEADER))):
        cases.append((f"csv-cut-{at}", cut("results.csv", at), False))
    for at in (0, 1, 0.5):
        cases.append((f"meta-cut-{at}", cut("batch.json", at), True))
    for doc in ([], None, "x"):
        cases.append((f"meta-is-{json.dumps(doc)}", edit_json("batch.json", whole(doc)), True))
    for key in ("batch_file", "digest", "runs"):
        cases.append((f"meta-no-{key}", edit_json("batch.json", drop(key)), True))
    for key, value, writer in (
        ("runs", "8", True),
        ("runs", -1, True),
        ("runs", True, True),
        ("runs", 1.5, True),
        ("digest", 5, True),
        ("batch_file", None, True),
        ("columns", "x", True),
        ("columns", [1], True),
        ("columns", HEADER[:-1], False),  # the writer goes by the digest
        ("runs", 1, False),  # fewer runs than rows
    ):
        cases.append(
            (f"meta-{key}={json.dumps(value)}", edit_json("batch.json", put(key, value)), writer)
        )
    cases.append(("meta-not-utf8", insert("batch.json", 0.5), True))
    for at in (0.0, 0.01, 0.3, 0.9):
        cases.append((f"csv-not-utf8-{at}", insert("results.csv", at, b"\xc3\x28"), True))
    bad = {
        "run_id": [""],
        "scenario": [""],
        "controller": [""],
        "seed": ["x", "-1", "1.5", "", "\u00b2"],
        "status": ["done", ""],
        "report_unit": ["furlong", "", "mm"],
        "wall_s": ["", "x", "-1", "nan"],
    }
    for c in HEADER[HEADER.index("rms_q1_rad") : HEADER.index("saturated_q1")]:
        bad[c] = ["notanumber", "nan", "-1", "inf", "1e999", ""]
    for c in ("saturated_q1", "saturated_q2"):
        bad[c] = ["x", "1.5", "-2"]
    for c, values in bad.items():
        for v in values:
            cases.append((f"cell-{c}={v!r}", cell(c, v), False))
    for c in HEADER:
        cases.append((f"no-column-{c}", without_column(c), True))
    cases.append(("header-twice", edit_csv(lambda t: [[*r[:-1], r[-2], r[-1]] for r in t]), True))
    cases.append(("header-unknown", edit_csv(unknown_column), True))
    cases.append(("header-swapped", edit_csv(lambda t: [[r[1], r[0], *r[2:]] for r in t]), True))
    cases.append(("row-torn", torn_with_newline, False))
    cases.append(("row-too-long", too_many_fields, False))
    cases.append(("row-twice", duplicate_row, False))
    cases.append(("row-open-quote", open_quote, False))
    cases.append(("row-extra-run", an_extra_run, False))
    cases.append(("fifo-results.csv", fifo("results.csv"), True))
    cases.append(("fifo-batch.json", fifo("batch.json"), True))
    return cases


SAVED_RUN_CASES = _saved_run_cases()
RESULTS_CASES = _results_cases()


def test_the_corpus_is_generated_big():
    assert len(SAVED_RUN_CASES) > 200 and len(RESULTS_CASES) > 90
    assert len({c[0] for c in SAVED_RUN_CASES}) == len(SAVED_RUN_CASES)
    assert len({c[0] for c in RESULTS_CASES}) == len(RESULTS_CASES)


@pytest.mark.parametrize("damage", [pytest.param(d, id=i) for i, d in SAVED_RUN_CASES])
def test_a_damaged_saved_run_is_refused_by_rerun_and_plot(base, tmp_path, damage):
    folder = tmp_path / "run"
    shutil.copytree(base / "run", folder)
    damage(folder)
    before = snapshot(folder)
    for args in (["rerun", str(folder)], ["plot", str(folder)]):
        out = tdetsm(*args, cwd=tmp_path)
        assert_refused(out)
        assert snapshot(folder) == before


@pytest.mark.parametrize("damage,writer", [pytest.param(d, w, id=i) for i, d, w in RESULTS_CASES])
def test_a_damaged_results_folder_is_refused_by_summarize_and_plot(base, tmp_path, damage, writer):
    folder = tmp_path / "batch"
    shutil.copytree(base / "batch", folder)
    damage(folder)
    before = snapshot(folder)
    commands = [["summarize", str(folder)], ["plot", str(folder)]]
    if writer:
        commands.append(["batch", str(base / "tiny.toml"), "--out", str(folder)])
    for args in commands:
        out = tdetsm(*args, cwd=tmp_path)
        assert_refused(out)
        assert snapshot(folder) == before, args


def test_the_errors_name_the_file_and_the_field(base, tmp_path):
    run, res = tmp_path / "run", tmp_path / "batch"
    shutil.copytree(base / "run", run)
    shutil.copytree(base / "batch", res)
    edit_json("run.json", drop("versions"))(run)
    assert_refused(tdetsm("rerun", str(run), cwd=tmp_path), f"{run}/run.json: versions: missing")
    edit_json("run.json", lambda d: dict(d, versions={}, seed="7"))(run)
    assert_refused(tdetsm("plot", str(run), cwd=tmp_path), f"{run}/run.json: seed:")
    shutil.rmtree(run)
    shutil.copytree(base / "run", run)
    without_array("q")(run)
    assert_refused(tdetsm("rerun", str(run), cwd=tmp_path), f"{run}/run.npz: no array 'q'")
    cut("run.npz", 0)(run)
    assert_refused(tdetsm("rerun", str(run), cwd=tmp_path), f"{run}/run.npz: not a readable")
    cell("rms_q2_rad", "notanumber", row=3)(res)
    assert_refused(
        tdetsm("summarize", str(res), cwd=tmp_path),
        f"{res}/results.csv, line 4: rms_q2_rad 'notanumber' is not a number",
    )
    shutil.rmtree(res)
    shutil.copytree(base / "batch", res)
    insert("results.csv", 0.5, b"\xff")(res)
    assert_refused(tdetsm("summarize", str(res), cwd=tmp_path), "results.csv: not UTF-8 text")
    shutil.rmtree(res)
    shutil.copytree(base / "batch", res)
    without_column("report_unit")(res)
    assert_refused(tdetsm("summarize", str(res), cwd=tmp_path), "no column 'report_unit'")


def test_a_row_being_written_is_left_out_not_refused(base, tmp_path):
    """A last row without its newline is one being written (or cut by a kill): readers leave
    it out and go on."""
    folder = tmp_path / "batch"
    shutil.copytree(base / "batch", folder)
    lines = (folder / "results.csv").read_text().splitlines(keepends=True)
    for keep in (1, 3, 9):  # the header and the rows before, then half a row
        (folder / "results.csv").write_text("".join(lines[:keep]) + lines[keep % 9][:30])
        before = snapshot(folder)
        out = tdetsm("summarize", "--json", str(folder), cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        assert json.loads(out.stdout)["runs"] == keep - 1
        assert snapshot(folder) == before


def test_nothing_is_written_before_the_executor_answers(base, tmp_path):
    pytest.importorskip("distributed")
    fresh = tmp_path / "new"
    args = ["--executor", "dask://127.0.0.1:9", "--worker-timeout", "0.5"]
    out = tdetsm("batch", str(base / "tiny.toml"), "--out", str(fresh), *args, cwd=tmp_path)
    assert_refused(out, "no Dask scheduler answers")
    assert not fresh.exists()
    other = tmp_path / "other"  # a folder with another batch's results: refused, untouched
    shutil.copytree(base / "batch", other)
    (tmp_path / "other.toml").write_text(TINY.replace("[0.3, 0.6]", "[0.3, 0.7]"))
    before = snapshot(other)
    out = tdetsm("batch", str(tmp_path / "other.toml"), "--out", str(other), cwd=tmp_path)
    assert_refused(out, "holds the results of another batch")
    assert snapshot(other) == before
    out = tdetsm(
        "batch",
        str(base / "tiny.toml"),
        "--out",
        str(other),
        "--worker-timeout",
        "-1",
        cwd=tmp_path,
    )
    assert_refused(out, "--worker-timeout -1")
    assert snapshot(other) == before


def test_torn_rows_that_end_in_a_newline_are_removed_on_resume(base, tmp_path):
    folder = tmp_path / "batch"
    shutil.copytree(base / "batch", folder)
    clean = rows_of(folder)
    torn_with_newline(folder)  # line 4: its first 40 characters
    cell("rms_q1_rad", "notanumber", row=5)(folder)
    duplicate_row(folder)  # line 3 again, at the end
    an_extra_run(folder)  # a run that is not the batch's
    out = tdetsm("batch", str(base / "tiny.toml"), "--out", str(folder), "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "removed 4 torn row(s) (line 4, 6, 10, 11" in out.stderr
    assert json.loads(out.stdout)["ran"] == 2  # the runs of lines 4 and 6, again
    assert strip_wall(rows_of(folder)) == strip_wall(clean)
    assert len(rows_of(folder)) == 8 and not (folder / "batch.lock").exists()


# -- one writer -------------------------------------------------------------------------------

SLOW = """
[batch]
scenario = "sim-two"
controllers = ["tsm"]
seeds = [1, 2]
[batch.set]
duration = 40.0
[batch.grid]
gamma = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
"""  # 12 runs of about 0.2 s each
SLOWER = SLOW.replace("seeds = [1, 2]", "seeds = [1, 2, 3, 4]")  # 24 runs


def start_batch(path, folder, *args):
    return subprocess.Popen(
        [str(EXE), "batch", str(path), "--out", str(folder), *args],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for(predicate, timeout=60.0, proc=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"the batch ended first: {proc.returncode} {proc.stderr.read()}")
        time.sleep(0.01)
    pytest.fail("timed out")


def lines_in(path: Path) -> int:
    with contextlib.suppress(OSError):
        return path.read_text().count("\n")
    return 0


def test_a_second_writer_is_refused_and_a_killed_writers_lock_is_taken_over(tmp_path):
    path = tmp_path / "slow.toml"
    path.write_text(SLOWER)
    folder = tmp_path / "res"
    lock = folder / "batch.lock"
    first = start_batch(path, folder, "--workers", "1")
    try:
        wait_for(lambda: lines_in(lock) == 1, proc=first)  # it holds the lock: it writes
        assert lock.read_text() == f"{first.pid}\n"
        second = subprocess.run(
            [str(EXE), "batch", str(path), "--out", str(folder)],
            env=ENV,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert first.poll() is None, "the first batch ended before the second was refused"
        assert_refused(second, f"--out {folder}: another tdetsm batch (pid {first.pid})")
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    partial = rows_of(folder)
    assert len(partial) < 24 and lock.exists()  # the lock file of a dead process stays
    resumed = tdetsm("batch", str(path), "--out", str(folder), "--json", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["skipped"] == len(partial)
    rows = rows_of(folder)
    assert len(rows) == 24 and len({r["run_id"] for r in rows}) == 24
    assert not lock.exists()


def test_a_stale_lock_file_does_not_stop_a_batch(base, tmp_path):
    folder = tmp_path / "batch"
    shutil.copytree(base / "batch", folder)
    dead = subprocess.Popen(["true"])
    dead.wait()
    (folder / "batch.lock").write_text(f"{dead.pid}\n")  # its holder is gone: no lock held
    out = tdetsm("batch", str(base / "tiny.toml"), "--out", str(folder), "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["skipped"] == 8 and not (folder / "batch.lock").exists()


def test_a_held_lock_refuses_in_process_too(base, tmp_path):
    """The lock against this process's own holder (store.Lock), without a subprocess."""
    from tdetsm_cli.results.store import Lock

    folder = tmp_path / "batch"
    shutil.copytree(base / "batch", folder)
    lock = Lock(folder)
    lock.acquire()
    try:
        before = snapshot(folder)
        out = tdetsm("batch", str(base / "tiny.toml"), "--out", str(folder), cwd=tmp_path)
        assert_refused(out, f"another tdetsm batch (pid {os.getpid()})")
        assert snapshot(folder) == before
    finally:
        lock.release()
    assert not (folder / "batch.lock").exists()


# -- Dask ---------------------------------------------------------------------------------------


def test_a_dask_batch_without_workers_stops_after_the_timeout_and_resumes(tmp_path):
    """The only ``dask worker`` killed mid-batch: the batch says so and stops (exit 1) after
    --worker-timeout; the rows written stay whole, and running it again finishes the rest."""
    distributed = pytest.importorskip("distributed")
    path = tmp_path / "slow.toml"
    path.write_text(SLOW)
    folder = tmp_path / "res"
    dask_cli = Path(sys.executable).with_name("dask")
    with distributed.LocalCluster(  # the scheduler here, its one worker in a process of its own
        n_workers=0,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        scheduler_port=0,
        dashboard_address=":0",
    ) as cluster:
        address = cluster.scheduler_address
        worker = subprocess.Popen(
            [str(dask_cli), "worker", address, "--no-nanny", "--nthreads", "1"],
            env=ENV,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            executor = "dask://" + address.removeprefix("tcp://")
            batch = start_batch(path, folder, "--executor", executor, "--worker-timeout", "2")
            results = folder / "results.csv"
            wait_for(lambda: lines_in(results) >= 1 + 4, proc=batch)  # one chunk's rows
        finally:
            worker.send_signal(signal.SIGKILL)
            worker.wait()
        t0 = time.monotonic()
        _, err = batch.communicate(timeout=60)
        assert batch.returncode == 1, err
        assert time.monotonic() - t0 < 15
    (line,) = err.splitlines()  # one line: distributed's own logging is kept quiet
    assert line.startswith(f"tdetsm: --executor {executor}: no Dask worker has been connected ")
    assert "for 2 s (--worker-timeout): stopped" in line and "run the batch again" in line
    partial = rows_of(folder)
    assert 4 <= len(partial) < 12 and len(partial) % 4 == 0  # whole chunks, whole rows
    assert not (folder / "batch.lock").exists()
    resumed = tdetsm("batch", str(path), "--out", str(folder), "--json", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["skipped"] == len(partial)
    rows = rows_of(folder)
    assert len(rows) == 12 and len({r["run_id"] for r in rows}) == 12
    assert all(math.isfinite(float(r["rms_q1_rad"])) for r in rows)


def test_a_run_saved_before_k_was_logged_reads_and_reruns_identical(base, tmp_path):
    """run.npz without K (saved before it was a logged term): K reads as NaN, as the run
    logged it for a law without one, and the run reruns bit for bit."""
    run = tmp_path / "run"
    shutil.copytree(base / "run", run)
    without_array(ADDED)(run)
    out = tdetsm("rerun", str(run), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "identical, bit for bit" in out.stdout
