"""Where the URDFs and scenario files live.

Installed from a wheel they travel inside the package (``tdetsm_cli/data/``); run from a
source checkout they are the repository's top-level ``urdf/`` and ``scenarios/`` folders.

``read_toml`` reads a user's TOML file (a scenario, an ``extends`` target, a batch file) so
that no file can crash it: the size is checked with stat before reading, the bytes must be
UTF-8, the nesting is counted before tomllib parses (its parser recurses), and every error is
one line naming the file (and the key, where there is one).
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

# A user's TOML file is at most 1 MiB: the shipped scenarios are 2-5 kB and a batch file a
# few hundred bytes; tomllib takes ~0.4 s a MiB (a 50 MB file took a minute to refuse), and
# checked with stat a bigger one is refused before a byte is read.
MAX_FILE_BYTES = 1 << 20
# Arrays, inline tables and tables nested at most 32 deep (the shipped files reach 3): tomllib
# recurses once per level of arrays and inline tables and fails near 1000, and every reader
# after it walks the tables recursively too.
MAX_NESTING = 32
# A scenario extends at most 15 others: a chain of 16 files (the shipped ones use 2).
MAX_EXTENDS = 16
# TOML's integers are 64-bit (the spec has a parser refuse what it cannot hold losslessly);
# a longer one would turn into an OverflowError where a float is made of it.
_INT_RANGE = (-(2**63), 2**63 - 1)

_PACKAGE = Path(__file__).resolve().parent.parent  # tdetsm_cli/, this file in scenario/


_IN_REPOSITORY = {"examples": Path("docs") / "examples"}  # where a kind lives in a checkout


def data_dir(kind: str) -> Path:
    """Folder holding the ``kind`` files (``"urdf"``, ``"scenarios"`` or ``"examples"``):
    the installed package's data (CMakeLists.txt installs them), else the checkout's."""
    packaged = _PACKAGE / "data" / kind
    if packaged.is_dir():
        return packaged
    return _PACKAGE.parent / _IN_REPOSITORY.get(kind, Path(kind))


def shipped_names(kind: str, suffix: str) -> list[str]:
    """Names (file stems) of the shipped ``kind`` files."""
    return sorted(p.stem for p in data_dir(kind).glob(f"*{suffix}"))


def resolve(kind: str, name_or_path: str | Path, suffix: str, error: type[Exception]) -> Path:
    """A shipped file by name (``"sim-two"``), or a path to a file of that suffix.

    Raises ``error`` naming the missing file, or listing the shipped names.
    """
    candidate = Path(name_or_path)
    try:  # a NUL byte (ValueError) or a name too long (OSError) is a name that is no file
        if candidate.suffix == suffix or candidate.exists():
            if not candidate.is_file():
                what = (
                    "not a regular file"
                    if candidate.exists()
                    else "a symbolic link to nothing, or in a loop"
                    if candidate.is_symlink()
                    else "no such file"
                )
                raise error(f"{show_path(candidate)}: {what}")
            return candidate
        shipped = data_dir(kind) / f"{name_or_path}{suffix}"
        if shipped.is_file():
            return shipped
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise error(f"{show_path(candidate)}: cannot be read ({reason})") from None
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


def printable(text: str) -> str:
    """``text`` with its unprintable characters escaped (a newline as \\n): what an error
    shows of a name or key a user wrote, so that the error stays one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def show_path(path: str | Path) -> str:
    """A path as an error names it (one line, whatever its characters)."""
    return printable(str(path))


def read_toml(path: str | Path, error: type[Exception], kind: str = "scenario file") -> dict:
    """The tables of a user's TOML file, or ``error`` (one line naming the file): not a
    regular file, larger than MAX_FILE_BYTES (from stat, before reading), not UTF-8, nested
    deeper than MAX_NESTING (counted before parsing), not TOML, or an integer past 64 bits.
    ``kind`` names the file in the size message ("scenario file", "batch file")."""
    shown = show_path(path)
    try:
        info = Path(path).stat()  # before open: opening a FIFO would wait for a writer
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{shown}: not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise error(_too_big(shown, info.st_size, kind))
        with open(path, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)  # /proc files stat as 0 bytes
    except OSError as exc:
        raise error(f"{shown}: cannot be read ({exc.strerror or exc})") from None
    except ValueError as exc:  # a NUL byte in the name
        raise error(f"{shown}: cannot be read ({exc})") from None
    if len(data) > MAX_FILE_BYTES:
        raise error(_too_big(shown, len(data), kind, more=True))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{shown}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
            f"a {kind} is TOML, UTF-8 encoded"
        ) from None
    depth, at = nesting(text, MAX_NESTING)
    if depth > MAX_NESTING:
        line = text.count("\n", 0, at) + 1
        raise error(f"{shown}: line {line}: {_nested_message()}")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{shown}: not valid TOML ({printable(str(exc))})") from None
    except RecursionError:  # the scan above should have caught it: the same words
        raise error(f"{shown}: {_nested_message()}") from None
    except ValueError as exc:  # Python's limit on the digits of an integer
        raise error(f"{shown}: not valid TOML ({str(exc).split(':')[0]})") from None
    problem = check_tree(doc, MAX_NESTING)
    if problem:
        raise error(f"{shown}: {problem}")
    return doc


def _too_big(shown: str, size: int, kind: str, more: bool = False) -> str:
    return (
        f"{shown}: {'more than ' if more else ''}{size:,} bytes; a {kind} is at most "
        f"{MAX_FILE_BYTES:,} bytes (1 MiB)"
    )


def _nested_message() -> str:
    return f"arrays or tables nested deeper than {MAX_NESTING} levels; at most {MAX_NESTING}"


# What the nesting scan stops at: a string's opening quotes, a comment, a bracket or brace.
_SCAN = re.compile(r"\"\"\"|'''|[\"'#\[\]{}]")
# Where each kind of string ends, matched from just after its opening quotes (TOML 1.0: a
# basic string's escapes, up to two quotes more before a multi-line string's closing three).
_STRING_END = {
    '"': re.compile(r'(?:[^"\\\n]|\\.)*+"'),
    "'": re.compile(r"[^'\n]*+'"),
    '"""': re.compile(r'(?:[^"\\]|\\[\s\S]|"(?!""))*+""""{0,2}'),
    "'''": re.compile(r"(?:[^']|'(?!''))*+''''{0,2}"),
}


def nesting(text: str, cap: int) -> tuple[int, int]:
    """The deepest nesting of ``[`` and ``{`` outside strings and comments, and the offset
    where it is first reached; the scan stops once past ``cap``.  An unterminated string ends
    the scan (tomllib refuses the file there, before any deeper level)."""
    depth = most = at = 0
    pos = 0
    while (m := _SCAN.search(text, pos)) is not None:
        token, pos = m.group(), m.end()
        if token in "[{":
            depth += 1
            if depth > most:
                most, at = depth, m.start()
                if most > cap:
                    break
        elif token in "]}":
            depth = max(0, depth - 1)
        elif token == "#":
            end = text.find("\n", pos)
            if end < 0:
                break
            pos = end + 1
        else:
            string = _STRING_END[token].match(text, pos)
            if string is None:
                break
            pos = string.end()
    return most, at


def check_tree(doc: dict, cap: int) -> str | None:
    """What is wrong with parsed TOML that the text scan cannot see: tables nested deeper than
    ``cap`` by dotted keys (``a.b.c... = 1``), or an integer outside 64 bits; None if nothing.
    Walked with a stack, not recursively."""
    stack: list[tuple[Any, int, str]] = [(doc, 0, "")]
    while stack:
        value, depth, where = stack.pop()
        if depth > cap and isinstance(value, (dict, list)):
            return f"{_short(where)}: {_nested_message()}"
        if isinstance(value, dict):
            for k, v in value.items():
                stack.append((v, depth + 1, f"{where}.{k}" if where else k))
        elif isinstance(value, list):
            for i, v in enumerate(value):
                stack.append((v, depth + 1, f"{where}[{i}]"))
        elif (
            isinstance(value, int)
            and not isinstance(value, bool)
            and not _INT_RANGE[0] <= value <= _INT_RANGE[1]
        ):
            digits = len(str(abs(value)))
            return f"{_short(where)}: an integer of {digits} digits; integers are 64-bit"
    return None


def _short(where: str) -> str:
    """A dotted key as an error names it: printable, its middle cut past 80 characters."""
    where = printable(where)
    return where if len(where) <= 80 else f"{where[:40]}...{where[-37:]}"


@contextlib.contextmanager
def writing(path: str | Path) -> Iterator[None]:
    """OS errors while writing ``path`` name it: a full disk (ENOSPC) comes without a file
    name, and the CLI prints an OSError as "FILE: reason"."""
    try:
        yield
    except OSError as exc:
        if exc.filename is not None:
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc


def write_whole(path: str | Path, text: str) -> None:
    """Write a whole text file or leave the old one: a temporary file beside it, synced,
    then renamed over it; removed on failure; an OS error names the file (``writing``)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with writing(path):
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string: quotes, backslashes and control characters escaped
    (JSON's escapes are TOML's, and DEL too must be escaped)."""
    import json

    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")
