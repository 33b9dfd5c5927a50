"""What tdetsm ships, by name: the scenarios (and their descriptions) and the robots.

Read without numpy or Pinocchio, so that ``tdetsm list``, the command line's name checks and
its shell completion start fast.  ``scenarios`` and ``robots`` import these (and offer them
under the same names).
"""

from __future__ import annotations

import functools
from pathlib import Path

from ..errors import ScenarioError
from .paths import MAX_EXTENDS, data_dir, printable, resolve, shipped_names, show_path

# ---------------------------------------------------------------------------------------
# Scenarios: the TOML files, read and merged along their ``extends`` (validated in scenarios)


def scenario_names() -> list[str]:
    return shipped_names("scenarios", ".toml")


def list_scenarios() -> list[tuple[str, str]]:
    """(name, one-line description) of every shipped scenario."""
    out = []
    for name in scenario_names():
        path = data_dir("scenarios") / f"{name}.toml"
        try:
            raw = read_merged(path, set())
            desc = str(raw.get("description", ""))
        except ScenarioError as exc:
            desc = f"(invalid: {exc})"
        out.append((name, desc))
    return out


def resolve_scenario(name_or_path: str | Path) -> Path:
    return resolve("scenarios", name_or_path, ".toml", ScenarioError)


def read_toml(path: Path) -> dict:
    """paths.read_toml (size, encoding and nesting checked first) for the listing."""
    from .paths import read_toml as checked

    return checked(path, ScenarioError, "scenario file")


def merge(base: dict, child: dict) -> dict:
    """Child over base, table by table; a table whose ``kind`` changes is replaced whole."""
    out = dict(base)
    for key, value in child.items():
        if (
            isinstance(value, dict)
            and isinstance(out.get(key), dict)
            and value.get("kind", out[key].get("kind")) == out[key].get("kind")
        ):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def read_merged(path: Path, seen: set) -> dict:
    """The file's tables over those of the scenario it ``extends`` (and so on up, at most
    MAX_EXTENDS files); ``seen`` holds the files already in the chain (resolved)."""
    chain = []  # the file, its parent, its parent's parent, ...
    current = path
    while True:
        raw = read_toml(current)
        parent = raw.pop("extends", None)
        chain.append(raw)
        if parent is None:
            break
        where = show_path(current)
        if not isinstance(parent, str):
            raise ScenarioError(
                f"{where}: extends: must be a scenario name or path, got {_show(parent)}"
            )
        try:
            parent_path = resolve_scenario(
                parent if not parent.endswith(".toml") else current.parent / parent
            )
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: extends: {exc}") from None
        key = parent_path.resolve()
        if key in seen:
            raise ScenarioError(f"{where}: extends: {parent!r} extends itself in a loop")
        if len(chain) >= MAX_EXTENDS:
            raise ScenarioError(
                f"{show_path(path)}: extends: a chain of more than {MAX_EXTENDS} files "
                f"(at {where}); a scenario extends at most {MAX_EXTENDS - 1} others"
            )
        seen.add(key)
        current = parent_path
    merged = chain.pop()
    while chain:
        merged = merge(merged, chain.pop())
    return merged


def _show(value) -> str:
    text = printable(repr(value))
    return text if len(text) <= 60 else text[:57] + "..."


# ---------------------------------------------------------------------------------------
# Robots: urdf/'s and the installed example-robot-data's arms

# Fixed-base arms of example-robot-data: name -> the URDF under its robots/ folder.  Recent
# releases ship the files without a Python loader; they are found through the installed
# distribution's file list (``erd_root``).
ERD_ARMS = {
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "kinova": "kinova_description/robots/kinova.urdf",
    "z1": "z1_description/urdf/z1.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
}


@functools.cache  # its file list has ~1000 entries, and every robot name asks
def erd_root() -> Path | None:
    """The installed example-robot-data's ``robots/`` folder, or None."""
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return None
    for f in dist.files or []:
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "robots" in parts:
            i = parts.index("robots")
            root = Path(str(dist.locate_file(Path(*parts[: i + 1]))))
            if root.is_dir():
                return root
    return None


def erd_arms() -> dict[str, Path]:
    """The example-robot-data arms present on this machine: name -> URDF."""
    root = erd_root()
    if root is None:
        return {}
    return {name: root / rel for name, rel in ERD_ARMS.items() if (root / rel).is_file()}


def known_robots() -> list[str]:
    """Names of the robots tdetsm knows: the URDFs in ``urdf/``, then example-robot-data's."""
    return shipped_names("urdf", ".urdf") + [n for n in ERD_ARMS if n in erd_arms()]
