"""What the commands print for people: one module imports rich, the tables are whole at 80
columns (no header cut to "...", no number split over lines), and NO_COLOR means no escape
code at all, even on a terminal."""

from __future__ import annotations

import ast
import io
import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner
from rich.console import Console
from rich.table import Table

import tdetsm_cli
from tdetsm_cli.faces import report
from tdetsm_cli.faces.cli import cli

PACKAGE = Path(tdetsm_cli.__file__).parent
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")


def invoke(*args, env=None):
    """``tdetsm ARGS`` in this process at 80 columns, without NO_COLOR unless ``env`` sets it:
    the output, after checking the command succeeded."""
    base = {"COLUMNS": "80", "NO_COLOR": None, "FORCE_COLOR": None}
    result = CliRunner().invoke(cli, list(args), env={**base, **(env or {})})
    assert result.exit_code == 0, (result.output, result.exception)
    return result.output


def rich_importers() -> list[str]:
    """The package's modules that import rich, at any depth of their code."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and node.level == 0
                else []
            )
            if any(n == "rich" or n.startswith("rich.") for n in names):
                found.append(path.relative_to(PACKAGE).as_posix())
                break
    return found


def test_only_report_imports_rich():
    assert rich_importers() == ["faces/report.py"]


def whole(text: str, width: int = 80) -> list[str]:
    """The lines of ``text``, checked: none wider than ``width``, none with a cut cell."""
    lines = text.splitlines()
    assert "…" not in text, text
    assert max(len(line) for line in lines) <= width, text
    return lines


def numbers_on_lines(lines: list[str]) -> set[str]:
    return {m for line in lines for m in NUMBER.findall(line)}


@pytest.mark.parametrize(
    "args",
    [
        ("compare", "puma", "--payload", "2.15", "--duration", "2"),
        ("compare", "scara-chaotic", "--duration", "1"),
    ],
)
def test_a_comparison_is_whole_at_80_columns(args):
    """Every value of the --json report (RMS, ratios, the paper's, after start-up) is on one
    line of the table as printed, each header whole."""
    lines = whole(invoke(*args))
    rep = json.loads(invoke(*args, "--json"))
    printed = numbers_on_lines(lines)
    expected = set()
    for row in rep["rows"]:
        expected |= {report._fmt(x) for x in row["rms"] + row["rms_after_startup"]}
        expected |= {report._fmt(x, 3) for x in row["ratio"]}
        expected |= {report._fmt(x) for x in row.get("paper_rms") or []}
        expected |= {report._fmt(x, 3) for x in row.get("paper_ratio") or []}
    assert expected - printed == set(), "\n".join(lines)
    head = next(line for line in lines if "controller" in line)
    assert all(f" {c} " in head and f" x {c} " in head for c in rep["columns"]), head


def test_a_comparison_too_wide_turns_to_a_row_per_column():
    rep = json.loads(invoke("compare", "puma", "--payload", "2.15", "--duration", "1", "--json"))
    out = io.StringIO()
    report.print_comparison(rep, Console(file=out, width=60))
    lines = whole(out.getvalue(), 60)
    for row in rep["rows"]:  # each RMS beside its column's name
        for c, x in zip(rep["columns"], row["rms"], strict=True):
            assert any(f" {c} " in line and f" {report._fmt(x)} " in line for line in lines)


def test_run_sweep_and_robots_are_whole_at_80_columns():
    whole(invoke("run", "track", "--robot", "panda", "--duration", "0.3"))
    whole(invoke("sweep", "sim-two", "--gamma", "0:1:0.5", "--duration", "0.5"))
    lines = whole(invoke("robots"))
    assert any("panda_finger_joint2" in line for line in lines)


def test_summarize_and_batch_tables_are_whole_at_80_columns(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(
        "[batch]\nscenario = 'sim-two'\ncontrollers = ['hsia', 'tsm']\nseeds = [1, 2]\n"
        "[batch.set]\nduration = 0.4\nhold = 0.2\n[batch.grid]\ngamma = [0.3, 0.6]\n"
        "beta = [[10.0, 10.0], [20.0, 20.0]]\n"
    )
    whole(invoke("batch", str(study), "--out", str(tmp_path / "res"), "--dry-run"))
    table, done = invoke("batch", str(study), "--out", str(tmp_path / "res")).rsplit("\n", 2)[:2]
    whole(table)  # the last line, the count of runs and the results' path, is no table
    assert done.startswith("16 runs done now")
    lines = whole(invoke("summarize", str(tmp_path / "res")))
    head = next(line for line in lines if "controller" in line)
    assert "gamma" in head and "beta" in head and "duration" not in head  # the same everywhere
    assert any("duration = 0.4, hold = 0.2" in line for line in lines)
    rep = json.loads(invoke("summarize", str(tmp_path / "res"), "--json"))
    printed = numbers_on_lines(lines)
    for g in rep["groups"]:
        for st in g["rms"].values():
            assert f"{st['mean']:.4g}" in printed


def bench_rows() -> tuple[dict, list[dict]]:
    shares = {"dynamics": 0.8, "friction": 0.06, "controller": 0.03, "sensor": 0.01}
    single = {
        "name": "scara-chaotic",
        "controller": "tsm-lpf",
        "sim_seconds": 5.0,
        "wall_seconds": 0.0123,
        "realtime_factor": 406.5,
        "controller_us_per_step": 0.03,
        "shares": dict(shares, bookkeeping=0.1),
    }
    plugin = {
        "case": "plug-in",
        "name": "scara-chaotic",
        "controller": "tsm",
        "python_us_per_period": 252.4,
        "plugin_us_per_period": 18.7,
        "compiled_us_per_period": 9.5,
        "plugin_speedup_over_python": 12.9,
        "plugin_speedup_range": [10.6, 21.1],
        "max_q_difference_rad": 9.7e-17,
    }
    batch = {
        "name": "scara-chaotic",
        "controller": "tsm",
        "runs": 1000,
        "workers": 2,
        "finished": 1000,
        "wall_seconds": 12.5,
        "runs_per_second": 80.1,
        "realtime_factor": 400.0,
        "mean_run_seconds": 0.0247,
        "worker_use": 0.934,
        "build_share": 0.021,
    }
    return {"load_seconds": 0.01}, [single, plugin, batch]


def test_bench_tables_are_whole_at_80_columns():
    out = io.StringIO()
    report.print_bench(*bench_rows(), Console(file=out, width=80))
    text = out.getvalue()
    lines = whole(text)
    single = ("406", "0.012", "252.4", "12.9x", "10.6-21.1", "9.7e-17")
    for value in (*single, "80.1", "80 %", "0.025", "93 %", "2.1 %"):
        assert any(value in line for line in lines), value
    assert "(continued)" in text  # the times and the shares: two tables of the case each


def test_a_table_too_wide_is_printed_in_parts_that_repeat_its_keys():
    table = Table(title="wide", caption="the caption")
    table.add_column("key")
    for i in range(12):
        table.add_column(f"column {i}", justify="right")
    table.add_row("row", *(f"{1000.5 + i:.1f}" for i in range(12)))
    out = io.StringIO()
    report.print_table(report.keep_values(table), Console(file=out, width=50))
    lines = whole(out.getvalue(), 50)
    assert sum(line.startswith("│ row") for line in lines) > 1  # the key in every part
    assert {f"{1000.5 + i:.1f}" for i in range(12)} <= numbers_on_lines(lines)
    assert out.getvalue().count("the caption") == 1


def test_no_color_means_no_escape_code_even_on_a_terminal():
    coloured = invoke("robots", env={"FORCE_COLOR": "1"})
    assert "\x1b[" in coloured  # the test can fail: a forced terminal gets styles
    plain = invoke("robots", env={"FORCE_COLOR": "1", "NO_COLOR": "1"})
    assert "\x1b" not in plain and "panda" in plain


def test_no_color_console_prints_styles_as_plain_text(monkeypatch):
    from rich.text import Text

    monkeypatch.setenv("NO_COLOR", "1")
    monkeypatch.setenv("FORCE_COLOR", "1")
    console = report.make_console()
    out = io.StringIO()
    console.file = out
    assert console.is_terminal
    console.print(
        Text.assemble(
            ("bold", "bold"), " ", ("italic", "italic"), " ", ("1.5", "dim"), " ", ("red", "red")
        )
    )
    console.rule("rule")
    assert "\x1b" not in out.getvalue() and "bold italic 1.5 red" in out.getvalue()
    monkeypatch.delenv("NO_COLOR")
    out = io.StringIO()
    console = report.make_console()
    console.file = out
    console.print(report.styled("bold", "bold"))
    assert "\x1b[1m" in out.getvalue()


@pytest.mark.parametrize(
    "name", ["[/]", "[bold red]x", ":thumbs_up:", "[link=file:///etc/passwd]click[/link]"]
)
def test_the_console_prints_every_name_as_written(name):
    """Names are not markup: no style, no emoji, no link is made of them (issue 22, 5)."""
    console = report.make_console()
    out = io.StringIO()
    console.file = out
    console.print(name)
    table = report.Table(title=name)
    table.add_column(name)
    table.add_row(name)
    report.print_table(table, console)
    text = out.getvalue()
    assert text.count(name) >= 3 and "\x1b]8" not in text and "\U0001f44d" not in text
