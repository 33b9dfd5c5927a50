"""What a law declares about its gains, how a table of them is checked, and sig().

A law's own gains (``GAINS``) are ``Gain`` records: a name, an SI unit, one sentence of help,
a default (None: derived in the law's ``resolve`` from other gains, or required there), the
bounds a value must lie in, whether it is given per joint and whether it must be an integer.
``check`` turns one table of them (``[control.NAME]``, a mapping name -> number or list) into
(n,) float arrays, raising ``GainError(key, message)`` for an unknown key, a value of the wrong
length, a non-finite value or one outside its bounds.  Cross-gain constraints (ntsm's
1 < p/q < 2, ...) are the law's ``resolve``, which raises the same error.

sig(x)^a = |x|^a sgn(x) with sgn(0) = 0, so sig(0)^a = 0 for every a >= 0 (a = 0 gives
sgn(x)) and nothing is divided: an exponent below 1 is not singular at 0, where its slope is
infinite but its value is 0.  The laws inline this on Python floats for speed; ``sig`` here is
the same arithmetic, for the tests and for readers.

Imports numpy, math and dataclasses only: nothing here knows a model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

INF = math.inf


class GainError(ValueError):
    """A gain that is not allowed: ``key`` is its name, ``message`` says what is allowed."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message


@dataclass(frozen=True)
class Gain:
    """One own gain of a law.

    name : the key in ``[control.NAME]`` and the keyword of ``Law``.
    unit : SI, as a string ("1/s", "N m/rad", "1" for a pure number).
    help : one sentence, with the bounds.
    default : a float, or None (derived in ``resolve`` from other gains, or required there).
    bounds : (lo, lo_open, hi, hi_open); lo and hi may be -inf and inf.  A value must be
        finite unless a bound at infinity is closed.
    per_joint : the scenario gives one number for every joint or a list of n (True), or one
        number only (False); either way it is stored as an (n,) array.
    integer : every value must be a whole number.
    search : how ``tdetsm tune --budget`` searches it (lawtune.py): ("scale", a, b), its
        starting value times a factor in [a, b], log-uniform; ("range", a, b), one value in
        [a, b] on every joint; ("log", a, b), one value in [a, b] on every joint, drawn
        log-uniformly (0 < a < b; for a gain whose start may be 0, as ctc's k_i, or whose
        range spans decades); ("times", other, a, b), the gain ``other``'s value times one
        factor in [a, b] (ntsm's p from q); None, not searched (it keeps its value).
    """

    name: str
    unit: str
    help: str
    default: float | None
    bounds: tuple[float, bool, float, bool] = (-INF, True, INF, True)
    per_joint: bool = True
    integer: bool = False
    search: tuple | None = None

    def interval(self) -> str:
        """The bounds as an interval, e.g. "(0, inf)", "[0, 1]"."""
        lo, lo_open, hi, hi_open = self.bounds
        return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"

    def allows(self, x: float) -> bool:
        """Whether one value lies in the bounds (and is whole, if ``integer``)."""
        lo, lo_open, hi, hi_open = self.bounds
        if math.isnan(x) or (math.isinf(x) and x not in (lo, hi)):
            return False
        if x < lo or (lo_open and x == lo) or x > hi or (hi_open and x == hi):
            return False
        return not self.integer or x == math.floor(x)

    def check(self, value, n: int) -> np.ndarray:
        """``value`` (a number, or a list of n when ``per_joint``) as an (n,) float array;
        GainError naming this gain when it is not allowed."""
        items = value if isinstance(value, list) else [value]
        if any(isinstance(x, (bool, str, list, dict)) for x in items):
            raise GainError(self.name, f"must be a number or a list of numbers, got {value!r}")
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise GainError(self.name, f"must be a number, got {value!r}") from None
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        elif not self.per_joint:
            raise GainError(self.name, f"must be one number (for every joint), got {value!r}")
        elif arr.shape != (n,):
            raise GainError(
                self.name, f"must be one number or a list of {n} (one per joint), got {value!r}"
            )
        for j, x in enumerate(arr.tolist()):
            if not self.allows(x):
                kind = "a whole number" if self.integer else "a number"
                where = "" if n == 1 else f" on joint {j + 1}"
                raise GainError(self.name, f"must be {kind} in {self.interval()}, got {x:g}{where}")
        return arr


def check(gains: tuple[Gain, ...], n: int, table: dict[str, object]) -> dict[str, np.ndarray]:
    """A table of own gains checked against ``gains``: name -> (n,) array, the given ones
    only (a default is filled by the law's ``resolve``, not here).  GainError names an unknown
    key or the first gain that is not allowed."""
    known = {g.name: g for g in gains}
    for key in table:
        if key not in known:
            raise GainError(key, f"not a gain of this law (it takes: {', '.join(known)})")
    return {key: known[key].check(value, n) for key, value in table.items()}


def defaults(gains: tuple[Gain, ...], n: int, own: dict[str, np.ndarray]) -> dict:
    """``own`` with every gain that has a float default and is absent filled with it."""
    out = dict(own)
    for g in gains:
        if g.name not in out and g.default is not None:
            out[g.name] = np.full(n, float(g.default))
    return out


def sgn(x: float) -> float:
    """sgn(x): 1, -1, or x itself at 0 (so sgn(0) = 0, and NaN stays NaN)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else x)


def sig(x: float, a: float) -> float:
    """sig(x)^a = |x|^a sgn(x); 0 at x = 0 for every a >= 0, with no division."""
    return abs(x) ** a * sgn(x)
