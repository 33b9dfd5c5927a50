"""Print the include folder of the pin wheel's cmeel prefix (CMakeLists.txt runs this).

The pin wheel installs Pinocchio (and cmeel-eigen, cmeel-boost their headers) under
<site-packages>/cmeel.prefix; the folder is found on sys.path without importing pinocchio.
"""

import importlib.util
import sys
from pathlib import Path


def include() -> Path | None:
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "include"
        if (candidate / "pinocchio").is_dir():
            return candidate
    spec = importlib.util.find_spec("pinocchio")  # <prefix>/lib/pythonX.Y/site-packages/pinocchio
    if spec and spec.origin:
        candidate = Path(spec.origin).resolve().parents[4] / "include"
        if (candidate / "pinocchio").is_dir():
            return candidate
    return None


if __name__ == "__main__":
    found = include()
    if found is None:
        sys.exit("tdetsm: Pinocchio's headers are not on this Python's path (pip install pin)")
    print(found)
