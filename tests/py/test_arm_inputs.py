"""wt_inputs.c converts raw CAN values with a 32-bit division (one UDIV on a
Cortex-M4) instead of wt_x_from_raw's 64-bit one: the two must agree on
every raw value of every signal.  Built for the host (the arithmetic is the
same C) and, to check the target's own code generation, for Cortex-M4 and run
under qemu-system-arm -M mps2-an386 with semihosting."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools" / "arm"))

from mps2_replay import qemu_cmd  # noqa: E402

SRC = [ROOT / "tests" / "arm" / "test_inputs_div32.c", ROOT / "firmware" / "app" / "wt_inputs.c"]
INC = [f"-I{ROOT / d}" for d in ("firmware/core", "firmware/app", "build/gen")]
WARN = ["-Wall", "-Wextra", "-Wconversion", "-Werror", "-std=c11", "-pedantic", "-O2"]


def test_32_bit_conversion_equals_wt_x_from_raw_on_host(tmp_path: Path) -> None:
    exe = tmp_path / "t"
    subprocess.run(["cc", *WARN, "-fsanitize=undefined", "-fno-sanitize-recover", *INC, *map(str, SRC),
                    "-o", str(exe)], check=True)
    r = subprocess.run([str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 differ" in r.stdout


def test_32_bit_conversion_equals_wt_x_from_raw_on_cortex_m4(tmp_path: Path) -> None:
    elf = tmp_path / "t.elf"
    subprocess.run(["arm-none-eabi-gcc", *WARN, "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=soft", *INC,
                    *map(str, SRC), str(ROOT / "firmware" / "ports" / "mps2" / "wt_mps2_vectors.c"),
                    "-T", str(ROOT / "firmware" / "ports" / "mps2" / "mps2_an386.ld"),
                    "--specs=rdimon.specs", "--specs=nano.specs", "-o", str(elf)], check=True)
    r = subprocess.run(qemu_cmd(elf), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 differ" in r.stdout
