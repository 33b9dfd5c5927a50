"""Write docs/api.md, the Python API, from the public names' signatures and docstrings.

    python tools/gen_api_docs.py           # (re)write docs/api.md
    python tools/gen_api_docs.py --check   # exit 1 if docs/api.md is not what it would write

The public names are ``tdetsm_cli.__all__``; for a class, its public methods and properties
too.  tests/test_docs.py holds docs/api.md to this, and tests/test_api.py holds every public
name to a docstring and type hints.
"""

from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "docs" / "api.md"

HEAD = """# The Python API

Generated from the code by `python tools/gen_api_docs.py` (a test holds this file to it). The
command line is a thin layer over these; every value is in SI units (rad, m, s, N m), each
result says its unit where it gives one.

```python
from tdetsm_cli import load_scenario, simulate

sc = load_scenario("sim-two", {"control.gamma": 0.6})  # dotted overrides, validated
result = simulate(sc, "tsm")
result                  # SimulationResult(scenario='sim-two', ..., rms=[...] rad)
result.rms()            # rad per column, the true error over the trajectory
result.to_dict()        # every figure with its unit, as --json gives a row
result.to_pandas()      # the time series (needs pandas, which tdetsm does not install)
```

A plug-in spec (`"my_law.py:MyLaw"`) runs in a worker process, as on the command line; an
object with `reset` and `step` runs in this process ([plugins.md](plugins.md)).
"""


def public_members(cls) -> list[tuple[str, object]]:
    """A class's own public methods and properties, in the order the class defines them."""
    out = []
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(value, property) or inspect.isfunction(value):
            out.append((name, value))
    return out


def _paragraph(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    return doc.split("\n\n")[0].replace("\n", " ")


def _signature(obj) -> str:
    try:
        return str(inspect.signature(obj))
    except (TypeError, ValueError):
        return ""


def generate() -> str:
    import tdetsm_cli

    lines = [HEAD]
    for name in tdetsm_cli.__all__:
        obj = getattr(tdetsm_cli, name)
        if inspect.isclass(obj):
            kind = "exception" if issubclass(obj, BaseException) else "class"
            lines += [f"## `{name}` ({kind})", "", _paragraph(obj), ""]
            for member, value in public_members(obj):
                if isinstance(value, property):
                    lines.append(f"- `{member}` (property): {_paragraph(value)}")
                else:
                    lines.append(f"- `{member}{_signature(value)}`: {_paragraph(value)}")
            lines.append("")
        elif callable(obj):
            lines += [f"## `{name}{_signature(obj)}`", "", _paragraph(obj), ""]
        else:
            lines += [
                f"## `{name}`",
                "",
                f"A {type(obj).__name__}: {', '.join(map(str, obj))}.",
                "",
            ]
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    text = generate()
    if args.check:
        return 0 if TARGET.exists() and TARGET.read_text(encoding="utf-8") == text else 1
    TARGET.write_text(text, encoding="utf-8")
    print(f"wrote {TARGET.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
