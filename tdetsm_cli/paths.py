"""Where the URDFs and scenario files live.

Installed from a wheel they travel inside the package (``tdetsm_cli/data/``); run from a
source checkout they are the repository's top-level ``urdf/`` and ``scenarios/`` folders.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_dir(kind: str) -> Path:
    """Folder holding the ``kind`` files (``"urdf"`` or ``"scenarios"``)."""
    packaged = _PACKAGE / "data" / kind
    if packaged.is_dir():
        return packaged
    return _PACKAGE.parent / kind


def shipped_names(kind: str, suffix: str) -> list[str]:
    """Names (file stems) of the shipped ``kind`` files."""
    return sorted(p.stem for p in data_dir(kind).glob(f"*{suffix}"))


def resolve(kind: str, name_or_path: str | Path, suffix: str, error: type[Exception]) -> Path:
    """A shipped file by name (``"sim-two"``), or a path to a file of that suffix.

    Raises ``error`` naming the missing file, or listing the shipped names.
    """
    candidate = Path(name_or_path)
    if candidate.suffix == suffix or candidate.exists():
        if not candidate.is_file():
            raise error(f"{candidate}: no such file")
        return candidate
    shipped = data_dir(kind) / f"{name_or_path}{suffix}"
    if shipped.is_file():
        return shipped
    what = {"urdf": "robot", "scenarios": "scenario"}.get(kind, kind)
    raise error(unknown(what, str(name_or_path), shipped_names(kind, suffix), suffix))


def unknown(what: str, name: str, known: list[str], suffix: str) -> str:
    """The message for a name that is none of ``known``: the nearest one first where one is
    close (difflib's ratio >= 0.6), then the list."""
    import difflib

    near = difflib.get_close_matches(name, known, n=1)
    hint = f"did you mean {near[0]!r}? " if near else ""
    return (
        f"unknown {what} {name!r}: {hint}known {what}s are {', '.join(known)}, "
        f"or give a path to a {suffix} file"
    )
