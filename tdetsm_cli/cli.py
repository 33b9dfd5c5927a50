"""The ``tdetsm`` command line: a thin layer over the Python API.

Every user error (a bad option, file or field) prints one line to stderr and exits 2; a run
that diverges prints where and why and exits 1.  ``--json`` prints one JSON object and nothing
else.
"""

from __future__ import annotations

import json
import sys
import time

import click
from rich.console import Console

from . import metrics, report
from .controllers import CONTROLLERS
from .errors import SimulationDiverged, UserInputError
from .robots import describe, known_robots, load_robot
from .scenarios import UNITS, list_scenarios, load_scenario
from .simulation import run_controllers, simulate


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


def _overrides(**options) -> tuple[dict, dict]:
    keys = {"gamma": ("control.gamma", "--gamma"), "beta": ("control.beta", "--beta"),
            "m_bar": ("control.m_bar", "--m-bar"), "duration": ("run.duration", "--duration"),
            "seed": ("run.seed", "--seed"), "plant_step": ("plant.step", "--plant-step")}
    values, origin = {}, {}
    for opt, value in options.items():
        if value is not None:
            dotted, flag = keys[opt]
            values[dotted] = value
            origin[dotted] = flag
    return values, origin


def scenario_options(f):
    """Options shared by run and compare: overrides of the scenario file."""
    for decorator in reversed([
        click.option("--gamma", type=NUMBERS, help="TSM power gamma in [0, 1] (per joint: 0.4,0.6)."),
        click.option("--beta", type=NUMBERS, help="TSM gain beta >= 0 (per joint: 10,15,20)."),
        click.option("--m-bar", "m_bar", type=NUMBERS, help="Diagonal of M_bar, kg m^2, > 0."),
        click.option("--duration", type=float, help="Trajectory time to simulate, s."),
        click.option("--seed", type=click.IntRange(min=0), help="Sensor-noise seed (default: the scenario's)."),
        click.option("--plant-step", "plant_step", type=float, help="Plant integration step, s; must divide L."),
        click.option("--json", "as_json", is_flag=True, help="Print one JSON object and nothing else."),
    ]):
        f = decorator(f)
    return f


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def cli():
    """Model-free tracking control of robot arms: TDE + terminal sliding mode (Jin et al. 2011).

    Example: tdetsm compare sim-two
    """


@cli.command("list")
def list_cmd():
    """List the scenarios, one line each.

    Example: tdetsm list
    """
    for name, desc in list_scenarios():
        click.echo(f"{name:14s} {desc}")


@cli.command()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object and nothing else.")
def robots(as_json):
    """List the robots in urdf/: joints, torque limits, total mass.

    Example: tdetsm robots
    """
    rows = [describe(load_robot(name)) for name in known_robots()]
    if as_json:
        click.echo(json.dumps({"robots": rows}))
        return
    report.print_robots(rows, Console())


@cli.command()
@click.argument("scenario")
@click.option("--controller", "-c", type=click.Choice(list(CONTROLLERS)), default="tsm",
              show_default=True, help="Member of the controller family to run.")
@scenario_options
def run(scenario, controller, as_json, **opts):
    """Run one scenario with one controller and print its tracking errors.

    SCENARIO is a name from `tdetsm list` or a path to a TOML file.

    Example: tdetsm run sim-two --controller jin --beta 20
    """
    values, origin = _overrides(**opts)
    sc = load_scenario(scenario, values, origin)
    res = simulate(sc, controller)
    rep = metrics.report(sc, {controller: res})
    if as_json:
        click.echo(json.dumps(rep))
        return
    info = {"simulated": sc.hold + sc.duration, "wall": res.wall_time}
    report.print_run(rep, info, Console())


@cli.command()
@click.argument("scenario")
@click.option("--controllers", help="Comma-separated rows (default: the scenario's control.controllers).")
@scenario_options
def compare(scenario, controllers, as_json, **opts):
    """Compare the controllers on the same plant: RMS error per joint, beside the paper's.

    SCENARIO is a name from `tdetsm list` or a path to a TOML file.

    Example: tdetsm compare sim-two --json
    """
    values, origin = _overrides(**opts)
    sc = load_scenario(scenario, values, origin)
    names = None
    if controllers:
        names = [c.strip() for c in controllers.split(",")]
        bad = [c for c in names if c not in CONTROLLERS]
        if bad:
            raise click.BadParameter(f"unknown controller {bad[0]!r} (one of {', '.join(CONTROLLERS)})",
                                     param_hint="--controllers")
    console = Console(stderr=True)
    if as_json:
        outcomes = run_controllers(sc, names)
    else:
        with console.status(f"simulating {sc.name} ..."):
            outcomes = run_controllers(sc, names)
    rep = metrics.report(sc, outcomes)
    if as_json:
        click.echo(json.dumps(rep))
        return
    report.print_comparison(rep, Console())


@cli.command()
@click.argument("scenarios", nargs=-1)
@click.option("--controller", "-c", type=click.Choice(list(CONTROLLERS)), default="tsm", show_default=True)
@click.option("--duration", type=float, help="Trajectory time to simulate, s (default: each scenario's).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object and nothing else.")
def bench(scenarios, controller, duration, as_json):
    """Benchmark: simulated seconds per wall second, and where the time goes.

    With no SCENARIOS, every shipped scenario.

    Example: tdetsm bench sim-two --duration 5
    """
    from .simulation import simulate as _simulate

    names = list(scenarios) or [n for n, _ in list_scenarios()]
    rows = []
    for name in names:
        values = {"run.duration": duration} if duration else {}
        sc = load_scenario(name, values, {"run.duration": "--duration"})
        t0 = time.perf_counter()
        res = _simulate(sc, controller)
        wall = time.perf_counter() - t0
        prof = _simulate(sc, controller, profile=True)
        total = sum(prof.timings.values())
        simulated = sc.hold + sc.duration
        steps = int(round(simulated / sc.plant_step))
        rows.append({
            "scenario": sc.name, "controller": controller, "plant_steps": steps,
            "simulated": simulated, "wall": wall, "realtime_factor": simulated / wall,
            "steps_per_s": steps / wall, "check_rms": res.rms().tolist(),
            "shares": {k: v / total for k, v in prof.timings.items()},
        })
    if as_json:
        click.echo(json.dumps({"bench": rows}))
        return
    report.print_bench(rows, Console())


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI, turning tdetsm's own errors into one line and an exit status."""
    try:
        cli.main(args=argv, prog_name="tdetsm", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("tdetsm: aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except UserInputError as exc:
        click.echo(f"tdetsm: error: {exc}", err=True)
        sys.exit(2)
    except SimulationDiverged as exc:
        click.echo(f"tdetsm: {exc}", err=True)
        sys.exit(1)
    except KeyboardInterrupt:
        click.echo("tdetsm: interrupted", err=True)
        sys.exit(130)
    sys.exit(0)


if __name__ == "__main__":  # pragma: no cover
    main()
