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
