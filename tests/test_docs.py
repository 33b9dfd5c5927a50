"""The docs against the code: docs/cli.md is the generated --help, and every `tdetsm ...`
command line that README.md (and docs/) quote names a real command and real options."""

from __future__ import annotations

import importlib.util
import re
import shlex
from pathlib import Path

import click
import pytest

from tdetsm_cli.faces.cli import cli

ROOT = Path(__file__).resolve().parent.parent
SHELL_FENCES = {"sh", "bash", "shell", "console", "zsh"}
FENCE = re.compile(r"^```([\w-]*)\s*$")


def tool(name: str):
    """The module of tools/NAME.py (the tools are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _generator():
    return tool("gen_cli_docs")


def test_cli_md_is_the_generated_help():
    gen = _generator()
    current = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    assert current == gen.generate(), (
        "docs/cli.md differs from the commands' --help: run python tools/gen_cli_docs.py"
    )


def test_workbench_md_holds_the_generated_boxes_and_league_tables():
    """docs/workbench.md's search boxes are the code's, its league tables the shipped league
    output's (docs/league/SUITE.json; tests/test_workbench.py holds that to the league)."""
    gen = tool("gen_league_docs")
    current = (ROOT / "docs" / "workbench.md").read_text(encoding="utf-8")
    assert current == gen.generate(current), "run python tools/gen_league_docs.py"
    assert "<!-- BEGIN league-paper -->" in current and "<!-- BEGIN boxes -->" in current


def test_readme_holds_the_generated_results():
    """README.md's results table and the figures its bullets quote come from the shipped
    reproduction (docs/reproduce.json; tests/test_experiments.py holds that to the runs)."""
    gen = tool("gen_results_docs")
    current = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "<!-- BEGIN results -->" in current
    assert current == gen.generate(current), "run python tools/gen_results_docs.py"


def test_experiments_md_holds_the_generated_tables():
    """docs/experiments.md's tables of the paper's experiments and the findings under them
    come from the same shipped reproduction, one block per scenario it holds."""
    gen = tool("gen_results_docs")
    current = (ROOT / "docs" / "experiments.md").read_text(encoding="utf-8")
    for t in gen._reproduction()["tables"]:
        assert f"<!-- BEGIN table-{t['scenario']} -->" in current
    assert current == gen.generate_experiments(current), "run python tools/gen_results_docs.py"


def test_generator_check_mode(tmp_path, monkeypatch):
    gen = _generator()
    monkeypatch.setattr(gen, "ROOT", tmp_path)
    monkeypatch.setattr(gen, "TARGET", tmp_path / "cli.md")
    assert gen.main(["--check"]) == 1  # missing
    (tmp_path / "cli.md").write_text(gen.generate() + "stale\n", encoding="utf-8")
    assert gen.main(["--check"]) == 1
    assert gen.main([]) == 0
    assert gen.main(["--check"]) == 0


def shell_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line) of the fenced shell blocks of a Markdown text; a line ending in a
    backslash is joined with the next."""
    out, fence, pending = [], None, None
    for number, line in enumerate(text.splitlines(), 1):
        m = FENCE.match(line.strip())
        if m:
            fence = None if fence is not None else m.group(1).lower()
            continue
        if fence not in SHELL_FENCES:
            continue
        if pending is not None:
            line = pending[1] + " " + line.strip()
            number = pending[0]
            pending = None
        if line.rstrip().endswith("\\"):
            pending = (number, line.rstrip()[:-1])
            continue
        out.append((number, line))
    return out


def tdetsm_commands(text: str) -> list[tuple[int, list[str]]]:
    """Every command line of the shell blocks that runs tdetsm: (line number, its words)."""
    found = []
    for number, line in shell_lines(text):
        line = re.sub(r"^\s*\$\s+", "", line)  # a prompt
        try:
            words = shlex.split(line, comments=True)
        except ValueError as exc:
            pytest.fail(f"line {number}: cannot be split as shell words ({exc}): {line}")
        segment: list[str] = []
        for word in [*words, "&&"]:
            if word in ("&&", "||", ";", "|"):
                if segment and segment[0] == "tdetsm":
                    found.append((number, segment))
                segment = []
            else:
                segment.append(word)
    return found


def option_names(command: click.Command, ctx: click.Context) -> set[str]:
    names = set()
    for param in command.get_params(ctx):
        if isinstance(param, click.Option):
            names.update(param.opts)
            names.update(param.secondary_opts)
    return names


def check_command(where: str, words: list[str]) -> list[str]:
    """What is wrong with one `tdetsm ...` command line (nothing: an empty list)."""
    root = click.Context(cli, info_name="tdetsm", **cli.context_settings)
    rest = words[1:]
    if not rest:
        return []
    if rest[0].startswith("-"):
        command, ctx, args = cli, root, rest
    else:
        command = cli.get_command(root, rest[0])
        if command is None:
            return [f"{where}: {' '.join(words)}: no command {rest[0]!r}"]
        ctx = click.Context(command, info_name=rest[0], parent=root)
        args = rest[1:]
    known = option_names(command, ctx)
    problems = []
    for word in args:
        if word == "--":
            break
        name = word.split("=", 1)[0]
        if re.fullmatch(r"--[A-Za-z][\w-]*|-[A-Za-z]", name) and name not in known:
            problems.append(f"{where}: {' '.join(words)}: {command.name} has no option {name}")
    return problems


def test_the_checker_catches_a_wrong_command():
    assert check_command("x", ["tdetsm", "compare", "sim-two", "--workers", "2"]) == []
    assert check_command("x", ["tdetsm", "--version"]) == []
    assert check_command("x", ["tdetsm", "comapre", "sim-two"])
    assert check_command("x", ["tdetsm", "run", "sim-two", "--gama", "0.4"])
    assert check_command("x", ["tdetsm", "--verbose"])
    lines = tdetsm_commands(
        "```sh\ntdetsm list && tdetsm run puma --out x  # a comment --no\n```\n"
    )
    assert lines == [(2, ["tdetsm", "list"]), (2, ["tdetsm", "run", "puma", "--out", "x"])]


def test_readme_commands_are_real():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    commands = tdetsm_commands(text)
    assert len(commands) >= 10, "README.md: expected its shell blocks to show the commands"
    shown = {words[1] for _, words in commands if len(words) > 1}
    problems = [p for n, words in commands for p in check_command(f"README.md:{n}", words)]
    assert not problems, "\n".join(problems)
    assert {"run", "compare", "sweep", "tune", "batch", "plot", "reproduce"} <= shown


@pytest.mark.parametrize("doc", sorted(p.name for p in (ROOT / "docs").glob("*.md")))
def test_docs_commands_are_real(doc):
    text = (ROOT / "docs" / doc).read_text(encoding="utf-8")
    problems = [
        p for n, words in tdetsm_commands(text) for p in check_command(f"docs/{doc}:{n}", words)
    ]
    assert not problems, "\n".join(problems)


def test_every_laws_gain_is_documented_with_its_unit_and_default():
    """docs/scenarios.md's [control.NAME] table is generated from the laws' declarations
    (tools/gen_scenario_docs.py): a row per gain of every law, with the unit, the default and
    the help the code declares."""
    from tdetsm_cli.control import registry

    gen = tool("gen_scenario_docs")
    current = (ROOT / "docs" / "scenarios.md").read_text(encoding="utf-8")
    assert "<!-- BEGIN law-gains -->" in current
    assert current == gen.generate(current), "run python tools/gen_scenario_docs.py"
    for name in registry.names():  # the generator covers every law's every gain
        for g in registry.gains_of(name):
            assert f"| `{name}.{g.name}` | {g.unit} |" in current, (name, g.name)
