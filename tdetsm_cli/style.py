"""One colour per controller, the same in every figure (plots.py), the 3-D replay and the
report page: a reader who learns that the proposed law is red keeps that across all of them.

The paper's family in the order of its figures (Hsia's law, Jin's, the proposed one), then
the laws after the paper and the baselines; anything else (a plug-in) takes the next colour
of a fixed cycle by its first appearance, so two runs of one figure never share a colour.
This module imports nothing: plots.py, the report page and the replay's page generator
read it.
"""

from __future__ import annotations

# hex sRGB; chosen to stay apart for the common colour-vision deficiencies (Okabe-Ito based)
CONTROLLER_COLOURS: dict[str, str] = {
    "hsia": "#0072B2",  # blue
    "jin": "#009E73",  # green
    "smc": "#56B4E9",  # sky blue
    "tsm": "#D55E00",  # vermilion: the proposed law
    "tsm-lpf": "#CC79A7",  # purple
    "ntsm": "#E69F00",  # orange
    "sta": "#8C564B",  # brown
    "asmc": "#F0E442",  # yellow
    "pid": "#7F7F7F",  # grey: a baseline
    "adrc": "#882255",  # wine: a baseline
    "ctc": "#000000",  # black: the model-based baseline
    "slotine-li": "#332288",  # indigo: the model-based adaptive baseline
}
CYCLE: tuple[str, ...] = ("#1F77B4", "#2CA02C", "#9467BD", "#17BECF", "#BCBD22", "#FF7F0E")
DESIRED = "#444444"  # the reference: dashed dark grey everywhere


def colours(names: list[str]) -> list[str]:
    """A colour per name: the controller's own where it has one, else the next of CYCLE not
    yet taken in this list (names repeat their colour)."""
    out: list[str] = []
    seen: dict[str, str] = {}
    for name in names:
        if name in CONTROLLER_COLOURS:
            out.append(CONTROLLER_COLOURS[name])
            continue
        if name not in seen:
            free = [c for c in CYCLE if c not in out and c not in seen.values()]
            seen[name] = free[0] if free else CYCLE[len(seen) % len(CYCLE)]
        out.append(seen[name])
    return out
