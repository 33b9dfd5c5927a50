"""The ``tdetsm`` command line: a thin layer over the Python API.

Every user error (a bad option, file or field) prints one line to stderr and exits 2; a run
that diverges prints where and why and exits 1.  ``--json`` prints one JSON object and nothing
else.

The commands import what they use when they run (numpy, Pinocchio, scipy, matplotlib, rich and
tdetsm's own modules on them): ``tdetsm --help``, ``list``, ``--version`` and the shell
completion load none of them and start in a tenth of a second.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import re
import signal
import sys
import threading
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import click
from click.shell_completion import CompletionItem

from ..declare import Param
from ..errors import PluginError, ScenarioError, SimulationDiverged, UserInputError
from ..scenario import params
from ..scenario.catalog import ERD_ARMS, known_robots, list_scenarios, scenario_names
from ..scenario.paths import printable, toml_string, write_whole

if TYPE_CHECKING:
    from .report import Console, busy


class Numbers(click.ParamType):
    """One number for every joint, or a comma-separated list (one per joint)."""

    name = "NUMBER[,NUMBER...]"

    def convert(self, value, param, ctx):
        if isinstance(value, (int, float, list)):
            return value
        try:
            parts = [float(p) for p in str(value).split(",")]
        except ValueError:
            self.fail(f"{value!r} is not a number or a comma-separated list of numbers", param, ctx)
        return parts[0] if len(parts) == 1 else parts


NUMBERS = Numbers()


class Step(click.ParamType):
    """A plant step in s, or "auto"."""

    name = "step"

    def convert(self, value, param, ctx):
        if isinstance(value, float) or value == "auto":
            return value
        try:
            return float(value)
        except ValueError:
            self.fail(f"{value!r} is not a number of seconds or auto", param, ctx)


STEP = Step()


class ControllerSpec(click.ParamType):
    """A controller: a built-in name, an installed plug-in's name, path/to/file.py:Class or
    package.module:Class (plugins.py).  A spec that does not resolve is one line naming it,
    exit 2, before anything runs."""

    name = "NAME|FILE.py:CLASS|MODULE:CLASS"

    def convert(self, value, param, ctx):
        if ctx is not None and ctx.resilient_parsing:  # shell completion: the default unchecked
            return value
        return check_controller(value, f"--{param.name}" if param is not None else "--controller")

    def shell_complete(self, ctx, param, incomplete):
        if ":" in incomplete or os.sep in incomplete:
            return [CompletionItem(incomplete, type="file")]
        return [CompletionItem(n) for n in _controllers() if n.startswith(incomplete)]


def _controllers() -> dict[str, str]:
    from ..control.plugins import available  # the controllers module imports numpy

    return available()


def controller_list(text: str | None) -> list[str] | None:
    """--controllers A,B,...: each name checked (None: the option was not given)."""
    if text is None:
        return None
    if not text.strip():
        raise UserInputError("--controllers: empty: give names separated by commas")
    return [check_controller(c.strip(), "--controllers") for c in text.split(",")]


def check_controller(spec: str, option: str) -> str:
    """``spec`` if it names a controller, else a UserInputError naming the option."""
    from ..control.plugins import check_spec

    try:
        check_spec(spec)  # its form: none of its code runs here (sandbox.py)
    except UserInputError as exc:
        raise UserInputError(f"{option}: {exc}") from None
    return spec


CONTROLLER = ControllerSpec()


def _complete(names: list[str], suffixes: tuple[str, ...], incomplete: str) -> list[CompletionItem]:
    """The names starting with ``incomplete``, and the files here ending in one of ``suffixes``;
    the shell's own file completion for a path (or when nothing matches)."""
    if os.sep in incomplete or incomplete.startswith((".", "~")):
        return [CompletionItem(incomplete, type="file")]
    found = [n for n in names if n.startswith(incomplete)]
    with contextlib.suppress(OSError):
        found += sorted(
            p.name
            for p in Path().iterdir()
            if p.name.startswith(incomplete) and p.suffix in suffixes and p.is_file()
        )
    return [CompletionItem(n) for n in found] or [CompletionItem(incomplete, type="file")]


def complete_scenario(ctx, param, incomplete: str) -> list[CompletionItem]:
    """Shell completion of a SCENARIO: the shipped names and the .toml files."""
    return _complete(scenario_names(), (".toml",), incomplete)


def complete_robot(ctx, param, incomplete: str) -> list[CompletionItem]:
    """Shell completion of --robot: the robots of `tdetsm robots` and the .urdf files."""
    return _complete(known_robots(), (".urdf",), incomplete)


def complete_target(ctx, param, incomplete: str) -> list[CompletionItem]:
    """Shell completion of tune's TARGET: a scenario or a robot."""
    return _complete(scenario_names() + known_robots(), (".toml", ".urdf"), incomplete)


class _Version:
    """What ``--version`` prints after ``tdetsm``: the installed distribution's version (else
    ``tdetsm_cli.__version__``), looked up only when printed (importlib.metadata takes ~40 ms)."""

    def __str__(self) -> str:
        from importlib import metadata

        try:
            return metadata.version("tdetsm")
        except metadata.PackageNotFoundError:
            from .. import __version__

            return __version__


JSON = click.option(  # every command that prints a result; the printing is _emit's
    "--json", "as_json", is_flag=True, help="Print one JSON object and nothing else."
)

WORKERS = click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Workers for the runs: threads of the compiled core, else processes "
    "(default: the machine's cores).",
)


def _warn(message: str) -> None:
    """A warning: one line on stderr (stdout stays the result's, --json included)."""
    click.echo(f"tdetsm: warning: {message}", err=True)


def _seed_note(sc, seed: int | None) -> None:
    """Warn when --seed cannot change the run: the seed draws only the sensor noise."""
    if seed is not None and not sc.encoder.noisy:
        _warn(
            f'--seed {seed}: {sc.name} has no sensor noise (sensor.noise = "none"), '
            "so the seed changes nothing"
        )


def _overrides(**options) -> tuple[dict, dict]:
    """Scenario overrides from the registry parameters' options (params.py), by Python name:
    {dotted key: value} and {dotted key: the flag} for the ones given."""
    values, origin = {}, {}
    for opt, value in options.items():
        if value is not None:
            p = params.BY_NAME[opt]
            values[p.key] = value
            origin[p.key] = p.flag
    return values, origin


SET_KEY = r"[A-Za-z_][A-Za-z0-9_-]*(\.[A-Za-z_][A-Za-z0-9_-]*)+"  # a dotted scenario key


def _key_and_value(text: str) -> tuple[str, str] | None:
    """``KEY=VALUE`` split at its first "=", the key a dotted scenario key (--set, --param);
    None where it is not that."""
    key, eq, value = text.partition("=")
    key = key.strip()
    return (key, value) if eq and re.fullmatch(SET_KEY, key) else None


class Setting(click.ParamType):
    """--set KEY=VALUE: a dotted scenario key and a TOML value (a number, a list [1, 2], true,
    a quoted string; a bare word is a string), checked by the scenario's reader as if the file
    held it."""

    name = "KEY=VALUE"

    def convert(self, value, param, ctx):
        import tomllib

        split = _key_and_value(value)
        if split is None:
            self.fail(
                f"{value!r}: expected KEY=VALUE with a dotted scenario key (control.k_p=2000, "
                "control.options.phi=0.01, friction.coulomb=[5, 3])",
                param,
                ctx,
            )
        key, text = split
        try:
            parsed = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = text.strip()  # a bare word: a name, a path
        return key, parsed


SET = click.option(
    "--set",
    "settings",
    type=Setting(),
    multiple=True,
    help="Set any scenario key, as the file would: --set control.k_p=2000 --set "
    "control.options.phi=0.01 (repeat; a TOML value; checked like the file's).",
)


def _with_settings(values: dict, origin: dict, settings) -> tuple[dict, dict]:
    """The overrides of the options and --set together; a key given by both is refused."""
    values, origin = dict(values), dict(origin)
    for key, value in settings or ():
        if key in values:
            raise UserInputError(f"--set {key}: given by {origin[key]} too (give it once)")
        values[key], origin[key] = value, f"--set {key}"
    return values, origin


_KIND_TYPES = {  # the click type of each kind of parameter (declare.Kind; True: an integer)
    "per-joint": NUMBERS,
    "number": float,
    True: click.IntRange(min=0, max=2**63 - 1),  # a 64-bit integer, as TOML has them
    "step": STEP,
    "robot": None,
}


def _param_option(p: Param, brief: bool = False):
    """The option of a registry parameter: its flag, Python name, type and help (``brief``:
    the short help, where the command's own help gives the context)."""
    return click.option(
        p.flag,
        p.short_name,
        type=click.Choice(p.choices) if p.choices else _KIND_TYPES[p.integer or p.kind],
        help=p.short_help if brief else p.option_help,
        shell_complete=complete_robot if p.kind == "robot" else None,
    )


def _param_options(*names: str, brief: bool = False):
    """A decorator adding the options of these registry parameters, in this order."""

    def decorate(f):
        for name in reversed(names):
            f = _param_option(params.BY_NAME[name], brief)(f)
        return f

    return decorate


def _sweep_options(f):
    """The sweep's options, one per sweepable registry parameter: its flag, VALUES."""
    for p in reversed(params.SWEEPABLE):
        f = click.option(p.flag, f"{p.short_name}_values", metavar="VALUES", help=p.sweep_help)(f)
    return click.option(
        "--param",
        "param_values",
        metavar="KEY=VALUES",
        help="Any numeric scenario key and its values: --param control.k_p=400:2500:300, "
        "--param control.options.phi=0.001,0.01 (a plug-in's option), one number for every "
        "joint.",
    )(f)


def scenario_options(f):
    """Options shared by run and compare: overrides of the scenario file (params.CLI)."""
    for decorator in reversed(
        [
            *(_param_option(p) for p in params.CLI),
            SET,
            JSON,
        ]
    ):
        f = decorator(f)
    return f


_STDOUT: list[TextIO] = []  # the stdout of the command running (main), innermost last


def stdout() -> TextIO:
    """Where tdetsm's own output goes: the stdout the command started with.  While a command
    runs, ``sys.stdout`` is stderr (``_Command``), so that what a plug-in prints cannot mix
    with the results (a table, --json, CSV)."""
    return _STDOUT[-1] if _STDOUT else sys.stdout


def _say(message: str = "") -> None:
    """One line of the command's output, on its stdout."""
    click.echo(message, file=stdout())


class _Interrupted(Exception):
    """Ctrl-C, carried past click (which prints an empty line and raises Abort for it);
    ``status`` 143 where it was SIGTERM."""

    def __init__(self, status: int = 130):
        super().__init__(status)
        self.status = status


class _Command(click.Command):
    def invoke(self, ctx):
        """The command, with ``sys.stdout`` sent to stderr (``stdout``); --help, printed
        before this, is on stdout."""
        _STDOUT.append(sys.stdout)
        try:
            with contextlib.redirect_stdout(sys.stderr):
                return super().invoke(ctx)
        finally:
            _STDOUT.pop()


class _Group(click.Group):
    command_class = _Command

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            raise _Interrupted(143 if isinstance(exc, _Terminated) else 130) from None


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(_Version(), prog_name="tdetsm", message="%(prog)s %(version)s")  # type: ignore[arg-type]  # str() when printed
def cli():
    """Model-free tracking control of robot arms: TDE + terminal sliding mode (Jin et al. 2011).

    Example: tdetsm compare sim-two
    """


@cli.command("list", short_help="List the scenarios and the controllers.")
def list_cmd():
    """List the scenarios, one each, then the controllers (built-in and installed).

    Example: tdetsm list
    """
    import shutil
    import textwrap

    width = max(shutil.get_terminal_size().columns, 40)  # COLUMNS, else the terminal's, else 80

    def entry(name: str, desc: str, indent: int) -> str:  # the description wrapped beside it
        return textwrap.fill(
            desc, width, initial_indent=f"{name:{indent}s}", subsequent_indent=" " * indent
        )

    for name, desc in list_scenarios():
        _say(entry(name, desc, 15))
    _say("controllers: --controller NAME, or FILE.py:Class / module:Class of your own")
    for name, desc in _controllers().items():
        _say(entry(f"  {name}", desc, 15))


@cli.command(short_help="Copy the worked examples (a batch study, a plug-in) to a folder.")
@click.argument("folder", type=click.Path(file_okay=False), default="tdetsm-examples")
def examples(folder):
    """Copy the examples the docs use into FOLDER (default: tdetsm-examples): study.toml (a
    batch study) and boundary_layer.py (a plug-in law).  They ship with tdetsm, so this works
    from any folder; a file of the same name already there is refused, nothing written.

    Example: tdetsm examples ex && tdetsm batch ex/study.toml --out study
    """
    from ..scenario.paths import data_dir

    files = sorted(p for p in data_dir("examples").iterdir() if p.suffix in (".toml", ".py"))
    dest = Path(folder)
    if dest.exists() and not dest.is_dir():
        raise UserInputError(f"{printable(folder)}: not a folder")
    clash = [f.name for f in files if (dest / f.name).exists()]
    if clash:
        raise UserInputError(
            f"{printable(str(dest / clash[0]))}: exists already: give a new or empty folder"
        )
    dest.mkdir(parents=True, exist_ok=True)
    for f in files:
        write_whole(dest / f.name, f.read_text(encoding="utf-8"))
        _say(str(dest / f.name))


@cli.command(short_help="List the robots, their joints and limits.")
@JSON
def robots(as_json):
    """List the robots: urdf/'s and example-robot-data's arms, with joints, limits, mass.

    Example: tdetsm robots
    """
    from ..model.robots import describe, load_robot
    from . import report

    # tdetsm's own robots, tested: Pinocchio parses them, yourdfpy is not needed (nor imported)
    rows = [describe(load_robot(name, validate=False)) for name in known_robots()]
    if as_json:
        _say_json({"robots": rows})
        return
    report.print_robots(rows, _console())


@cli.command(short_help="Run one scenario with one controller.")
@click.argument("scenario", shell_complete=complete_scenario)
@click.option(
    "--controller",
    "-c",
    type=CONTROLLER,
    default="tsm",
    show_default=True,
    help="A built-in controller (tdetsm list), an installed plug-in, or a plug-in "
    "of your own: path/to/file.py:Class or package.module:Class.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False),
    help="Save the run in this folder: "
    "run.npz (time series), summary.csv, run.json (to rerun it exactly); a run saved there "
    "before is replaced, and the command says so.",
)
@scenario_options
def run(scenario, controller, out, as_json, **opts):
    """Run one scenario with one controller and print its tracking errors.

    SCENARIO is a name from `tdetsm list` or a path to a TOML file.

    Example: tdetsm run sim-two --controller jin --beta 20 --out runs/jin20
    """
    from ..loop.engines import simulate
    from ..results import saved
    from ..results.batchfile import Run
    from ..scenario.scenarios import load_scenario
    from ..studies import metrics
    from . import report

    settings = opts.pop("settings")
    values, origin = _with_settings(*_overrides(**opts), settings)
    sc = load_scenario(scenario, values, origin)
    _seed_note(sc, opts["seed"])
    try:
        res = simulate(sc, controller)
    except PluginError as exc:  # its run failed: nothing to print or save
        _runs_failed([str(exc)])
        raise
    except SimulationDiverged as exc:  # with the paper's condition where it is broken
        from ..model.condition import divergence_hint

        raise SimulationDiverged(str(exc) + divergence_hint(sc), t=exc.t, joint=exc.joint) from None
    rep = metrics.comparison(sc, {controller: res})
    if out:
        replaced = (Path(out) / "run.json").exists()
        path = str(sc.path.resolve())
        saved.save_run(
            out,
            sc,
            res,
            Run(
                run_id="single",
                scenario=scenario,
                path=path,
                controller=controller,
                seed=sc.seed,
                params={},
                overrides=dict(values, **{"run.seed": sc.seed}),
            ),
        )
        rep["saved"], rep["replaced"] = out, replaced
    if as_json:
        _say_json(rep)
        return
    info = {"simulated": sc.hold + sc.duration, "wall": res.wall_time}
    report.print_run(rep, info, _console())
    if out:
        again = " (it replaces the run saved there before)" if replaced else ""
        _say(f"saved: {out}/run.npz, summary.csv, run.json{again}")


def _targets() -> dict[str, str]:
    from ..export.targets import TARGETS  # the standard library only: --help stays light

    return {k: t.help for k, t in TARGETS.items()}


@cli.command("export", short_help="Write a tuned law as C99, for a microcontroller, or an FMU.")
@click.argument("scenario", required=False, shell_complete=complete_scenario)
@click.option(
    "--controller",
    "-c",
    help="A law of the compiled family (tdetsm list: the paper's) "
    "(default: the saved run's with --from, else tsm).",
)
@click.option(
    "--target",
    type=click.Choice(list(_targets())),
    default="c99",
    show_default=True,
    help="; ".join(f"{k}: {v}" for k, v in _targets().items()) + ".",
)
@click.option(
    "--out",
    "-o",
    "out",
    required=True,
    type=click.Path(),
    help="The folder to write (new or empty).",
)
@click.option("--float", "single", is_flag=True, help="Single precision (float), not double.")
@click.option(
    "--from",
    "run_folder",
    type=click.Path(),
    help="Golden vectors from this saved run (`tdetsm run --out`), its scenario and "
    "controller; without it, export makes a run of SCENARIO.",
)
@click.option("--force", is_flag=True, help="Replace what the output folder holds.")
@scenario_options
def export_cmd(scenario, controller, target, out, single, run_folder, force, as_json, **opts):
    """Export a law at a scenario's gains and period as dependency-free C99 (td_law.c, the
    code the simulator runs, and law.c, its API with the gains), golden vectors from a run
    and a test that replays them (make test in the folder); for a Cortex-M4F or M7 run under
    qemu-system-arm, or as an FMI 2.0 co-simulation FMU.  docs/export.md has the API.

    Example: tdetsm export puma --controller tsm --target c99 -o law && make -C law test
    """
    from ..export import check_exportable, check_folder, export_law
    from ..scenario.scenarios import load_scenario

    settings = opts.pop("settings")
    values, origin = _with_settings(*_overrides(**opts), settings)
    if run_folder is not None and (scenario is not None or values):
        raise UserInputError(
            "--from: the saved run's scenario is the one exported: give no SCENARIO or "
            "overrides with it"
        )
    if run_folder is None and scenario is None:
        raise UserInputError("SCENARIO: missing: give a scenario, or --from a saved run")
    if controller is not None:
        check_exportable(controller)
    check_folder(out, force)  # before a run is made
    sc = None if scenario is None else load_scenario(scenario, values, origin)
    if sc is not None and controller is None:
        controller = "tsm"
    done = export_law(
        sc,
        controller,
        out,
        target=target,
        precision="float" if single else "double",
        run=run_folder,
        force=force,
    )
    rep = {
        "folder": str(done.folder),
        "target": done.target,
        "controller": done.controller,
        "precision": done.precision,
        "joints": done.n,
        "period_s": done.period,
        "files": list(done.files),
        "golden_samples": done.samples,
        "golden_source": done.source,
    }
    if as_json:
        _say_json(rep)
        return
    _say(
        f"{done.controller} for {done.target} in {done.precision}, {done.n} joints, "
        f"L = {done.period!r} s: {out}/"
    )
    _say(f"  {', '.join(done.files)}")
    _say(f"  golden vectors: {done.samples} samples from {done.source}")
    if done.target == "fmu":
        _say(f"  the FMU: {out}/{next(f for f in done.files if f.endswith('.fmu'))}")
    else:
        _say(f"  replay them: make -C {out} test")


@cli.command("batch", short_help="Run a batch file: scenarios x controllers x grid x seeds.")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--out",
    type=click.Path(file_okay=False),
    help="Results folder (default: FILE's name with -results, beside it).",
)
@click.option(
    "--dry-run", is_flag=True, help="Print the expanded run list and its size; run nothing."
)
@click.option(
    "--fresh", is_flag=True, help="Start over: the old results.csv is kept as results.csv.bak."
)
@click.option("--resume", is_flag=True, help="Skip the runs already in results.csv (the default).")
@click.option(
    "--executor",
    default="local",
    show_default=True,
    help="local, dask-local (a LocalCluster of --workers processes) or dask://HOST:PORT.",
)
@click.option(
    "--worker-timeout",
    type=float,
    default=60.0,
    show_default=True,
    metavar="SECONDS",
    help="On Dask: stop (exit status 1) when no worker has been connected for this long; "
    "the rows written stay and a rerun resumes (inf: wait forever).",
)
@WORKERS
@JSON
def batch_cmd(file, out, dry_run, fresh, resume, executor, worker_timeout, workers, as_json):
    """Run a batch file: scenarios x controllers x parameter grid x seeds.

    Each finished run is appended at once to OUT/results.csv; run the same file again to go on
    where it stopped.  See docs/scenarios.md (Batch files) for the file's keys.

    Example: tdetsm batch study.toml --out study --workers 2
    """
    from ..loop import executors
    from ..results import saved, summary
    from ..results.batchfile import load_batch
    from ..results.store import Results
    from . import report

    if fresh and resume:
        raise UserInputError("--fresh and --resume: give one of them")
    executor = executors.parse_executor(executor)
    executors.parse_worker_timeout(worker_timeout)
    b = load_batch(file)
    if note := b.seed_note():
        _warn(note)
    if dry_run:
        rows = [
            {
                "run_id": r.run_id,
                "scenario": r.scenario,
                "controller": r.controller,
                "seed": r.seed,
                "params": r.params,
            }
            for r in b.runs
        ]
        if as_json:
            _say_json({"file": file, "count": len(rows), "runs": rows})
            return
        report.print_run_list(b, _console())
        return
    folder = Path(out) if out else Path(file).with_name(Path(file).stem + "-results")
    # every check before the first byte is written: the folder (read: its batch, its rows,
    # its lock), then the executor's connection; only then the lock is taken and writing begins
    results = Results(folder, b, fresh=fresh)
    console = _console(stderr=True)
    quiet = as_json or not (console.is_terminal and stdout().isatty())
    failed, reasons = 0, []
    with executors.Executor(executor, workers, worker_timeout) as ex, results:
        if results.removed:
            lines = ", ".join(str(line) for line, _ in results.removed)
            _warn(
                f"{results.path}: removed {len(results.removed)} torn row(s) (line {lines}: "
                f"{results.removed[0][1]}); their runs are done again"
            )
        pending = [r for r in b.runs if r.run_id not in results.done]
        by_id = {r.run_id: r for r in pending}
        work = [(r, b.scenarios[r.run_id]) for r in pending]
        total, before = len(b.runs), len(b.runs) - len(pending)
        try:
            with report.batch_progress(console, total, before, quiet) as advance:
                for chunk in ex.run(work, keep_results=b.save_series):
                    for rec, result in chunk:
                        results.append(rec)
                        failed += rec["status"] != "finished"
                        if rec["reason"].startswith("PluginError: "):  # not a divergence
                            reasons.append(rec["reason"].partition(": ")[2])
                        if result is not None:  # save_series: the run's folder under runs/
                            run = by_id[rec["run_id"]]
                            saved.save_run(
                                folder / "runs" / run.run_id, b.scenarios[run.run_id], result, run
                            )
                    advance(len(chunk))
        except executors.WorkersLost as exc:
            click.echo(
                f"tdetsm: {exc}; {len(results.done)} of {total} runs are in {results.path}: "
                "run the batch again to go on",
                err=True,
            )
            sys.exit(1)
    rep = summary.summarize(folder)
    rep.update(ran=len(pending), skipped=before, failed_now=failed)
    _emit(rep, as_json, report.print_summary)
    if not as_json:
        _say(
            f"{len(pending)} runs done now, {before} already in "
            f"{folder / 'results.csv'}; {failed} failed"
        )
    _runs_failed(reasons)


@cli.command(short_help="A batch folder's results: mean and spread over seeds.")
@click.argument("folder", type=click.Path())
@click.option(
    "--by",
    multiple=True,
    help="Group by this parameter (repeat; default: every "
    "batch parameter, so that the spread is over the seeds).",
)
@JSON
@click.option("--csv", "as_csv", is_flag=True, help="Print the table as CSV.")
def summarize(folder, by, as_json, as_csv):
    """The results table of a batch folder: mean and spread over seeds.

    Example: tdetsm summarize study --by gamma
    """
    from ..results import summary
    from . import report

    rep = summary.summarize(folder, list(by) if by else None)
    if as_json:
        _say_json(rep)
        return
    if as_csv:
        head, body = summary.to_csv_rows(rep)
        writer = csv.writer(stdout(), lineterminator="\n")
        writer.writerow(head)
        writer.writerows(body)
        return
    report.print_summary(rep, _console())


@cli.command(short_help="Run a saved run again and check it gives the same numbers.")
@click.argument("folder", type=click.Path(file_okay=False))
@JSON
def rerun(folder, as_json):
    """Run a saved run again from its run.json and compare every array, bit for bit.

    Example: tdetsm rerun runs/jin20
    """
    from ..results import saved

    rep = saved.rerun(folder)
    if as_json:
        _say_json(rep)
    else:
        worst = max(rep["max_difference"].items(), key=lambda kv: kv[1])
        _say(
            f"{folder}: "
            + (
                "identical, bit for bit"
                if rep["identical"]
                else f"differs: largest difference {worst[1]:.3g} in {worst[0]}"
            )
        )
    if not rep["identical"]:
        sys.exit(1)


@cli.command(short_help="Compare controllers on one plant, beside the paper's RMS.")
@click.argument("scenario", shell_complete=complete_scenario)
@click.option(
    "--controllers", help="Comma-separated rows (default: the scenario's control.controllers)."
)
@click.option(
    "--plot",
    "plot_file",
    type=click.Path(dir_okay=False),
    help="Also write the comparison figure (errors against time) to this .png, .pdf or .svg.",
)
@WORKERS
@scenario_options
def compare(scenario, controllers, plot_file, workers, as_json, payload, **opts):
    """Compare the controllers on the same plant: RMS error per joint, beside the paper's.

    SCENARIO is a name from `tdetsm list` or a path to a TOML file.  With --payload KG one
    more row: the proposed control carrying KG at the end effector, gains unchanged.

    Example: tdetsm compare puma --payload 2.15
    """
    from ..studies import metrics, studies
    from . import report

    settings = opts.pop("settings")
    values, origin = _with_settings(*_overrides(**opts), settings)
    names = controller_list(controllers)
    if plot_file:  # refused before the runs: its suffix, its folder
        from . import plots

        plots.check_output(plot_file, "--plot")
    with _busy(as_json, f"simulating {scenario} ..."):
        sc, outcomes = studies.compare_outcomes(
            scenario, values, origin, controllers=names, payload=payload, workers=workers
        )
    _seed_note(sc, opts["seed"])
    rep = metrics.comparison(sc, outcomes)
    if plot_file:  # plots was imported above, where the file was checked
        rep["plot"] = str(plots.save(plots.comparison(sc, outcomes), plot_file, "--plot"))
    _emit(rep, as_json, report.print_comparison)
    if plot_file and not as_json:
        _say(f"figure: {plot_file}")
    _runs_failed([r["message"] for r in rep["rows"] if r["status"] == "failed"])
    if all(r["status"] == "diverged" for r in rep["rows"]):
        first = rep["rows"][0]
        click.echo(
            f"tdetsm: every run diverged; {first['controller']}: {first['message']}", err=True
        )
        sys.exit(1)


@cli.command("tune", short_help="Tune the gains by the paper's guideline, without the model.")
@click.argument("target", shell_complete=complete_target)
@click.option(
    "--robot",
    shell_complete=complete_robot,
    help="With a scenario TARGET: its robot (a name from `tdetsm robots` or a .urdf).",
)
@click.option(
    "--wn",
    type=float,
    default=10.0,
    show_default=True,
    help="Natural frequency of the target error dynamics, rad/s.",
)
@click.option(
    "--zeta",
    type=float,
    default=1.0,
    show_default=True,
    help="Damping ratio of the target error dynamics.",
)
@click.option(
    "--write",
    "write_file",
    type=click.Path(dir_okay=False),
    help="Save a scenario with the tuned gains (it extends the tuned one).",
)
@click.option(
    "--controller",
    "-c",
    "law",
    help="Tune this law's gains instead (a built-in, or a plug-in FILE.py:Class with TUNABLE "
    "gains or --tunable), with --budget runs: every gain its equations use, M_bar, K_P and "
    "K_D included (see docs/workbench.md).",
)
@click.option(
    "--budget",
    type=int,
    default=64,
    show_default=True,
    help="With --controller: the runs the search may use, the same for every law, 8 to 4096.",
)
@click.option(
    "--method",
    type=click.Choice(["sobol-nm", "sobol"]),
    default="sobol-nm",
    show_default=True,
    help="With --controller: half the budget on Sobol points then Nelder-Mead, or Sobol "
    "points alone (the baseline the optimizer is measured against).",
)
@click.option(
    "--tunable",
    "tunable_file",
    type=click.Path(dir_okay=False),
    help="With a plug-in --controller: a TOML file of [tunable.NAME] tables (docs/plugins.md).",
)
@click.option("--duration", type=float, help="Trajectory time to simulate, s.")
@_param_options("estimator")
@SET
@click.option(
    "--guard",
    is_flag=True,
    help="Also stop raising M_bar where it would break the paper's Lemma 2, "
    "||I - M^-1 M_bar|| < 1, on the trajectory (the plant side evaluates it; see "
    "docs/experiments.md for where it helps and where it cannot be kept).",
)
@WORKERS
@JSON
@click.pass_context
def tune_cmd(
    ctx,
    target,
    robot,
    wn,
    zeta,
    write_file,
    law,
    budget,
    method,
    tunable_file,
    duration,
    estimator,
    settings,
    guard,
    workers,
    as_json,
):
    """Tune the gains by the paper's guideline (Sec. 4.4), without the model.

    TARGET is a scenario, or a robot name (then the `track` scenario on that robot).
    K_P = wn^2, K_D = 2 zeta wn; M_bar per joint doubled from 1e-3 until the torque turns
    noisy, one step back (with --guard, not past the paper's Lemma 2 either); then beta and
    gamma by a grid search on the RMS error.

    With --controller NAME: every gain of that law, M_bar, K_P and K_D included, by a search
    of --budget runs (the start, Sobol points, then Nelder-Mead) on the RMS error over
    Hsia's, under the same limits for every law (no divergence, at most 1 % of the samples
    saturated, chattering at most 2 x the proposed law's).

    Example: tdetsm tune ur5 --write ur5-track.toml;
    tdetsm tune puma --controller ntsm --budget 64
    """
    from ..studies import studies
    from ..studies import tune as tuning
    from . import report

    given = {
        name
        for name in ("wn", "zeta", "budget")
        if ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT
    }
    if law is not None and guard:
        raise UserInputError(
            "tune --guard: only for the guideline's M_bar search (drop --controller, or --guard)"
        )
    if law is not None and given & {"wn", "zeta"}:
        raise UserInputError(
            "tune --controller: --wn and --zeta are the guideline's; a law keeps the "
            "scenario's K_P and K_D (drop them, or drop --controller)"
        )
    given |= {
        name
        for name in ("method", "tunable_file", "duration")
        if ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT
    }
    if law is None and given & {"budget", "method", "tunable_file"}:
        raise UserInputError(
            "tune --budget, --method, --tunable: only with --controller NAME (the law to tune)"
        )
    if tunable_file is not None and law is not None and ":" not in law:
        raise UserInputError("tune --tunable: only for a plug-in --controller FILE.py:Class")
    scenario = target
    if target in known_robots() or target in ERD_ARMS or target.endswith(".urdf"):
        scenario, robot = "track", target
    elif not target.endswith(".toml") and target not in scenario_names():
        raise UserInputError(
            f"tune {target}: neither a scenario ({', '.join(scenario_names())}) "
            f"nor a robot ({', '.join(known_robots())}), nor a .toml or .urdf path"
        )
    values, origin = _overrides(estimator=estimator)
    if duration is not None:
        values["run.duration"], origin["run.duration"] = duration, "--duration"
    values, origin = _with_settings(values, origin, settings)
    if law is not None:
        _tune_law(
            scenario, robot, law, budget, method, tunable_file, values, write_file, workers, as_json
        )
        return
    if robot:
        values["robot.urdf"], origin["robot.urdf"] = robot, "--robot"
    _check_write(write_file, scenario)  # before minutes of tuning
    with _busy(as_json, f"tuning {target} ..."):
        rep = tuning.tune(
            scenario,
            values,
            origin,
            wn=wn,
            zeta=zeta,
            threads=workers or studies.default_workers(),
            guard=guard,
        )
    if write_file:
        _write_scenario(write_file, tuning.scenario_text(rep))
        rep["written"] = write_file
    _emit(rep, as_json, report.print_tune)
    if not as_json:
        _say(tuning.toml_snippet(rep))
        if write_file:
            _say(f"saved: {write_file}")
    if (note := tuning.lemma2_note(rep)) and not guard:
        _warn(note)


@cli.command("league", short_help="Every law, tuned the same way, on a frozen suite of plants.")
@click.argument("scenarios", nargs=-1, shell_complete=complete_target)
@click.option(
    "--suite",
    default=None,
    help="A suite: paper (the default), hardware, frictionless, or a suite .toml file "
    "(scenarios/suites/; each names its version).",
)
@click.option(
    "--plants",
    type=int,
    default=None,
    help="Plants per scenario (default: the suite's, 8), the same for every law.",
)
@click.option(
    "--controller",
    "-c",
    "plugins",
    multiple=True,
    help="A plug-in FILE.py:Class to tune (same budget and method as the built-ins) and "
    "place in every table; or compiled code, an exported law's folder or an FMU, placed at "
    "its own gains on the scenarios it fits (marked as such); repeatable.",
)
@click.option(
    "--tunable",
    "tunable_file",
    type=click.Path(dir_okay=False),
    help="With --controller: a TOML file of [tunable.NAME] tables (bounds, scale, default, "
    "relative), instead of the plug-in's TUNABLE (docs/plugins.md).",
)
@click.option(
    "--budget",
    type=int,
    default=64,
    show_default=True,
    help="With --controller: the runs the plug-in's tuning may use on each scenario.",
)
@_param_options("estimator")
@WORKERS
@JSON
def league_cmd(
    scenarios, suite, plants, plugins, tunable_file, budget, estimator, workers, as_json
):
    """Every built-in law at its tuned gains (each tuned the same way: every gain, one budget,
    one optimizer, one set of limits), and your own with --controller, on every scenario of a
    suite, each on the same N plants: RMS, max |e|, torque RMS, chattering and the saturated
    share, normalized by the proposed law (13) at the paper's gains, with 95 % intervals;
    laws whose intervals overlap share a rank.

    SCENARIOS, if given, replace the suite's with the paper suite's box (a quick look, not a
    frozen suite).  With --estimator other than difference, every run takes that estimator and
    every built-in law that takes one is tuned on the spot with it (--budget, the plug-ins'
    method): the shipped gains were tuned with the differences; adrc, whose observer is its
    own, sits out.  See docs/workbench.md.

    Example: tdetsm league --suite hardware; tdetsm league -c my_law.py:MyLaw --json
    """
    from ..control import foreign
    from ..control.registry import names as builtin_names
    from ..studies import lawtune, league, studies
    from . import report

    if suite is not None and scenarios:
        raise UserInputError("league: give --suite or SCENARIOS, not both")
    if not (lawtune.MIN_BUDGET <= budget <= lawtune.MAX_BUDGET):
        raise UserInputError(
            f"--budget {budget}: give from {lawtune.MIN_BUDGET} to {lawtune.MAX_BUDGET} runs"
        )
    if tunable_file is not None and not plugins:
        raise UserInputError("--tunable: only with --controller FILE.py:Class (the plug-in)")
    for name in scenarios:
        if name not in scenario_names() and not name.endswith(".toml"):
            raise UserInputError(
                f"league {name}: a scenario ({', '.join(scenario_names())}) or a .toml path"
            )
    chosen = (
        league.adhoc_suite(list(scenarios), plants)
        if scenarios
        else league.load_suite(suite or "paper", plants)
    )
    tunable, where = None, ""
    if tunable_file is not None:
        tunable, where = lawtune.read_tunable(tunable_file), f"{tunable_file}: tunable"
    for spec in plugins:
        if spec in builtin_names():
            raise UserInputError(
                f"--controller {spec}: a built-in is in the league already; --controller is "
                "for a plug-in FILE.py:Class"
            )
        if foreign.kind(spec):  # compiled code at its own gains: nothing to tune
            check_controller(spec, "--controller")
        else:
            lawtune.check_plugin(chosen.entries[0].gains, spec, tunable, where)
    with _busy(as_json, "running the league ..."):
        rep = league.league(
            chosen,
            list(plugins),
            budget=budget,
            tunable=tunable,
            tunable_origin=where,
            threads=workers or studies.default_workers(),
            estimator=estimator,
        )
    _emit(rep, as_json, report.print_league)
    _runs_failed(
        [
            f"{t['entry']}: {r['label']} failed on {r['diverged']} plant(s)"
            for t in rep["scenarios"]
            for r in t["rows"]
            if r["status"] == "failed"
        ]
    )


def _write_scenario(write_file: str, text: str) -> None:
    """Whole or not at all: an existing file is replaced only by a complete one
    (paths.write_whole)."""
    write_whole(write_file, text)


def _check_write(write_file: str | None, scenario: str) -> None:
    """--write: a .toml file in a folder that exists, and not the scenario being tuned (the
    file written extends it: over itself, it would extend itself and lose the original)."""
    if not write_file:
        return
    path = Path(write_file)
    if path.suffix != ".toml":
        raise UserInputError(f"--write {write_file}: a scenario file ends in .toml")
    if not path.absolute().parent.is_dir():
        raise UserInputError(f"--write {write_file}: no folder {path.absolute().parent}")
    if path.is_dir():
        raise UserInputError(f"--write {write_file}: is a folder")
    if scenario.endswith(".toml") and path.resolve() == Path(scenario).resolve():
        raise UserInputError(
            f"--write {write_file}: is the scenario being tuned; the file written extends "
            "it, so give another name"
        )


def _tune_law(
    target, robot, law, budget, method, tunable_file, values, write_file, workers, as_json
) -> None:
    """``tune --controller``: lawtune.py's search, reported and written."""
    from ..studies import lawtune, studies
    from . import report

    values = dict(values)
    origin = {k: "--duration" if k == "run.duration" else f"--set {k}" for k in values}
    if robot:
        values["robot.urdf"], origin["robot.urdf"] = robot, "--robot"
    _check_write(write_file, target)
    tunable, where = None, ""
    if tunable_file is not None:
        tunable, where = lawtune.read_tunable(tunable_file), f"{tunable_file}: tunable"
    if ":" in law:
        lawtune.check_plugin(target, law, tunable, where)
    with _busy(as_json, f"tuning {law} on {target} ({budget} runs) ..."):
        rep = lawtune.tune_law(
            target,
            law,
            budget,
            values,
            origin,
            threads=workers or studies.default_workers(),
            method=method,
            tunable=tunable,
            tunable_origin=where,
        )
    if write_file:
        source = target if target in scenario_names() else str(Path(target).absolute())
        text = f"extends = {toml_string(source)}\n"
        if robot:
            text += f"[robot]\nurdf = {toml_string(robot)}\n"
        _write_scenario(write_file, text + lawtune.scenario_tables(rep["gains"]))
        rep["written"] = write_file
    _emit(rep, as_json, report.print_law_tune)
    if write_file and not as_json:
        _say(f"saved: {write_file}")


@cli.command(short_help="Plot saved runs, a batch or a sweep, as the paper's figures.")
@click.argument("paths", nargs=-1, required=True, type=click.Path())
@click.option(
    "--kind",
    type=click.Choice(["tracking", "error", "torque", "tde", "sweep", "batch"]),
    help="Which figure (see docs/experiments.md, Plots).  Default: from what the folder "
    "holds: error for saved runs; for a batch folder, sweep when its grid varies a number, "
    "else batch.",
)
@click.option(
    "--param", help="For --kind sweep: the batch parameter on the x axis (default: the first)."
)
@click.option(
    "--output",
    "-o",
    type=click.Path(dir_okay=False),
    help="Image file, .png, .pdf or .svg (default: KIND.png in the first folder).",
)
def plot(paths, kind, param, output):
    """Plot saved runs (several are overlaid) or a batch folder, as the paper's figures.

    Example: tdetsm plot runs/hsia runs/tsm --kind error -o errors.pdf
    """
    from . import plots

    if output:
        plots.check_output(output)  # before the figure is drawn
    kind = kind or ("sweep" if param else plots.choose_kind(list(paths)))
    fig = plots.figure(list(paths), kind, param)
    target = plots.save(fig, output or Path(paths[0]) / f"{kind}.png")
    _say(str(target))


@cli.command(short_help="Replay saved runs in 3-D: one HTML page, no server, no network.")
@click.argument("runs", nargs=-1, required=True, type=click.Path(), metavar="RUN...")
@click.option(
    "--output",
    "-o",
    type=click.Path(dir_okay=False),
    help="The page, .html or .htm, in a folder that exists (default: replay.html in the "
    "first RUN).",
)
@click.option(
    "--magnify",
    type=float,
    help="Draw the actual path as desired + K (actual - desired).  Default: the largest "
    "error drawn as about a tenth of the path's size (rounded down to 1, 2 or 5 x 10^k).",
)
@click.option(
    "--fps",
    type=float,
    default=60.0,
    show_default=True,
    help="Frames per second of simulated time: saved samples, never interpolated.",
)
@click.option(
    "--layout",
    type=click.Choice(["side", "ghost"]),
    default="side",
    show_default=True,
    help="The runs side by side, or overlaid as ghosts (runs of one robot).",
)
def view(runs, output, magnify, fps, layout):
    """Replay saved runs (`run --out`) in 3-D: the arm, the desired and the actual tool path
    (its error magnified), the joints while they stick, a time slider, play and speed.

    Writes one self-contained HTML file that any browser with WebGL opens from disk.  A
    robot's visual meshes are embedded where its URDF has them (else capsules, said in a
    note).  See docs/viewer.md.

    Example: tdetsm view runs/hsia runs/tsm --output replay.html
    """
    from . import replay

    if output is None and not Path(runs[0]).is_dir():  # saved.py's words for it
        raise UserInputError(f"{printable(runs[0])}: no such folder (a saved run)")
    target = Path(output) if output else Path(runs[0]) / "replay.html"
    replay.check_output(target)  # before any run is read
    replay.check_options(magnify, fps, layout)
    written = replay.write_replay(
        list(runs),
        target,
        magnify=magnify,
        fps=fps,
        layout=layout,
        note=lambda message: click.echo(f"tdetsm: note: {printable(message)}", err=True),
    )
    _say(str(written))


@cli.command(short_help="One run per value of gamma, beta or an M_bar scale.")
@click.argument("scenario", shell_complete=complete_scenario)
@_sweep_options
@click.option("--controller", "-c", type=CONTROLLER, default="tsm", show_default=True)
@_param_options("duration", "payload", "robot", "estimator", brief=True)
@SET
@WORKERS
@JSON
def sweep(scenario, controller, workers, as_json, **opts):
    """One run per value of gamma, beta, an M_bar scale or any numeric key: RMS per column
    against the value.

    gamma = 0 is the sliding-mode law (33), gamma = 1 Jin's law (32).  --param KEY=VALUES
    sweeps any numeric scenario key, a plug-in's control.options included.

    Example: tdetsm sweep scara-circle --gamma 0:1:0.1
    """
    from ..studies import studies
    from . import report

    given = [
        (p.sweep_name, text)
        for p in params.SWEEPABLE
        if (text := opts.pop(f"{p.short_name}_values"))
    ]
    if (text := opts.pop("param_values")) is not None:
        split = _key_and_value(text)
        if split is None:
            raise click.UsageError(
                f"--param {text}: expected KEY=VALUES with a dotted scenario key "
                "(control.k_p=400:2500:300)"
            )
        given.append(split)
    if len(given) != 1:
        flags = ", ".join(p.flag for p in params.SWEEPABLE)
        raise click.UsageError(f"give exactly one of {flags}, --param KEY=VALUES")
    param, text = given[0]
    values = studies.parse_values(text, f"--param {param}" if "." in param else f"--{param}")
    settings = opts.pop("settings")
    # the fixed ones: --duration, --payload, --robot, --estimator, --set
    over, origin = _with_settings(*_overrides(**opts), settings)
    if param in over:
        raise UserInputError(f"--set {param}: it is the swept key (drop it from --set)")
    with _busy(as_json, f"sweeping {param} over {len(values)} values ..."):
        rep = studies.sweep(
            scenario, param, values, over, origin, controller=controller, workers=workers
        )
    _emit(rep, as_json, report.print_sweep)
    _runs_failed([s.partition(": ")[2] for s in rep["status"] if s.startswith("failed: ")])


@cli.command("estimators", short_help="Every law with every state estimator, on the same seeds.")
@click.argument("scenario", shell_complete=complete_scenario)
@click.option(
    "--controllers",
    help="Comma-separated laws (default: the scenario's compare rows and its proposed law).",
)
@click.option(
    "--seeds",
    type=click.IntRange(1, 64),
    default=4,
    show_default=True,
    help="Sensor-noise seeds every candidate runs on (a quantized-only scenario: a 1e-9 rad "
    "dither per seed).",
)
@_param_options("duration", brief=True)
@SET
@WORKERS
@JSON
def estimators_cmd(scenario, controllers, seeds, workers, as_json, **opts):
    """Every law with every estimator at the scenario's gains, on the same seeds: the
    backward difference, Levant's differentiator, the Kalman filter and the Kalman filter with
    the law's torque as its input, each kind's parameter on the same five-decade grid.  Per
    law, RMS per column (mean and spread over the seeds), the ratio to the difference's, the
    chattering and the velocity estimate's lag; each kind shown at its best for the proposed
    law.  See docs/experiments.md#estimators.

    Example: tdetsm estimators puma --seeds 4
    """
    from ..studies import estimation
    from . import report

    over, origin = _with_settings(*_overrides(duration=opts.pop("duration")), opts.pop("settings"))
    names = controller_list(controllers) if controllers else None
    with _busy(as_json, f"running the estimator study on {scenario} ..."):
        rep = estimation.study(scenario, names, seeds, over, origin, workers=workers)
    _emit(rep, as_json, report.print_estimators)


# robustness's range options: flag -> (Python name, help); what each draws is
# robustness.RANGE_OPTIONS' (kept here, where --help reads it without numpy)
RANGES = {
    "--payload": ("payload_range", "Payload, kg, uniform on [LO, HI] (robot.payload)."),
    "--friction": (
        "friction_range",
        "One factor on every friction level, uniform on [LO, HI] (friction.scale).",
    ),
    "--m-bar": ("m_bar_range", "The scenario's M_bar times U(LO, HI) per joint (control.m_bar)."),
    "--delay": ("delay_range", "Actuator delay, s, uniform on [LO, HI] within [0, 2 L]."),
    "--stiffness": (
        "stiffness_range",
        "The drive trains' stiffness times U(LO, HI) per joint (drive.stiffness; a scenario "
        "with [drive], e.g. scara-flex).",
    ),
}


def _range_options(f):
    """robustness's range options, LO:HI each."""
    for flag, (name, text) in reversed(RANGES.items()):
        f = click.option(flag, name, metavar="LO:HI", help=text)(f)
    return f


@cli.command(short_help="Controllers on N plants drawn from a box: share bounded, RMS.")
@click.argument("scenario", shell_complete=complete_scenario)
@click.option(
    "--controllers", help="Comma-separated (default: the scenario's control.controllers)."
)
@click.option(
    "--runs",
    type=click.IntRange(min=1),
    default=32,
    show_default=True,
    help="Plants drawn from the box: seeds 1..N, the same plants for every controller.",
)
@_range_options
@click.option(
    "--box",
    "box_file",
    type=click.Path(dir_okay=False),
    help="A TOML file whose [batch.random] table (a batch file's grammar) is the box, with "
    "[batch.set] for values every run takes; combines with the range options.",
)
@_param_options("duration", "estimator", brief=True)
@SET
@click.option(
    "--plot",
    "plot_file",
    type=click.Path(dir_okay=False),
    help="Also write the figure (every bounded run's RMS per controller, log scale) to this "
    ".png, .pdf or .svg.",
)
@WORKERS
@JSON
def robustness(scenario, controllers, runs, box_file, plot_file, workers, as_json, **opts):
    """The controllers on N plants drawn from a box: per controller the share of runs that
    stay bounded, and over those the median and the worst RMS error per column.

    Run k is seed k: its draws depend on the seed and the key only, so every controller
    meets the same N plants.  Without a range option or --box the box is friction 0.5:1.5
    and M_bar 0.5:1.5.  A diverged run is counted, not an error.  See docs/workbench.md.

    Example: tdetsm robustness puma --controllers hsia,jin,tsm --runs 32 --delay 0:0.002
    """
    from ..studies import robustness as study
    from ..studies import studies
    from . import report

    over, origin = _with_settings(
        *_overrides(duration=opts.pop("duration"), estimator=opts.pop("estimator")),
        opts.pop("settings"),
    )
    ranges = {flag: opts.pop(name) for flag, (name, _) in RANGES.items()}
    names = controller_list(controllers)
    if plot_file:  # refused before the runs: its suffix, its folder
        from . import plots

        plots.check_output(plot_file, "--plot")
    box = study.make_box(ranges, box_file, over, origin)
    planned = study.plan(scenario, box, runs, names)
    count = len(planned.batch.runs)
    console = _console(stderr=True)
    quiet = as_json or not (console.is_terminal and stdout().isatty())
    with report.batch_progress(console, count, 0, quiet) as advance:
        result = study.run_plan(planned, workers or studies.default_workers(), advance)
    rep = result.report()
    if plot_file:  # plots was imported above, where the file was checked
        rep["plot"] = str(plots.save(plots.robustness(rep), plot_file, "--plot"))
    _emit(rep, as_json, report.print_robustness)
    if plot_file and not as_json:
        _say(f"figure: {plot_file}")
    _runs_failed(
        [
            r["reason"]
            for c in rep["controllers"]
            for r in c["not_bounded"]
            if r["status"] == "failed"
        ]
    )
    if not any(c["bounded"] for c in rep["controllers"]):
        first = rep["controllers"][0]["not_bounded"][0]
        click.echo(
            f"tdetsm: every run diverged; {rep['controllers'][0]['controller']}, seed "
            f"{first['seed']}: {first['reason']}",
            err=True,
        )
        sys.exit(1)


@cli.command(short_help="Fit the friction to the paper's Hsia row, then compare.")
@click.argument("scenario", shell_complete=complete_scenario)
@click.option(
    "--max-evals",
    type=click.IntRange(min=2, max=500),
    default=40,
    show_default=True,
    help="Most Hsia runs the fit may take.",
)
@JSON
def calibrate(scenario, max_evals, as_json):
    """Fit the Coulomb friction levels to the paper's Hsia row, then compare every controller.

    Example: tdetsm calibrate puma
    """
    from ..studies import studies
    from . import report

    with _busy(as_json, f"fitting the friction of {scenario} to the paper's Hsia row ..."):
        rep = studies.calibrate(scenario, max_evals=max_evals)
    if as_json:
        _say_json(rep)
        return
    console = _console()
    report.print_comparison(rep, console)
    report.print_fit(rep["fit"], console)


@cli.command(short_help="Every table and gamma sweep of the paper, beside the paper's.")
@click.option(
    "--html",
    "html_file",
    type=click.Path(dir_okay=False),
    help="Also write the report page to this .html file: the tables beside the paper's, "
    "the figures, the calibration, the open choices and the versions, self-contained.",
)
@WORKERS
@JSON
def reproduce(html_file, workers, as_json):
    """Every table of the paper and the gamma sweeps of Figs. 11 and 15, ours beside the paper's.

    Takes about 10 s on 2 cores.  --html FILE also runs Simulation One for Figs. 3 and 5 and
    draws the figures from the same runs (a few seconds more); with --json, the JSON is the
    same and says where the page went ("html").

    Example: tdetsm reproduce --html report.html
    """
    from ..studies import studies
    from . import report

    if html_file:  # refused before anything runs (or is imported): its suffix, its folder
        from . import reportpage

        reportpage.check_path(html_file, "--html")
        from . import reportcontent
    with _busy(
        as_json,
        f"running every table and sweep of the paper on {workers or 'all'} worker processes"
        + (" and drawing the page's figures ..." if html_file else " ..."),
    ):
        if html_file:
            content = reportcontent.gather(workers=workers)
            rep = content.report
        else:
            rep = studies.reproduce(workers=workers)
    if html_file:
        rep["html"] = str(reportpage.write(html_file, reportpage.render(content), "--html"))
    _emit(rep, as_json, report.print_reproduction)
    if html_file and not as_json:
        _say(f"page: {html_file}")


def _console(stderr: bool = False) -> Console:
    """The console of report.py, the one module that imports rich (~40 ms: imported here)."""
    from .report import make_console

    return make_console(stderr=stderr, file=None if stderr else stdout())


def _emit(rep: dict, as_json: bool, printer) -> None:
    """One JSON object on stdout, or the rich rendering of it.  JSON has no inf or NaN: a
    number that is not finite (a diverged run's cost) is null."""
    if as_json:
        _say_json(rep)
    else:
        printer(rep, _console())


def _say_json(value) -> None:
    """One JSON document on stdout: strict JSON, a number that is not finite as null."""
    _say(json.dumps(_finite(value), allow_nan=False))


def _finite(value):
    """``value`` with every float that is not finite replaced by None, recursively."""
    if isinstance(value, float):
        return value if value == value and value not in (float("inf"), float("-inf")) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _busy(quiet: bool, text: str) -> busy:
    """A spinner on stderr while a study runs (quiet with --json or when stderr is no terminal)."""
    from .report import busy

    return busy(text, quiet)


@cli.command(short_help="Time the simulator: real-time factor and where time goes.")
@click.argument("scenarios", nargs=-1, shell_complete=complete_scenario)
@click.option("--controller", "-c", type=CONTROLLER, default="tsm", show_default=True)
@click.option(
    "--duration", type=float, help="Trajectory time to simulate, s (default: each scenario's)."
)
@click.option(
    "--batch",
    "batch_sizes",
    type=click.IntRange(min=1, max=10_000),  # a study of 10 000 runs takes minutes already
    multiple=True,
    help="Also time a gamma x beta x seed study of N runs in batches; repeat for several N.",
)
@click.option(
    "--plugin",
    is_flag=True,
    help="Also time the Python eq. (13) as a plug-in over the compiled plant, against "
    "the Python engine and the all-compiled run.",
)
@click.option(
    "--scaling",
    is_flag=True,
    help="Batches of 1, 10, 100 and 1000 runs on 1 worker and on all cores.",
)
@click.option(
    "--laws",
    is_flag=True,
    help="Also time every built-in law beyond the paper's family (ntsm, sta, asmc, pid, adrc, "
    "ctc, slotine-li): Python objects over the compiled plant.",
)
@click.option(
    "--estimators",
    is_flag=True,
    help="Also time the controller with each estimator but the difference (levant, kalman: "
    "their cost per step beside the difference's).",
)
@WORKERS
@JSON
def bench(
    scenarios,
    controller,
    duration,
    batch_sizes,
    plugin,
    scaling,
    laws,
    estimators,
    workers,
    as_json,
):
    """Benchmark: simulated seconds per wall second, and where the time goes.

    With no SCENARIOS, every shipped scenario.  The compiled core is the installed extension
    (built at install); the time to import it is reported on its own.

    --plugin times the Python eq. (13) as a plug-in over the compiled plant against the
    Python engine and the all-compiled run, in one process (the ratio is the figure).

    --batch N and --scaling time studies whose runs differ in gamma, beta and seed
    (aggregate simulated seconds per wall second, runs per second).

    --laws times each law after the paper, run like a plug-in (its time in step included).

    --estimators times the controller with each estimator (its cost per step: ctrl us).

    Example: tdetsm bench puma sim-two --plugin --scaling
    """
    from ..control import registry
    from ..scenario.scenarios import load_scenario
    from ..studies import bench as benchmark
    from ..studies import studies
    from . import report

    if duration is not None and not duration > 0:
        raise UserInputError(f"--duration {duration:g}: must be > 0 s")
    from ..control.controllers import CONTROLLERS

    if plugin and controller not in CONTROLLERS:
        raise UserInputError(
            f"bench --plugin: times the paper's family compiled against a plug-in; "
            f"--controller {controller} is not compiled (use --laws for the laws after the paper)"
        )
    names = list(scenarios) or [n for n, _ in list_scenarios()]
    for name in names:
        load_scenario(name)  # a bad name fails before anything is timed
    head = benchmark.engine()
    cores = workers or studies.default_workers()
    rows, failed = [], []
    with _busy(as_json, "benchmarking"):
        for name in names:
            extra = [n for n in registry.names() if laws and registry.is_law(n)]
            cases = list(dict.fromkeys([controller, *extra]))
            for law in cases:
                try:
                    rows.append(benchmark.single_case(name, law, duration))
                except SimulationDiverged as exc:  # say which case
                    raise SimulationDiverged(
                        f"bench {name} --controller {law}: {exc}", t=exc.t, joint=exc.joint
                    ) from None
                except PluginError as exc:  # its run failed: the other cases go on
                    failed.append(f"bench {name}: {exc}")
            for kind, keys in benchmark.ESTIMATORS.items() if estimators else ():
                try:
                    rows.append(benchmark.single_case(name, controller, duration, keys))
                except (SimulationDiverged, ScenarioError) as exc:  # this estimator, this arm
                    failed.append(f"bench {name} --estimator {kind}: {exc}")
            if plugin:
                rows.append(benchmark.plugin_case(name, controller, duration))
            for size in batch_sizes:
                rows.append(benchmark.batch_case(name, controller, size, cores, duration))
            if scaling:
                rows.extend(
                    benchmark.scaling_cases(
                        name, controller, workers=sorted({1, cores}), duration=duration
                    )
                )
    if as_json:
        _say_json(dict(head, cases=rows))
    elif rows:
        report.print_bench(head, rows, _console())
    _runs_failed(failed)


def _one_line(message: str) -> str:
    """click's message on one line, a value of over 80 characters shown by its start."""
    words = (w if len(w) <= 80 else f"{w[:40]}...({len(w)} characters)" for w in message.split())
    return " ".join(words)


def _runs_failed(reasons: list[str]) -> None:
    """The rule for runs that failed (a plug-in's failure is its run's, docs/plugins.md):
    the command has printed and written its whole result, failed rows included; then it
    says how many failed and the first reason, in one line, and exits with status 1."""
    if reasons:
        count = f"{len(reasons)} run{'s' if len(reasons) > 1 else ''} failed"
        click.echo(f"tdetsm: {count}; the first: {printable(reasons[0])}", err=True)
        sys.exit(1)


class _Terminated(KeyboardInterrupt):
    """SIGTERM: stopped as Ctrl-C stops, with exit status 143."""


def _on_sigterm(signum, frame) -> None:
    raise _Terminated


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI, turning tdetsm's own errors into one line and an exit status.
    SIGTERM stops it as Ctrl-C does (exit 143, 130 for Ctrl-C); either way no worker process
    is left behind (sandbox.py kills them at exit, and they die with this process)."""
    if threading.current_thread() is threading.main_thread():  # signals are the main thread's
        signal.signal(signal.SIGTERM, _on_sigterm)
    _guarded(argv)


def _guarded(argv: list[str] | None) -> None:
    # NumPy's floating-point warnings are not printed: a number that overflows in a run is
    # judged by the checks on the results (a divergence, exit 1), and a scenario that
    # overflows while it is built is refused (scenarios._built); each says so in one line.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        _main(argv)
    sys.exit(0)


def _main(argv: list[str] | None) -> None:
    try:
        cli.main(args=argv, prog_name="tdetsm", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("tdetsm: aborted", err=True)
        sys.exit(130)
    except click.UsageError as exc:  # a bad option or argument: one line, not the usage block
        where = f"{exc.ctx.command_path}: " if exc.ctx and exc.ctx.command_path != "tdetsm" else ""
        click.echo(f"tdetsm: error: {where}{_one_line(exc.format_message())}", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        click.echo(f"tdetsm: error: {_one_line(exc.format_message())}", err=True)
        sys.exit(exc.exit_code)
    except UserInputError as exc:  # one line, whatever characters the input had
        click.echo(f"tdetsm: error: {printable(str(exc))}", err=True)
        sys.exit(2)
    except SimulationDiverged as exc:
        click.echo(f"tdetsm: {printable(str(exc))}", err=True)
        sys.exit(1)
    except OSError as exc:  # a file that cannot be read or written: its name and the reason
        where = f"{printable(str(exc.filename))}: " if exc.filename else ""
        click.echo(f"tdetsm: error: {where}{exc.strerror or exc}", err=True)
        sys.exit(2)
    except (KeyboardInterrupt, _Interrupted) as exc:
        status = getattr(exc, "status", 143 if isinstance(exc, _Terminated) else 130)
        click.echo("tdetsm: terminated" if status == 143 else "tdetsm: interrupted", err=True)
        sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    main()
