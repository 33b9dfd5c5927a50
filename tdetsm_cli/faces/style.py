"""One colour per controller, the same in every figure (plots.py), the 3-D replay and the
report page: a reader who learns that the proposed law is red keeps that across all of them.

The paper's family in the order of its figures (Hsia's law, Jin's, the proposed one), then
the laws after the paper and the baselines; anything else (a plug-in) takes the next colour
of a fixed cycle by its first appearance, so two runs of one figure never share a colour.
Each controller's own colour is declared with it (controllers.py for the paper's family, its
module's COLOUR for a law); plots.py, the report page and the replay's page generator read
them here.
"""

from __future__ import annotations

from ..control import registry

CYCLE: tuple[str, ...] = ("#1F77B4", "#2CA02C", "#9467BD", "#17BECF", "#BCBD22", "#FF7F0E")
DESIRED = "#444444"  # the reference: dashed dark grey everywhere


def colours(names: list[str]) -> list[str]:
    """A colour per name: the controller's own where it has one, else the next of CYCLE not
    yet taken in this list (names repeat their colour)."""
    out: list[str] = []
    seen: dict[str, str] = {}
    for name in names:
        own = registry.colour(name)
        if own is not None:
            out.append(own)
            continue
        if name not in seen:
            free = [c for c in CYCLE if c not in out and c not in seen.values()]
            seen[name] = free[0] if free else CYCLE[len(seen) % len(CYCLE)]
        out.append(seen[name])
    return out
