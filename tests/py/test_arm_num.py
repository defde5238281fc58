"""wt_num.h's Cortex-M4 products (SMLAL, SMMULR: #ifdef WT_NUM_ARM_DSP) on the M4
itself, under QEMU's mps2-an386, against the header's portable 64-bit forms.

No host C test compiles that path; tests/arm/wt_num_dsp_check.c checks every
shift on edge and random operands, the result and the saturation flag.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools" / "arm"))

from mps2_replay import qemu_cmd  # noqa: E402

CHECK_ELF = ROOT / "build" / "arm" / "mps2" / "test" / "wt_num_dsp_check.elf"


def test_m4_products_agree_with_the_portable_forms() -> None:
    assert CHECK_ELF.is_file(), "run `make arm-test-images` first"
    r = subprocess.run(qemu_cmd(CHECK_ELF), capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout + r.stderr
    checked = re.search(r"(\d+) products agree", r.stdout)
    assert checked, r.stdout
    # 32 shifts x (23 x 23 edge pairs + 4,000 random): all of them ran
    assert int(checked.group(1)) == 32 * (23 * 23 + 4000)
    sums = re.search(r"(\d+) sums agree", r.stdout)
    assert sums, r.stdout
    assert int(sums.group(1)) == 23 * 23 + 20000   # QADD and QSUB against the portable forms
