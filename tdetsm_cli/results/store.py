"""The results file of a batch: ``DIR/results.csv``, one row per finished run, crash-safe.

Each row is written whole, flushed and synced to disk as soon as its run finishes, so a crash
or a kill at any moment leaves every finished row intact.  A row cut short by a kill (no
final newline) is dropped when the file is opened again, and its run is done again; so is a
row that ends in a newline but is not whole (too few fields, a value that does not parse)
and a second row of a run.  ``DIR/batch.json`` records which batch the folder belongs to:
opening it for another batch is refused, so that one folder never mixes two studies.

One writer per folder: a batch holds ``DIR/batch.lock`` (``fcntl.flock``, with its pid in the
file) while it writes; a second ``tdetsm batch`` on the folder is refused, naming the pid.
The kernel releases the lock of a process that dies, so the lock of a killed batch is no
obstacle: the next batch takes it over.

Readers (``read_results``, ``read_meta``) check every field before they return: the file is
UTF-8 and at most ``MAX_RESULTS_BYTES``, the header is a results header, every row has every
field and each value parses (status, unit, numbers); an error names the file, the line and
the column.  Nothing is read into a folder that does not pass.

Columns: run_id, scenario, controller, seed, the batch's parameters (lists as JSON), status
(``finished`` or ``failed``), reason (why a run failed), report_unit (the scenario's unit,
which ``summarize`` prints in), then per error column ``rms_C_U`` and ``max_C_U`` (SI: U is
rad for a revolute joint's error, m for a prismatic joint's or an end-effector's), per
joint ``tau_rms_J_Nm`` (``tau_rms_J_N`` for a prismatic joint's force) and ``saturated_J``
(control periods saturated), and ``wall_s``.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import stat
import time
from collections.abc import Iterator
from pathlib import Path

from ..errors import SimulationDiverged, UserInputError
from ..scenario import paths
from ..scenario.scenarios import LENGTH_UNITS, UNITS
from .batchfile import Batch, Run

RESULTS = "results.csv"
META = "batch.json"
LOCK = "batch.lock"
MAX_RESULTS_BYTES = 256 * 2**20  # a results file, read whole (about 500 000 rows)
MAX_META_BYTES = 2**20  # batch.json (a few lines)

FIRST = ("run_id", "scenario", "controller", "seed")
MIDDLE = ("status", "reason", "report_unit")
LAST = "wall_s"
STATUSES = ("finished", "failed")
_METRIC = re.compile(r"(rms|max)_(.+)_(rad|m)|tau_rms_(.+)_(?:Nm|N)|saturated_(.+)")


def _suffix(kind: str) -> str:
    """The SI unit a metric column's name ends in: m for a length (a frame's axis, a
    prismatic joint), rad for an angle (a revolute joint)."""
    return "m" if kind == "length" else "rad"


def _effort(prismatic: bool) -> str:
    """The SI unit a joint's torque column ends in: N for a prismatic joint's force, Nm."""
    return "N" if prismatic else "Nm"


def _metric_columns(batch: Batch) -> list[str]:
    cols: dict[str, None] = {}
    joints: dict[str, None] = {}
    for _space, columns, joint_names, kinds, prismatic in batch.outputs:
        for c, k in zip(columns, kinds, strict=True):
            cols.update({f"{metric}_{c}_{_suffix(k)}": None for metric in ("rms", "max")})
        joints.update(
            {f"{j}_{_effort(p)}": None for j, p in zip(joint_names, prismatic, strict=True)}
        )
    names = [j.rsplit("_", 1)[0] for j in joints]
    return list(cols) + [f"tau_rms_{j}" for j in joints] + [f"saturated_{j}" for j in names]


def header(batch: Batch) -> list[str]:
    return [*FIRST, *batch.params, *MIDDLE, *_metric_columns(batch), LAST]


def _value(v) -> str:
    if isinstance(v, list):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v)  # shortest round-trip form: the CSV keeps every bit
    return str(v)


def row(run: Run, sc, outcome, wall: float) -> dict:
    """The results row of a run's outcome (a SimulationResult, or the exception that stopped
    it) on its loaded scenario ``sc``."""
    out = {
        "run_id": run.run_id,
        "scenario": run.scenario,
        "controller": run.controller,
        "seed": str(run.seed),
        "wall_s": f"{wall:.4f}",
    }
    out.update({k: _value(v) for k, v in run.params.items()})
    if isinstance(outcome, SimulationDiverged):
        out.update(status="failed", reason=str(outcome))
        return out
    if isinstance(outcome, Exception):
        out.update(status="failed", reason=f"{type(outcome).__name__}: {outcome}")
        return out
    out.update(status="finished", reason="", report_unit=sc.unit)
    rms, mx = outcome.rms(), outcome.max_error()
    for i, (c, k) in enumerate(zip(outcome.columns, sc.column_kinds, strict=True)):
        out[f"rms_{c}_{_suffix(k)}"] = repr(float(rms[i]))
        out[f"max_{c}_{_suffix(k)}"] = repr(float(mx[i]))
    tau, sat = outcome.tau_rms(), outcome.saturation_count()
    for i, (j, p) in enumerate(zip(outcome.joint_names, sc.robot.prismatic, strict=True)):
        out[f"tau_rms_{j}_{_effort(p)}"] = repr(float(tau[i]))
        out[f"saturated_{j}"] = str(int(sat[i]))
    return out


# -- reading, checked ------------------------------------------------------------------------


def _not_its_run(rec: dict, run: Run) -> str | None:
    """The first identity field (scenario, controller, seed, a parameter) of a results row
    that is not what its run_id's run has: a row edited with its run_id kept."""
    want = {"scenario": run.scenario, "controller": run.controller, "seed": str(run.seed)}
    want.update({k: _value(v) for k, v in run.params.items()})
    return next((k for k, v in want.items() if rec.get(k) != v), None)


def read_text(path: Path, limit: int) -> str:
    """A file's text: at most ``limit`` bytes (checked before it is read) of UTF-8."""
    return decode(path, read_bytes(path, limit))


def read_bytes(path: Path, limit: int) -> bytes:
    """A regular file's bytes, at most ``limit`` (checked before it is read)."""
    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode):  # a FIFO or a device would block or never end
            raise UserInputError(f"{path}: not a regular file")
        if st.st_size > limit:
            raise UserInputError(
                f"{path}: {st.st_size} bytes, more than the {limit} bytes such a file may have"
            )
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise UserInputError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise UserInputError(f"{path}: more than the {limit} bytes such a file may have")
    return data


def decode(path: Path, data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise UserInputError(
            f"{path}: not UTF-8 text (byte {exc.start}, line {line}: {data[exc.start]:#04x})"
        ) from None


def check_header(path: Path, head: list[str] | None) -> list[str]:
    """A results header's batch parameter columns; refuses a header that is not one."""
    if not head or head[0] != "run_id":
        raise UserInputError(f"{path}: not a tdetsm results file (no run_id column)")
    seen: set[str] = set()
    for c in head:
        if c in seen:
            raise UserInputError(f"{path}: column {c!r} appears twice in the header")
        seen.add(c)
    for c in (*FIRST, *MIDDLE, LAST):
        if c not in seen:
            raise UserInputError(f"{path}: no column {c!r} in the header")
    if head[: len(FIRST)] != list(FIRST):
        raise UserInputError(f"{path}: the header must begin with {', '.join(FIRST)}")
    start = head.index(MIDDLE[0])
    if head[start : start + len(MIDDLE)] != list(MIDDLE) or head[-1] != LAST:
        raise UserInputError(
            f"{path}: the header's columns are out of order ({', '.join(MIDDLE)} after the "
            f"parameters, {LAST} last)"
        )
    metrics = head[start + len(MIDDLE) : -1]
    for c in metrics:
        if not _METRIC.fullmatch(c):
            raise UserInputError(
                f"{path}: column {c!r} is not a results column (rms_C_U, max_C_U, "
                "tau_rms_J_Nm or tau_rms_J_N, saturated_J)"
            )
        partners = _partners(c)
        if not seen.intersection(partners):
            raise UserInputError(f"{path}: column {c!r} without its partner {partners[0]!r}")
    return head[len(FIRST) : start]


def _partners(column: str) -> tuple[str, ...]:
    """The columns one of which goes with ``column``: rms_C_U with max_C_U, tau_rms_J_Nm (or
    _N) with saturated_J."""
    if column.startswith("tau_rms_"):
        return ("saturated_" + column[len("tau_rms_") :].rsplit("_", 1)[0],)
    if column.startswith("saturated_"):
        joint = column[len("saturated_") :]
        return (f"tau_rms_{joint}_Nm", f"tau_rms_{joint}_N")
    kind, rest = column.split("_", 1)
    return (("max_" if kind == "rms" else "rms_") + rest,)


def _number(text: str, whole: bool = False) -> bool:
    if whole:
        return text.isascii() and text.isdigit()
    try:
        x = float(text)
    except ValueError:
        return False
    return math.isfinite(x) and x >= 0.0


def check_row(head: list[str], values: list[str]) -> str | None:
    """What is wrong with a results row (None: nothing): the column and the value."""
    if len(values) != len(head):
        return f"{len(values)} fields where the header has {len(head)}"
    rec = dict(zip(head, values, strict=True))
    for c in ("run_id", "scenario", "controller"):
        if not rec[c]:
            return f"{c} is empty"
    if not _number(rec["seed"], whole=True):
        return f"seed {rec['seed']!r} is not a whole number >= 0"
    status, unit = rec["status"], rec["report_unit"]
    if status not in STATUSES:
        return f"status {status!r} is not one of {', '.join(STATUSES)}"
    if (status == "finished" or unit) and unit not in UNITS:
        return f"report_unit {unit!r} is not one of {', '.join(UNITS)}"
    si = "m" if unit in LENGTH_UNITS else "rad"
    errors = 0
    for c in head[head.index(MIDDLE[0]) + len(MIDDLE) : -1]:  # the metrics (check_header)
        v = rec[c]
        if v == "":
            continue
        partner = next(p for p in _partners(c) if p in rec)  # check_header: there is one
        if rec[partner] == "":  # a run fills both or neither
            return f"{partner} is empty where {c} holds {v!r}"
        whole = c.startswith("saturated_")
        if not _number(v, whole=whole):
            return f"{c} {v!r} is not {'a whole number' if whole else 'a number'} >= 0"
        m = _METRIC.fullmatch(c)
        if m and m.group(1):
            # a cartesian row (a length unit) holds lengths only; a joint-space row (an angle
            # unit) angles, and lengths for its prismatic joints
            if unit and si == "m" and m.group(3) != si:
                return f"{c} holds a value, but the row's unit {unit} is not one in {m.group(3)}"
            errors += m.group(1) == "rms"
    if status == "finished" and not errors:
        return "a finished run with no rms_ value"
    if not _number(rec[LAST]):
        return f"{LAST} {rec[LAST]!r} is not a number >= 0"
    return None


def _lines(text: str) -> Iterator[str]:
    start = 0
    while start < len(text):
        end = text.find("\n", start)
        end = len(text) if end < 0 else end + 1
        yield text[start:end]
        start = end


def records(text: str) -> Iterator[tuple[int, str, list[str] | None, str]]:
    """The CSV records of ``text``: (first line number, raw text, fields or None when the
    record does not parse, why not)."""
    lines = list(_lines(text))
    reader = csv.reader(iter(lines))
    done = 0
    while done < len(lines):
        try:
            values: list[str] | None = next(reader)
            why = ""
        except StopIteration:
            break
        except csv.Error as exc:
            values, why = None, f"not CSV ({exc})"
        end = max(reader.line_num, done + 1)
        yield done + 1, "".join(lines[done:end]), values, why
        done = end


def read_meta(folder: Path) -> dict:
    """``DIR/batch.json``, checked: its batch file, digest and number of runs."""
    path = folder / META
    text = read_text(path, MAX_META_BYTES)
    try:
        meta = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise UserInputError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise UserInputError(f"{path}: must be a JSON object, not {type(meta).__name__}")
    for key, kind, what in (
        ("batch_file", str, "text"),
        ("digest", str, "text"),
        ("runs", int, "a whole number >= 0"),
    ):
        if key not in meta:
            raise UserInputError(f"{path}: no {key!r}")
        v = meta[key]
        if not isinstance(v, kind) or isinstance(v, bool) or (isinstance(v, int) and v < 0):
            raise UserInputError(f"{path}: {key} must be {what}, got {json.dumps(v)[:60]}")
    cols = meta.get("columns")  # the header of its results.csv (older folders lack it)
    if cols is not None and not (
        isinstance(cols, list) and cols and all(isinstance(c, str) for c in cols)
    ):
        raise UserInputError(f"{path}: columns must be a list of column names")
    return meta


def read_results(folder: str | Path) -> tuple[list[str], list[dict]]:
    """The header and rows of a results file (a folder, or the CSV itself), every field
    checked (and the folder's batch.json, when there is one).  A last row without its newline
    (being written, or cut by a kill) is left out."""
    path = Path(folder)
    if path.is_dir():
        path = path / RESULTS
    text = read_text(path, MAX_RESULTS_BYTES)
    meta = read_meta(path.parent) if (path.parent / META).exists() else None
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    found = records(text)
    first = next(found, None)
    head = first[2] if first else None
    check_header(path, head)
    assert head is not None
    if meta is not None and meta.get("columns") not in (None, head):
        missing = [c for c in meta["columns"] if c not in head]
        extra = [c for c in head if c not in meta["columns"]]
        what = (
            f"no column {missing[0]!r}"
            if missing
            else f"column {extra[0]!r} is not its batch's"
            if extra
            else "its columns are out of order"
        )
        raise UserInputError(f"{path}: {what} (its batch's columns are in {path.parent / META})")
    rows: list[dict] = []
    seen: dict[str, int] = {}
    for line, _raw, values, why in found:
        problem = why or check_row(head, values or [])
        if problem:
            raise UserInputError(
                f"{path}, line {line}: {problem} (running the batch again drops the row and does "
                "its run again)"
            )
        rec = dict(zip(head, values or [], strict=True))
        if rec["run_id"] in seen:
            raise UserInputError(
                f"{path}, line {line}: run {rec['run_id']} again (line {seen[rec['run_id']]}): "
                "running the batch again removes the second"
            )
        seen[rec["run_id"]] = line
        rows.append(rec)
    if meta is not None and len(rows) > meta["runs"]:
        raise UserInputError(
            f"{path}: {len(rows)} rows, more than the {meta['runs']} runs of its batch "
            f"({path.parent / META})"
        )
    return head, rows


# -- one writer --------------------------------------------------------------------------------


def _held(folder: Path, path: Path, fd: int) -> UserInputError:
    pid = "?"
    for _ in range(10):  # its holder writes its pid just after it takes the lock
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        if text.isdigit():
            pid = text
            break
        time.sleep(0.02)
    return UserInputError(
        f"--out {folder}: another tdetsm batch (pid {pid}) is writing there ({path}); "
        "wait for it to end or give another --out"
    )


class Lock:
    """``DIR/batch.lock``: one writer per results folder (``fcntl.flock``; the kernel frees
    the lock of a process that dies, so a killed batch leaves no stale lock behind)."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.path = folder / LOCK
        self.fd: int | None = None

    def _open(self, create: bool) -> int:
        flags = os.O_RDWR | os.O_NOFOLLOW | os.O_CLOEXEC | (os.O_CREAT if create else 0)
        try:
            return os.open(self.path, flags, 0o644)
        except OSError as exc:
            raise UserInputError(f"{self.path}: cannot be opened ({exc.strerror or exc})") from None

    def _try(self, fd: int) -> bool:
        import fcntl

        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        except OSError as exc:
            os.close(fd)
            raise UserInputError(f"{self.path}: cannot be locked ({exc.strerror})") from None
        return True

    def check(self) -> None:
        """Refuse if another process holds the lock (nothing is created or written)."""
        if not self.path.exists() and not self.path.is_symlink():
            return
        fd = self._open(create=False)
        try:
            if not self._try(fd):
                raise _held(self.folder, self.path, fd)
        finally:
            os.close(fd)  # a probe's lock ends with its descriptor

    def acquire(self) -> None:
        for _ in range(10):
            fd = self._open(create=True)
            if not self._try(fd):
                err = _held(self.folder, self.path, fd)
                os.close(fd)
                raise err
            try:  # the file may have been removed by its last holder as we opened it
                same = self.path.lstat().st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
                self.fd = fd
                return
            os.close(fd)
        raise UserInputError(f"{self.path}: cannot be locked (it keeps changing)")

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            self.path.unlink()  # while it is held: no one locks a file about to go
        os.close(self.fd)
        self.fd = None


# -- the writer --------------------------------------------------------------------------------


class Results:
    """``DIR/results.csv`` of ``batch``, for appending (resume) or started over (fresh).

    Made, it has read and checked the folder and nothing is written: ``done`` holds the
    finished rows.  ``open()`` (or ``with``) takes the folder's lock, checks again, then
    writes batch.json, the header, and removes the torn rows (``removed``)."""

    def __init__(self, folder: str | Path, batch: Batch, fresh: bool = False):
        self.folder = Path(folder)
        self.path = self.folder / RESULTS
        self.batch = batch
        self.fresh = fresh
        self.columns = header(batch)
        self.meta = {
            "batch_file": str(batch.file),
            "digest": batch.digest,
            "runs": len(batch.runs),
            "columns": self.columns,
        }
        self.lock = Lock(self.folder)
        self.done: dict[str, dict] = {}
        self.removed: list[tuple[int, str]] = []  # (line, why) of the rows a resume drops
        self._keep: str | None = None  # the file as the resume leaves it (None: as it is)
        self._check()
        self.lock.check()

    def _check(self) -> None:
        folder = self.folder
        if folder.exists() and not folder.is_dir():
            raise UserInputError(f"--out {folder}: exists and is not a folder")
        self.done, self.removed, self._keep = {}, [], None
        if self.fresh or not folder.is_dir():
            return
        if (folder / META).exists():
            try:
                old = read_meta(folder)
            except UserInputError as exc:
                raise UserInputError(
                    f"{exc} (--out {folder}: use --fresh to start over or another --out)"
                ) from None
            if old["digest"] != self.batch.digest:
                raise UserInputError(
                    f"--out {folder}: holds the results of another batch "
                    f"({old['batch_file']}): use --fresh to start over (the old "
                    f"results are kept as {RESULTS}.bak) or another --out"
                )
        if self.path.exists():
            self._scan()

    def _scan(self) -> None:
        """Read the finished rows; plan the removal of the torn ones."""
        data = read_bytes(self.path, MAX_RESULTS_BYTES)
        whole = data[: data.rfind(b"\n") + 1]  # a last row without its newline: cut by a kill
        try:
            text = decode(self.path, whole)
        except UserInputError as exc:
            raise UserInputError(f"{exc}: use --fresh to start over or another --out") from None
        kept: list[str] = []
        head: list[str] | None = None
        ids = {r.run_id: r for r in self.batch.runs}
        for line, raw, values, why in records(text):
            if head is None:
                if values != self.columns:
                    raise UserInputError(
                        f"{self.path}: its columns are not this batch's: use --fresh or "
                        "another --out"
                    )
                head = values
                kept.append(raw)
                continue
            problem = why or check_row(head, values or [])
            rec = dict(zip(head, values or [], strict=True)) if not problem else {}
            if not problem and rec["run_id"] in self.done:
                problem = f"run {rec['run_id']} again"
            if not problem and rec["run_id"] not in ids:
                problem = f"run {rec['run_id']} is not one of this batch's"
            if not problem and (wrong := _not_its_run(rec, ids[rec["run_id"]])):
                problem = f"run {rec['run_id']}'s {wrong} is not its run's (edited?)"
            if problem:
                self.removed.append((line, problem))
                continue
            self.done[rec["run_id"]] = rec
            kept.append(raw)
        if len(whole) != len(data) or self.removed:
            self._keep = "".join(kept)

    def open(self) -> Results:
        """Take the folder's lock, check it again (another batch may have written since),
        and write: batch.json, the header of a new file, the file without its torn rows."""
        self.folder.mkdir(parents=True, exist_ok=True)
        self.lock.acquire()
        try:
            self._check()
            if self.path.exists() and not os.access(self.path, os.W_OK):  # before a byte moves
                raise UserInputError(f"{self.path}: cannot be written (read-only)")
            if self.fresh and self.path.exists():
                os.replace(self.path, self.folder / (RESULTS + ".bak"))
            _write_atomic(self.folder / META, json.dumps(self.meta, indent=1) + "\n")
            if self._keep is not None:
                _write_atomic(self.path, self._keep)
            if not self.path.exists() or self.path.stat().st_size == 0:
                self._write_line(self.columns, mode="w")
        except BaseException:
            self.lock.release()
            raise
        return self

    def close(self) -> None:
        self.lock.release()

    def __enter__(self) -> Results:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def _write_line(self, values: list[str], mode: str = "a") -> None:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        with paths.writing(self.path), open(self.path, mode, newline="") as fh:
            fh.write(buf.getvalue())  # one write of one whole line
            fh.flush()
            os.fsync(fh.fileno())

    def append(self, rec: dict) -> None:
        """Write one run's row at once (it is on disk when this returns); opens the file
        first (``open``) if it is not."""
        if self.lock.fd is None:
            self.open()
        self._write_line([rec.get(c, "") for c in self.columns])
        self.done[rec["run_id"]] = rec


def _write_atomic(path: Path, text: str) -> None:
    """Write a whole file or leave the old one (paths.write_whole)."""
    paths.write_whole(path, text)
