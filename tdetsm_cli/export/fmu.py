"""An exported law as an FMI 2.0 co-simulation FMU: modelDescription.xml, the binary for this
computer (compiled here with the system's C compiler), and the sources for any other.

The FMU's variables are the plug-in protocol's (c/fmi2.c has their numbering): inputs
``y[j]``, ``q_d[j]``, ``qd_d[j]``, ``qdd_d[j]``, ``tau_prev[j]`` and outputs ``tau[j]``,
j = 1 .. n, all Real, in the order of protocol.STEP_INPUTS; ``--controller law.fmu`` reads
any FMU named so (control/foreign.py).  The FMU is reproducible: the same law gives the same
bytes (its GUID a hash of its sources and description, its zip's dates fixed).
"""

from __future__ import annotations

import hashlib
import io
import platform
import shutil
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ..control.foreign import CFLAGS, compile_shared, compiler
from ..control.protocol import STEP_INPUTS
from ..errors import UserInputError

FMI_C = Path(__file__).parent / "c" / "fmi2.c"
SOURCES = ("fmi2.c", "law.c", "td_law.c")
HEADERS = ("law.h", "td_law.h", "td_config.h", "law_guid.h")
MEANING = {
    "y": "measured position, rad (m for a prismatic joint)",
    "q_d": "desired position, rad",
    "qd_d": "desired velocity, rad/s",
    "qdd_d": "desired acceleration, rad/s^2",
    "tau_prev": "torque applied over the last period (tau0 at initialization), N m",
    "tau": "the law's torque, N m (held over the period after doStep)",
}


def platform_folder() -> str:
    """FMI 2.0's name for this computer's binaries; UserInputError where none can be made
    (another platform, or no C compiler to make it with)."""
    if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
        cc = compiler()
        if shutil.which(cc[0]) is None:
            raise UserInputError(
                f"--target fmu: no C compiler {cc[0]} ($CC or cc) to build the FMU's binary"
            )
        return "linux64"
    raise UserInputError(
        f"--target fmu: builds its binary for linux64 only, not {sys.platform} "
        f"{platform.machine()} (its sources/ build anywhere)"
    )


def identifier(controller: str) -> str:
    """The FMU's modelIdentifier (and its binary's name): a C identifier."""
    return "tdetsm_" + controller.replace("-", "_")


def model_description(ident: str, guid: str, sc, controller: str, description: str) -> str:
    n = sc.n
    rows = []
    joints = list(sc.robot.joint_names)
    for b, name in enumerate((*STEP_INPUTS, "tau")):
        for j in range(n):
            vr = b * n + j
            if name == "tau":
                kind = 'causality="output" variability="discrete" initial="exact"'
            else:
                kind = 'causality="input" variability="continuous"'
            text = quoteattr(f"{MEANING[name]}; joint {joints[j]}")
            rows.append(
                f'    <ScalarVariable name="{name}[{j + 1}]" valueReference="{vr}" {kind}\n'
                f'      description={text}><Real start="0"/></ScalarVariable>'
            )
    first_out = len(STEP_INPUTS) * n
    outputs = "\n".join(f'      <Unknown index="{first_out + j + 1}"/>' for j in range(n))
    files = "\n".join(f'      <File name="{f}"/>' for f in SOURCES)
    from .. import __version__

    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{ident}" guid="{guid}"
  description={quoteattr(description)}
  generationTool="tdetsm {__version__}" variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="false"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
{files}
    </SourceFiles>
  </CoSimulation>
  <DefaultExperiment startTime="0" stepSize="{float(sc.gains.period)!r}"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


def package(files: dict, sc, controller: str, header: list[str]) -> dict:
    """name -> bytes of the FMU folder: ``<identifier>.fmu`` (the law's C of ``files``, the
    wrapper, its description, its binary) and the golden vectors."""
    folder = platform_folder()
    ident = identifier(controller)
    sources = {k: files[k] for k in ("law.c", "law.h", "td_law.c", "td_law.h", "td_config.h")}
    sources["fmi2.c"] = FMI_C.read_bytes()
    description = " ".join(header)
    digest = hashlib.sha256()
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + sources[name] + b"\0")
    digest.update(model_description(ident, "", sc, controller, description).encode())
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=4)) + "}"
    sources["law_guid.h"] = (
        "/* The GUID of this FMU (its modelDescription.xml's), a hash of its sources. */\n"
        f'#define LAW_GUID "{guid}"\n'
    ).encode()
    binary = _compile(sources, ident)
    entries = {"modelDescription.xml": model_description(ident, guid, sc, controller, description)}
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(_info("modelDescription.xml"), entries["modelDescription.xml"])
        z.writestr(_info(f"binaries/{folder}/{ident}.so", 0o755), binary)
        for name in sorted(sources):
            z.writestr(_info(f"sources/{name}"), sources[name])
    return {f"{ident}.fmu": out.getvalue(), "golden.bin": files["golden.bin"]}


def _info(name: str, mode: int = 0o644) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = mode << 16
    return info


def _compile(sources: dict, ident: str) -> bytes:
    """The FMU's shared library for this computer, from ``sources``, with the core's flags
    and every warning an error."""
    with tempfile.TemporaryDirectory(prefix="tdetsm-fmu-") as tmp:
        for name, data in sources.items():
            Path(tmp, name).write_bytes(data)
        so = Path(tmp, f"{ident}.so")
        strict = ("-Wall", "-Wextra", "-Werror", "-pedantic", *CFLAGS)
        failed = compile_shared([Path(tmp, s) for s in SOURCES], Path(tmp), so, strict)
        if failed:
            raise UserInputError(f"--target fmu: the FMU's binary: {failed}")
        return so.read_bytes()
