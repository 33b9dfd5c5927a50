"""The Python API (docs/api.md): every public name documented and typed, result objects with a
short repr, units and a dict form."""

from __future__ import annotations

import inspect
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from test_docs import tool

import tdetsm_cli
from tdetsm_cli import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]


def _gen():
    return tool("gen_api_docs")


def _typed(fn) -> list[str]:
    """The parameters (and "return") of ``fn`` without a type hint."""
    sig = inspect.signature(fn)
    missing = [
        p for p, v in sig.parameters.items() if v.annotation is v.empty and p not in ("self", "cls")
    ]
    return missing + (["return"] if sig.return_annotation is sig.empty else [])


def test_every_public_name_has_a_docstring_and_type_hints():
    gen = _gen()
    for name in tdetsm_cli.__all__:
        obj = getattr(tdetsm_cli, name)
        if inspect.isclass(obj):
            assert inspect.getdoc(obj), name
            for member, value in gen.public_members(obj):
                what = value.fget if isinstance(value, property) else value
                assert inspect.getdoc(what), f"{name}.{member}: no docstring"
                assert not _typed(what), f"{name}.{member}: no type hint for {_typed(what)}"
        elif inspect.isfunction(obj):
            assert inspect.getdoc(obj), name
            assert not _typed(obj), f"{name}: no type hint for {_typed(obj)}"


def test_docs_api_md_is_the_generated_reference():
    assert (ROOT / "docs" / "api.md").read_text(encoding="utf-8") == _gen().generate(), (
        "run python tools/gen_api_docs.py"
    )


def test_the_package_says_it_is_typed():
    assert (Path(tdetsm_cli.__file__).parent / "py.typed").is_file()


@pytest.fixture(scope="module")
def result():
    return simulate(load_scenario("sim-two", {"run.duration": 0.3}), "tsm")


def test_a_result_has_a_short_repr_with_its_unit(result):
    text = repr(result)
    assert len(text) < 200 and text.startswith("SimulationResult(scenario='sim-two'")
    assert text.endswith(" rad)") and "array" not in text


def test_to_dict_is_every_figure_with_its_unit_and_is_json(result):
    d = json.loads(json.dumps(result.to_dict()))
    assert d["rms"] == {"value": result.rms().tolist(), "unit": "rad"}
    assert (
        d["tau_rms"]["unit"] == "N m" and d["chattering"]["value"] == result.chattering().tolist()
    )
    assert d["instants"] == result.t.shape[0] and d["joints"] == list(result.joint_names)
    cart = simulate(load_scenario("scara-circle", {"run.duration": 0.3}), "tsm")
    assert cart.to_dict()["rms"]["unit"] == "m" and cart.output_unit == "m"


def test_to_pandas_names_the_package_it_needs_or_gives_the_series(result, monkeypatch):
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match=r"pip install pandas"):
            result.to_pandas()
        return
    frame = result.to_pandas()
    assert np.array_equal(frame.index.to_numpy(), result.t)
    assert np.array_equal(frame["tau[q1]"].to_numpy(), result.tau[:, 0])
    monkeypatch.setitem(sys.modules, "pandas", None)  # as where it is not installed
    with pytest.raises(ImportError, match=r"pip install pandas"):
        result.to_pandas()
