"""The results file of a batch: ``DIR/results.csv``, one row per finished run, crash-safe.

Each row is written whole, flushed and synced to disk as soon as its run finishes, so a crash
or a kill at any moment leaves every finished row intact.  A row cut short by a kill (no
final newline) is dropped when the file is opened again, and its run is done again.
``DIR/batch.json`` records which batch the folder belongs to: opening it for another batch
is refused, so that one folder never mixes two studies.

Columns: run_id, scenario, controller, seed, the batch's parameters (lists as JSON), status
(``finished`` or ``failed``), reason (why a run failed), report_unit (the scenario's unit,
which ``summarize`` prints in), then per error column ``rms_C_U`` and ``max_C_U`` (SI: U is
rad for joint errors, m for end-effector errors), per joint ``tau_rms_J_Nm`` and
``saturated_J`` (control periods saturated), and ``wall_s``.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

from .batchfile import Batch, Run
from .errors import SimulationDiverged, UserInputError

RESULTS = "results.csv"


def _unit(space: str) -> str:
    return "m" if space == "cartesian" else "rad"


def _metric_columns(batch: Batch) -> list[str]:
    cols: dict[str, None] = {}
    joints: dict[str, None] = {}
    for space, columns, joint_names in batch.outputs:
        for c in columns:
            cols.update({f"{kind}_{c}_{_unit(space)}": None for kind in ("rms", "max")})
        joints.update(dict.fromkeys(joint_names))
    return list(cols) + [f"tau_rms_{j}_Nm" for j in joints] + [f"saturated_{j}" for j in joints]


def header(batch: Batch) -> list[str]:
    return [
        "run_id",
        "scenario",
        "controller",
        "seed",
        *batch.params,
        "status",
        "reason",
        "report_unit",
        *_metric_columns(batch),
        "wall_s",
    ]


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
    sc_unit = _unit(sc.output.space)
    out.update(status="finished", reason="", report_unit=sc.unit)
    rms, mx = outcome.rms(), outcome.max_error()
    for i, c in enumerate(outcome.columns):
        out[f"rms_{c}_{sc_unit}"] = repr(float(rms[i]))
        out[f"max_{c}_{sc_unit}"] = repr(float(mx[i]))
    tau, sat = outcome.tau_rms(), outcome.saturation_count()
    for i, j in enumerate(outcome.joint_names):
        out[f"tau_rms_{j}_Nm"] = repr(float(tau[i]))
        out[f"saturated_{j}"] = str(int(sat[i]))
    return out


class Results:
    """``DIR/results.csv`` opened for appending (resume) or started over (fresh)."""

    def __init__(self, folder: str | Path, batch: Batch, fresh: bool = False):
        self.folder = Path(folder)
        self.path = self.folder / RESULTS
        self.columns = header(batch)
        meta_path = self.folder / "batch.json"
        meta = {"batch_file": str(batch.file), "digest": batch.digest, "runs": len(batch.runs)}
        if self.folder.exists() and not self.folder.is_dir():
            raise UserInputError(f"--out {folder}: exists and is not a folder")
        if not fresh and meta_path.exists():
            try:
                old = json.loads(meta_path.read_text())
            except (OSError, ValueError):
                old = {}
            if old.get("digest") != batch.digest:
                raise UserInputError(
                    f"--out {folder}: holds the results of another batch "
                    f"({old.get('batch_file', '?')}): use --fresh to start over (the old "
                    f"results are kept as {RESULTS}.bak) or another --out"
                )
        self.folder.mkdir(parents=True, exist_ok=True)
        if fresh and self.path.exists():
            os.replace(self.path, self.folder / (RESULTS + ".bak"))
        meta_path.write_text(json.dumps(meta, indent=1) + "\n")
        self.done: dict[str, dict] = {}
        if self.path.exists():
            self._recover()
        else:
            self._write_line(self.columns, mode="w")

    def _recover(self) -> None:
        """Read the finished rows; drop a last row a kill cut short."""
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            cut = data.rfind(b"\n") + 1
            with open(self.path, "r+b") as fh:
                fh.truncate(cut)
            data = data[:cut]
        reader = csv.reader(io.StringIO(data.decode()))
        head = next(reader, None)
        if head is None:
            self._write_line(self.columns, mode="w")
            return
        if head != self.columns:
            raise UserInputError(
                f"{self.path}: its columns are not this batch's: use --fresh or another --out"
            )
        for values in reader:
            if len(values) == len(head):
                rec = dict(zip(head, values, strict=True))
                self.done[rec["run_id"]] = rec

    def _write_line(self, values: list[str], mode: str = "a") -> None:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        with open(self.path, mode, newline="") as fh:
            fh.write(buf.getvalue())  # one write of one whole line
            fh.flush()
            os.fsync(fh.fileno())

    def append(self, rec: dict) -> None:
        """Write one run's row at once (it is on disk when this returns)."""
        self._write_line([rec.get(c, "") for c in self.columns])
        self.done[rec["run_id"]] = rec


def read_results(folder: str | Path) -> tuple[list[str], list[dict]]:
    """The header and rows of a results file (a folder, or the CSV itself)."""
    path = Path(folder)
    if path.is_dir():
        path = path / RESULTS
    try:
        text = path.read_text()
    except OSError as exc:
        raise UserInputError(f"{path}: cannot be read ({exc.strerror})") from None
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    reader = csv.reader(io.StringIO(text))
    head = next(reader, None)
    if not head or head[0] != "run_id":
        raise UserInputError(f"{path}: not a tdetsm results file (no run_id column)")
    rows = [dict(zip(head, v, strict=True)) for v in reader if len(v) == len(head)]
    return head, rows
