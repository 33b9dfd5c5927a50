"""tdetsm export (issue 26): the C it writes is the code the simulator runs.

Held here: the exported C compiles under gcc -std=c99 -Wall -Wextra -Werror -pedantic and
replays a run's golden vectors to the bit in double, within the stated bound in float; the
export loaded back as a controller (its folder, its law.c, its FMU) gives the built-in run's
torques to the bit over a whole puma run; the FMU passes fmpy's validation and co-simulates
the golden vectors; on an emulated Cortex-M the same test passes (tests skip, saying why,
where the tools are not installed); bad input is one line and exit 2 with nothing written.
"""

import json
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from test_cli import tdetsm

from tdetsm_cli.control.foreign import FmuLaw, factory, fmu_ports
from tdetsm_cli.errors import PluginSpecError, UserInputError
from tdetsm_cli.export import export_law, golden
from tdetsm_cli.export.targets import TARGETS
from tdetsm_cli.loop.engines import simulate
from tdetsm_cli.scenario.scenarios import load_scenario

CC = shutil.which("cc") and shutil.which("make")
needs_cc = pytest.mark.skipif(not CC, reason="no C compiler (cc) or make on this machine")
try:
    import fmpy  # noqa: F401

    FMPY = True
except ImportError:
    FMPY = False
needs_fmpy = pytest.mark.skipif(not FMPY, reason="fmpy is not installed (pip install fmpy)")
ARM = CC and shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm")
needs_arm = pytest.mark.skipif(
    not ARM,
    reason="no arm-none-eabi-gcc or qemu-system-arm (apt-get install gcc-arm-none-eabi "
    "libnewlib-arm-none-eabi qemu-system-arm)",
)


@pytest.fixture(scope="module")
def puma():
    return load_scenario("puma")


@pytest.fixture(scope="module")
def builtin(puma):
    return simulate(puma, "tsm")


@pytest.fixture(scope="module")
def exported(tmp_path_factory, puma):
    """puma's proposed law exported in double, golden vectors from a whole run."""
    return export_law(puma, "tsm", tmp_path_factory.mktemp("x") / "law")


def make_test(folder: Path, timeout: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["make", "-C", str(folder), "test"], capture_output=True, text=True, timeout=timeout
    )


def largest_errors(output: str) -> list[float]:
    """Each joint's largest error, N m, from test_law's report."""
    return [float(x) for x in re.findall(r"largest error (\S+) N m", output)]


@needs_cc
def test_exported_c_compiles_strictly_and_replays_a_run_to_the_bit(exported):
    """make test compiles with -std=c99 -Wall -Wextra -Werror -pedantic (the Makefile's flags,
    checked here) and replays all 21,001 samples of puma's run: every torque equal to the
    bit, on the computer that made the run (the same source, flags and libm)."""
    makefile = (exported.folder / "Makefile").read_text()
    assert "-std=c99 -Wall -Wextra -Werror -pedantic" in makefile
    done = make_test(exported.folder)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "PASS" in done.stdout and "21001 samples, 3 joints, double" in done.stdout
    assert largest_errors(done.stdout) == [0.0, 0.0, 0.0]


def test_the_exported_law_is_the_simulators_source(exported):
    """One source: td_law.c and td_law.h are the package's files byte for byte, and the
    manifest's hashes are the files'."""
    core = Path(__import__("tdetsm_cli").__file__).parent / "core" / "law"
    for name in ("td_law.c", "td_law.h"):
        assert (exported.folder / name).read_bytes() == (core / name).read_bytes()
    manifest = json.loads((exported.folder / "law.json").read_text())
    import hashlib

    for name, digest in manifest["sha256"].items():
        assert hashlib.sha256((exported.folder / name).read_bytes()).hexdigest() == digest
    assert manifest["n"] == 3 and manifest["period"] == 0.001 and manifest["controller"] == "tsm"


def test_golden_vectors_are_the_runs(exported, builtin):
    """The golden file holds the run's measurements, reference, applied torque one period
    back (zero, the cold start, at the first sample) and commanded torque."""
    rec, tol_d, tol_f = golden.read(exported.folder / "golden.bin")
    assert np.array_equal(rec["y"], builtin.y) and np.array_equal(rec["tau"], builtin.tau_cmd)
    assert np.array_equal(rec["qdd_d"], builtin.qdd_des)
    assert np.array_equal(rec["tau_prev"][1:], builtin.tau[:-1]) and not rec["tau_prev"][0].any()
    scale = np.max(np.abs(builtin.tau_cmd), axis=0)
    assert np.allclose(tol_d, 1e-12 * scale) and np.all(tol_f > tol_d)


@needs_cc
def test_the_exported_law_runs_in_the_simulator_to_the_bit(exported, builtin, puma):
    """--controller DIR and DIR/law.c: compiled with the system's cc and stepped on the plant,
    the exported law gives the built-in run's torques, and so its whole run, to the bit."""
    for spec in (str(exported.folder), str(exported.folder / "law.c")):
        run = simulate(puma, spec)
        for name in ("tau_cmd", "tau", "q", "y"):
            assert np.array_equal(getattr(run, name), getattr(builtin, name)), (spec, name)


@needs_cc
@pytest.mark.parametrize(
    "controller, settings",
    [
        ("hsia", {}),
        ("smc", {}),
        ("tsm-lpf", {"control.lpf_cutoff": 300.0}),
        ("jin", {"estimator.kind": "kalman"}),
        ("tsm", {"estimator.kind": "kalman", "estimator.input": "torque"}),
        ("tsm", {"estimator.kind": "levant"}),
    ],
)
def test_every_member_and_estimator_exports_to_the_bit(tmp_path, controller, settings):
    """Each member of the family and each estimator: the exported law run in the simulator is
    the built-in one, bit for bit (2 s of puma)."""
    sc = load_scenario("puma", {"run.duration": 2.0, **settings})
    done = export_law(sc, controller, tmp_path / "law")
    a, b = simulate(sc, controller), simulate(sc, str(done.folder))
    assert np.array_equal(a.tau_cmd, b.tau_cmd)


@needs_cc
def test_float_replays_within_its_stated_bound(tmp_path):
    """In float the replay differs from the run (it is float: not zero) and stays within the
    bound golden.py states; its closed loop tracks as well as double's to 10 %."""
    sc = load_scenario("puma", {"run.duration": 4.0})
    done = export_law(sc, "tsm", tmp_path / "law", precision="float")
    assert "#define TD_FLOAT 1" in (done.folder / "td_config.h").read_text()
    out = make_test(done.folder)
    assert out.returncode == 0 and "PASS" in out.stdout, out.stdout + out.stderr
    errors = largest_errors(out.stdout)
    assert all(e > 0 for e in errors)
    run_f, run_d = simulate(sc, str(done.folder)), simulate(sc, "tsm")
    assert np.all(np.abs(run_f.rms() / run_d.rms() - 1.0) < 0.1)


@needs_cc
def test_a_replay_that_differs_fails(tmp_path):
    """The test program can fail: a golden torque moved by 1e-9 of its scale (above the
    double tolerance of 1e-12) makes make test exit non-zero, naming the sample."""
    sc = load_scenario("puma", {"run.duration": 0.5})
    done = export_law(sc, "jin", tmp_path / "law")
    path = done.folder / "golden.bin"
    rec, tol_d, tol_f = golden.read(path)
    rec = {k: v.copy() for k, v in rec.items()}
    rec["tau"][100, 1] *= 1.0 + 1e-9
    path.write_bytes(golden.encode(rec, tol_d, tol_f))
    out = make_test(done.folder)
    assert out.returncode != 0 and "sample 100 joint 2" in out.stdout and "FAIL" in out.stdout


def test_export_from_a_saved_run(tmp_path):
    """--from RUN: the saved run's scenario and controller, its torques the golden ones; a
    saved run of another controller than the one asked for is refused."""
    folder = tmp_path / "run"
    got = tdetsm(
        "run", "puma", "-c", "jin", "--duration", "0.5", "--out", str(folder), cwd=tmp_path
    )
    assert got.returncode == 0, got.stderr
    got = tdetsm(
        "export", "--from", str(folder), "-o", str(tmp_path / "law"), "--json", cwd=tmp_path
    )
    assert got.returncode == 0, got.stderr
    rep = json.loads(got.stdout)
    assert rep["controller"] == "jin" and rep["golden_samples"] == 1501
    rec, _, _ = golden.read(tmp_path / "law" / "golden.bin")
    assert np.array_equal(rec["tau"], np.load(folder / "run.npz")["tau_cmd"])
    got = tdetsm(
        "export", "--from", str(folder), "-c", "tsm", "-o", str(tmp_path / "x"), cwd=tmp_path
    )
    assert got.returncode == 2 and not (tmp_path / "x").exists()
    assert "a run of controller 'jin', not 'tsm'" in got.stderr


def test_an_export_is_the_same_bytes_again(tmp_path):
    """Same scenario, same law: the same files, the FMU's zip included (its GUID a hash, its
    dates fixed)."""
    sc = load_scenario("puma", {"run.duration": 0.2})
    for target in ("c99", "fmu") if CC else ("c99",):
        a = export_law(sc, "tsm", tmp_path / f"a-{target}", target=target)
        b = export_law(sc, "tsm", tmp_path / f"b-{target}", target=target)
        for name in a.files:
            assert (a.folder / name).read_bytes() == (b.folder / name).read_bytes(), name


@needs_cc
@needs_fmpy
def test_the_fmu_validates_and_cosimulates_the_golden_vectors(tmp_path, builtin, puma):
    """--target fmu: fmpy finds no problem in it; stepped by fmpy through every sample of
    puma's run open loop (inputs set, doStep(t, L), torques read) it gives the golden torques
    within 1e-12 of each joint's scale (here: to the bit); run on the plant
    (--controller law.fmu), the built-in run's torques to the bit."""
    from fmpy.validation import validate_fmu

    done = export_law(puma, "tsm", tmp_path / "fmu", target="fmu")
    fmu = done.folder / "tdetsm_tsm.fmu"
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as z:
        assert (
            "sources/td_law.c" in z.namelist() and "binaries/linux64/tdetsm_tsm.so" in z.namelist()
        )
    rec, tol_d, _ = golden.read(done.folder / "golden.bin")
    law = factory(str(fmu))(3, 0.001)
    law.reset(rec["y"][0], rec["tau_prev"][0])
    tau = np.array(
        [law.step(*(rec[f][k] for f in golden.FIELDS[:5])) for k in range(len(rec["y"]))]
    )
    assert np.all(np.abs(tau - rec["tau"]) <= tol_d)
    assert np.array_equal(tau, rec["tau"])
    run = simulate(puma, str(fmu))
    assert np.array_equal(run.tau_cmd, builtin.tau_cmd)


def _fmu_with(tmp_path: Path, source: Path, replace: tuple[str, str]) -> Path:
    """A copy of an FMU whose modelDescription.xml has ``replace`` made in it."""
    out = tmp_path / "edited.fmu"
    with zipfile.ZipFile(source) as z, zipfile.ZipFile(out, "w") as w:
        for item in z.infolist():
            data = z.read(item)
            if item.filename == "modelDescription.xml":
                data = data.decode().replace(*replace).encode()
            w.writestr(item, data)
    return out


@needs_cc
@needs_fmpy
def test_an_fmu_off_the_protocol_is_refused(tmp_path):
    """An FMU with an input the protocol does not have, or without one joint's torque, or
    with another joint count than the scenario's: one line naming it, exit 2, before a run."""
    sc = load_scenario("puma", {"run.duration": 0.2})
    fmu = export_law(sc, "tsm", tmp_path / "fmu", target="fmu").folder / "tdetsm_tsm.fmu"
    odd = _fmu_with(tmp_path, fmu, ('name="q_d[2]"', 'name="u[2]"'))
    with pytest.raises(PluginSpecError, match=r"input u\[2\]: a controller FMU's inputs"):
        fmu_ports(str(odd))
    got = tdetsm("run", "sim-two", "-c", str(fmu), cwd=tmp_path)
    assert got.returncode == 2 and "the FMU is made for 3 joints; the scenario has 2" in got.stderr
    got = tdetsm("run", "puma", "-c", str(odd), cwd=tmp_path)
    assert got.returncode == 2 and got.stderr.count("\n") == 1 and "u[2]" in got.stderr
    assert isinstance(FmuLaw, type)


@needs_cc
def test_a_law_exported_for_another_arm_or_period_is_refused(tmp_path, exported):
    got = tdetsm("run", "sim-two", "-c", str(exported.folder), cwd=tmp_path)
    assert got.returncode == 2 and "exported for 3 joints; the scenario has 2" in got.stderr
    got = tdetsm(
        "run", "puma", "-c", str(exported.folder), "--set", "control.period=0.002", cwd=tmp_path
    )
    assert got.returncode == 2 and "is exported for a period of 0.001 s" in got.stderr


@pytest.mark.parametrize(
    "args, message",
    [
        (["-c", "ctc"], "ctc cannot be exported: it is model-based"),
        (["-c", "ntsm"], "ntsm cannot be exported: it runs in Python"),
        (["-c", "law.py:Law"], "cannot be exported: only the compiled family"),
        (["--float", "--estimator", "levant"], "--float: the levant estimator switches"),
    ],
)
def test_what_cannot_be_exported_is_refused(tmp_path, args, message):
    got = tdetsm("export", "puma", *args, "-o", str(tmp_path / "out"), cwd=tmp_path)
    assert got.returncode == 2 and message in got.stderr and got.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_a_missing_scenario_or_a_full_folder_is_refused(tmp_path):
    got = tdetsm("export", "nosuch", "-o", str(tmp_path / "out"), cwd=tmp_path)
    assert got.returncode == 2 and "nosuch" in got.stderr and not (tmp_path / "out").exists()
    full = tmp_path / "full"
    full.mkdir()
    (full / "mine.txt").write_text("kept")
    got = tdetsm("export", "puma", "-o", str(full), cwd=tmp_path)
    assert got.returncode == 2 and "exists and is not empty" in got.stderr
    assert [p.name for p in full.iterdir()] == ["mine.txt"]
    got = tdetsm("export", "puma", "-o", str(full), "--force", "--duration", "0.2", cwd=tmp_path)
    assert got.returncode == 0 and not (full / "mine.txt").exists()
    assert (full / "law.c").is_file()


def test_a_bad_law_c_names_the_compiler_error(tmp_path, exported):
    """A folder whose law.c no longer compiles: the compiler's first error, exit 2."""
    if not CC:
        pytest.skip("no C compiler (cc) or make on this machine")
    broken = tmp_path / "broken"
    shutil.copytree(exported.folder, broken)
    (broken / "law.c").write_text((broken / "law.c").read_text() + "\nnot C at all\n")
    got = tdetsm("run", "puma", "-c", str(broken), cwd=tmp_path)
    assert got.returncode == 2 and "does not compile" in got.stderr
    assert got.stderr.count("\n") == 1


@needs_arm
@pytest.mark.parametrize("target, precision", [("cortex-m4f", "float"), ("cortex-m7", "double")])
def test_the_law_runs_on_an_emulated_cortex_m(tmp_path, target, precision):
    """Cross-compiled with arm-none-eabi-gcc and run under qemu-system-arm on the target's
    board, the golden vectors of 0.5 s of puma replay within the tolerance of the precision
    (double: 1e-12 of the scale, newlib's pow against glibc's)."""
    sc = load_scenario("puma", {"run.duration": 0.5})
    done = export_law(sc, "tsm", tmp_path / target, target=target, precision=precision)
    out = make_test(done.folder, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "PASS" in out.stdout and "ticks per step" in out.stdout
    assert TARGETS[target].machine in (done.folder / "Makefile").read_text()


def test_user_error_wording_names_the_option():
    with pytest.raises(UserInputError, match="--target"):
        export_law(load_scenario("puma"), "tsm", "/nonexistent/x", target="avr")


def test_compiled_code_enters_the_league_as_given_where_it_fits(exported):
    """league -c DIR: an exported law is a row at its own gains ("as given"), not tuned, on the
    entries whose arm and period it fits (puma's), and absent from the others (sim-two's)."""
    from tdetsm_cli.studies import league

    suite = league.adhoc_suite(["puma", "sim-two"], 2)
    spec = str(exported.folder)
    tuned, reports = league.tune_plugins(suite, [spec], 8, None, "", 1)
    assert reports == [] and tuned and all(v == {} for v in tuned.values())
    rows = {e.scenario: league.members(e, tuned) for e in suite.entries}
    puma_rows = [m for m in rows["puma"] if m.controller == spec]
    assert [m.gains for m in puma_rows] == ["as given"]
    assert not [m for m in rows["sim-two"] if m.controller == spec]


@needs_cc
def test_a_nan_measurement_is_reported_and_reset_recovers(tmp_path, exported):
    """What happens on NaN input (docs/export.md): law_step returns 1 and the torque is NaN,
    and stays so (the state has taken it in) until law_reset; after it, finite torques and 0."""
    program = tmp_path / "nan.c"
    program.write_text(
        """#include <math.h>
#include <stdio.h>
#include "law.h"
int main(void) {
  static law_state s;
  td_real y[LAW_N] = {0}, zero[LAW_N] = {0}, tau[LAW_N];
  int a, b, c;
  law_init(&s);
  law_reset(&s, y, NULL);
  y[0] = NAN;
  a = law_step(&s, y, zero, zero, zero, NULL, tau);
  printf("%d %d ", a, isnan(tau[0]) != 0);
  y[0] = 0.0;
  b = law_step(&s, y, zero, zero, zero, zero, tau);
  printf("%d %d ", b, isnan(tau[0]) != 0);
  law_reset(&s, y, NULL);
  c = law_step(&s, y, zero, zero, zero, NULL, tau);
  printf("%d %d\\n", c, isfinite(tau[0]) != 0);
  return 0;
}
"""
    )
    exe = tmp_path / "nan"
    folder = exported.folder
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-I",
            str(folder),
            str(program),
            str(folder / "law.c"),
            str(folder / "td_law.c"),
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
    )
    assert subprocess.run([str(exe)], capture_output=True, text=True).stdout.split() == [
        "1",
        "1",
        "1",
        "1",
        "0",
        "1",
    ]
