"""What each ``tdetsm export --target`` builds with and runs on, declared once: the docs, the
option's choices and the Makefile derive from this table."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Target:
    name: str
    help: str
    cc: str = "cc"  # the compiler the Makefile names (CC=... overrides it)
    cflags: str = ""  # after -std=c99 -Wall -Wextra -Werror -pedantic -O2 -ffp-contract=off
    ldflags: str = ""
    exe: str = ""  # the test program's suffix
    files: tuple[str, ...] = ()  # the package's export/c/ files it adds (startup, link script)
    machine: str = ""  # qemu-system-arm's board
    run: str = "./test_law golden.bin"  # make test's command

    @property
    def emulated(self) -> bool:
        return bool(self.machine)


def _arm(name: str, cpu: str, fpu: str, machine: str, help: str) -> Target:
    return Target(
        name=name,
        help=help,
        cc="arm-none-eabi-gcc",
        cflags=f" -mcpu={cpu} -mthumb -mfloat-abi=hard -mfpu={fpu} -DTD_TICKS",
        ldflags="--specs=rdimon.specs -T mps2.ld",
        exe=".elf",
        files=("startup.c", "mps2.ld"),
        machine=machine,
        # -icount shift=0: an instruction a ns, 40 a tick of startup.c's td_ticks; qemu's status
        # (main's, 1 on a fault, 124 past the timeout) is test.out's last line
        run=(
            f"{{ timeout -k 5 600 qemu-system-arm -M {machine} -nographic -monitor none "
            "-serial none -icount shift=0 -semihosting-config enable=on,target=native,"
            "arg=test_law,arg=golden.bin -kernel test_law.elf </dev/null 2>&1; "
            'echo "qemu-system-arm: exit status $$?"; } | tee test.out && '
            "grep -q '^qemu-system-arm: exit status 0$$' test.out && grep -q '^PASS$$' test.out"
        ),
    )


TARGETS = {
    t.name: t
    for t in (
        Target("c99", "C99 for any computer with a C compiler; make test replays the vectors"),
        _arm(
            "cortex-m4f",
            "cortex-m4",
            "fpv4-sp-d16",
            "mps2-an386",
            "Arm Cortex-M4F (single-precision FPU), run under qemu-system-arm's MPS2 AN386",
        ),
        _arm(
            "cortex-m7",
            "cortex-m7",
            "fpv5-d16",
            "mps2-an500",
            "Arm Cortex-M7 (double-precision FPU), run under qemu-system-arm's MPS2 AN500",
        ),
        Target("fmu", "an FMI 2.0 co-simulation FMU (binary for this computer, and sources)"),
    )
}
