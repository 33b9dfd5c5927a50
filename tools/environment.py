"""What a run computes with: the versions of the libraries, the CPU's kernels, the C library.

    python tools/environment.py

A chaotic stick-slip run turns round-off into visible differences, and round-off depends on
more than tdetsm's code: the versions pip chose (numpy, scipy, pin), the CPU features the
libraries dispatch on (glibc picks FMA or plain kernels for exp and pow, numpy its SIMD
kernels) and the C library itself.  CI prints this before its tests, so that a figure that
differs between two machines can be traced (issue 23).
"""

from __future__ import annotations

import os
import platform
from importlib import metadata
from pathlib import Path

PACKAGES = ("tdetsm", "numpy", "scipy", "pin", "example-robot-data")  # the run-time ones
FEATURES = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl")


def cpu() -> tuple[str, list[str]]:
    """The CPU's model name and which of FEATURES it has (from /proc/cpuinfo, where there)."""
    info = Path("/proc/cpuinfo")
    if not info.exists():
        return platform.processor() or "unknown", []
    text = info.read_text(errors="replace")
    model = next((line.split(":", 1)[1].strip() for line in text.splitlines()
                  if line.startswith("model name")), "unknown")  # fmt: skip
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines()
                  if line.startswith("flags")), [])  # fmt: skip
    return model, [f for f in FEATURES if f in flags]


def main() -> int:
    for name in PACKAGES:
        try:
            version = metadata.version(name)
        except metadata.PackageNotFoundError:
            version = "not installed"
        print(f"{name:20s} {version}")
    print(f"{'python':20s} {platform.python_version()} ({platform.machine()})")
    print(f"{'libc':20s} {' '.join(platform.libc_ver())}")
    model, features = cpu()
    print(f"{'cpu':20s} {model}; {os.cpu_count()} cores; {' '.join(features) or 'none of'} ")
    for var in ("GLIBC_TUNABLES", "NPY_DISABLE_CPU_FEATURES"):
        if os.environ.get(var):
            print(f"{var:20s} {os.environ[var]}")
    try:
        import numpy as np

        found = np._core._multiarray_umath.__cpu_features__  # type: ignore[attr-defined]
        print(f"{'numpy dispatches on':20s} " + " ".join(k for k, v in found.items() if v))
    except Exception:  # numpy's private table moved: the rest stands
        pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
