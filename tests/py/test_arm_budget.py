"""tools/arm/budget.py, the build's budget check: it passes the shipped image
and fails one that is over a budget or holds floating point."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ELF = ROOT / "build" / "arm" / "stm32f4" / "wheeltherm-stm32f4.elf"
BUDGET = ROOT / "tools" / "arm" / "budget.py"
ISR = "wt_stm32_systick_irq,wt_stm32_can_tx_irq,wt_stm32_can_rx0_irq,wt_stm32_can_sce_irq,wt_stm32_fault"


def budget(elf: Path, objdir: Path, flash: int = 32768, ram: int = 8192, stack: int = 1024,
           entry: str = "wt_stm32_reset", isr: str = ISR) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(BUDGET), str(elf), "--objdir", str(objdir), "--flash-max", str(flash),
                           "--ram-max", str(ram), "--stack-max", str(stack), "--entry", entry, "--isr", isr],
                          capture_output=True, text=True)


def test_shipped_image_within_budget() -> None:
    r = budget(ELF, ELF.parent / "obj")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "floating point: none" in r.stdout
    # the deepest path goes through the 100 Hz task
    assert "wt_app_tick" in r.stdout and "wt_model_step" in r.stdout


def test_each_budget_fails_when_exceeded() -> None:
    for kw in ({"flash": 16384}, {"ram": 2048}, {"stack": 512}):
        r = budget(ELF, ELF.parent / "obj", **kw)
        assert r.returncode == 1 and "OVER BUDGET" in r.stdout, (kw, r.stdout)


def test_floating_point_is_found(tmp_path: Path) -> None:
    src = tmp_path / "f.c"
    src.write_text("volatile float g = 1.5f;\n"
                   "int f(int x);\nint f(int x) { return (int)(g * (float)x); }\n"
                   "void reset(void);\nvoid reset(void) { g = (float)f(3); for (;;) { } }\n")
    obj = tmp_path / "obj"
    obj.mkdir()
    o = obj / "f.o"
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=soft", "-O2",
                    "-fstack-usage", "-fcallgraph-info=su", "-c", str(src), "-o", str(o)], check=True)
    elf = tmp_path / "f.elf"
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=soft", "-nostartfiles",
                    "-Wl,-e,reset", "-Wl,-Ttext=0x08000000", "-Wl,-Tdata=0x20000000", str(o), "-o", str(elf)],
                   check=True)
    r = budget(elf, obj, entry="reset", isr="")
    assert r.returncode == 1
    assert "floating point: FOUND" in r.stdout and "__aeabi_fmul" in r.stdout
