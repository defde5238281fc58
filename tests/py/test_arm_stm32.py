"""The STM32F4 image (build/arm/stm32f4) on QEMU's netduinoplus2, an
STM32F405: it boots, runs its 100 Hz loop without faulting, reloads the
watchdog once per tick, and checks its parameter sector.

QEMU models the core, SysTick, flash and SRAM of this part, but neither its
RCC nor bxCAN nor IWDG (they read 0 and ignore writes, "unimplemented
devices").  So the firmware here runs on its HSI fallback clock (the
crystal never reports ready), its CAN initialisation times out and is
retried, and the watchdog is shown through the register writes QEMU logs
(-d unimp) and the firmware's own counters: reloads stop when the task
hangs.  That a stopped reload resets the part is the IWDG's hardware
behaviour, which QEMU does not model.

The firmware's state is read through the QEMU monitor (QMP, `xp`) from the
diag block wt_stm32_diag (firmware/ports/stm32f4/wt_stm32.h) and other
symbols, at the addresses nm gives.
"""
from __future__ import annotations

import json
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import cantools
import pytest

ROOT = Path(__file__).resolve().parents[2]
ELF = ROOT / "build" / "arm" / "stm32f4" / "wheeltherm-stm32f4.elf"
HANG_ELF = ROOT / "build" / "arm" / "stm32f4" / "test" / "wheeltherm-stm32f4-hang.elf"
HEADER = ROOT / "firmware" / "ports" / "stm32f4" / "wt_stm32.h"
PARAMS_CRC = ROOT / "tools" / "arm" / "params_crc.py"
DBC = ROOT / "dbc" / "wheeltherm.dbc"
WAIT_S = 180  # a bound on waiting for the guest, not a timing assertion
# The effect set the image is built for (tools/paramgen.py writes it with the table) and the
# WT_EFFECT() bit of each effect, in the order of wt_params.h's WT_EFFECTS list.
# (read when a test runs, not when the file is collected: the build writes the header)
def effects_word(one_more: str = "", one_less: str = "") -> str:
    table = int(re.search(r"#define WT_PARAMS_TABLE_EFFECTS (0x[0-9A-F]+)u",
                          (ROOT / "build" / "gen" / "wt_params_effects.h").read_text())[1], 16)
    bit = {name: 1 << i for i, name in enumerate(re.findall(
        r"^\s+X\((\w+),\s+\w+,\s+[01]\)", (ROOT / "firmware" / "core" / "wt_params.h").read_text(), re.M))}
    more, less = (bit[one_more] if one_more else 0), (bit[one_less] if one_less else 0)
    assert not table & more and table & less == less, "the test's effects must be off / on in the table"
    return hex((table | more) & ~less)


def header_fields() -> list[str]:
    body = re.search(r"typedef struct \{(.*?)\} wt_stm32_diag_t;", HEADER.read_text(), re.S)
    assert body
    return re.findall(r"uint32_t (\w+);", body[1])


def header_enum(name: str) -> int:
    m = re.search(rf"\b{name} = (\d+)", HEADER.read_text())
    assert m, name
    return int(m[1])


def symbols(elf: Path) -> dict[str, int]:
    out = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    return {p[2]: int(p[0], 16) for p in (line.split() for line in out.splitlines()) if len(p) == 3}


class Board:
    """qemu-system-arm -M netduinoplus2 with a QMP socket."""

    def __init__(self, elf: Path, tmp: Path, log_unimp: bool = False) -> None:
        self.elf = elf
        self.sym = symbols(elf)
        self.sock_path = tmp / "qmp.sock"
        self.log = tmp / "qemu.log"
        cmd = ["qemu-system-arm", "-M", "netduinoplus2", "-nographic", "-serial", "none", "-monitor", "none",
               "-kernel", str(elf), "-qmp", f"unix:{self.sock_path},server=on,wait=off"]
        if log_unimp:
            cmd += ["-d", "unimp,guest_errors", "-D", str(self.log)]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        deadline = time.monotonic() + WAIT_S
        # QEMU binds the socket (the file appears) before it listens: under
        # load a connect can come in between and be refused; try again
        try:
            while True:
                assert self.proc.poll() is None, self.proc.stderr.read().decode() if self.proc.stderr else ""
                assert time.monotonic() < deadline, "QEMU did not open its QMP socket"
                self.sock = socket.socket(socket.AF_UNIX)
                try:
                    self.sock.connect(str(self.sock_path))
                    break
                except (FileNotFoundError, ConnectionRefusedError):
                    self.sock.close()
                    time.sleep(0.05)
        except BaseException:
            self.proc.kill()   # a failed start must not leave QEMU running
            self.proc.wait()
            raise
        self.buf = b""
        self._reply()  # greeting
        self._cmd({"execute": "qmp_capabilities"})

    def _reply(self) -> dict:
        while True:
            while b"\n" not in self.buf:
                chunk = self.sock.recv(65536)
                assert chunk, "QMP closed"
                self.buf += chunk
            line, self.buf = self.buf.split(b"\n", 1)
            msg = json.loads(line)
            if "event" not in msg:
                return msg

    def _cmd(self, c: dict) -> dict:
        self.sock.sendall(json.dumps(c).encode() + b"\n")
        r = self._reply()
        assert "error" not in r, r
        return r

    def words(self, addr: int, n: int) -> list[int]:
        text = self._cmd({"execute": "human-monitor-command",
                          "arguments": {"command-line": f"xp /{n}wx 0x{addr:x}"}})["return"]
        return [int(w, 16) for line in text.splitlines() if ":" in line
                for w in re.findall(r"0x([0-9a-f]{8})", line.split(":", 1)[1])]

    def diag(self) -> dict[str, int]:
        names = header_fields()
        return dict(zip(names, self.words(self.sym["wt_stm32_diag"], len(names))))

    def wait(self, pred, what: str) -> dict[str, int]:
        deadline = time.monotonic() + WAIT_S
        while True:
            d = self.diag()
            if pred(d):
                return d
            assert self.proc.poll() is None, f"QEMU exited: {self.proc.stderr.read().decode()}"
            assert time.monotonic() < deadline, f"waited {WAIT_S} s for {what}: {d}"
            time.sleep(0.1)

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait()
        self.sock.close()


@pytest.fixture
def board(tmp_path: Path):
    boards: list[Board] = []

    def start(elf: Path = ELF, log_unimp: bool = False) -> Board:
        assert elf.is_file(), f"{elf} missing: run `make arm-test-images`"
        b = Board(elf, tmp_path, log_unimp)
        boards.append(b)
        return b

    yield start
    for b in boards:
        b.close()


def image_copy(tmp_path: Path, *params_crc_args: str) -> Path:
    elf = tmp_path / "image.elf"
    shutil.copy(ELF, elf)
    if params_crc_args:
        subprocess.run([sys.executable, str(PARAMS_CRC), str(elf), *params_crc_args], check=True,
                       capture_output=True)
    return elf


# QEMU 7.2 registers its "I2S2ext" placeholder at 0x40003000 too (RM0090 puts
# I2S2ext at 0x40003400), over IWDG's, so its log may name either.
IWDG_WRITE = re.compile(r"(?:IWDG|I2S2ext): unimplemented device write \(size 4, offset 0x(\w+), value 0x(\w+)\)")


def iwdg_writes(log: Path) -> list[tuple[int, int]]:
    return [(int(o, 16), int(v, 16)) for o, v in IWDG_WRITE.findall(log.read_text(errors="replace"))]


def test_boots_and_runs_the_100hz_loop_without_faulting(board) -> None:
    b = board()
    d = b.wait(lambda d: d["ticks"] >= 300, "300 ticks")
    assert d["magic"] == 0x57544447
    later = b.wait(lambda x: x["ticks"] >= d["ticks"] + 100, "100 more ticks")
    assert later["ticks"] > d["ticks"]
    fault = b.words(b.sym["wt_stm32_last_fault"], 5)
    assert fault[0] != 0x57544447, f"the fault handler ran: CFSR/HFSR/PC/LR {fault[1:]}"
    # QEMU has no RCC model: the crystal never comes up, the part stays on its HSI
    assert later["clock_source"] == header_enum("WT_CLOCK_HSI") and later["hclk_hz"] == 16_000_000
    # ... and no bxCAN: initialisation times out, is retried once a second, sends are dropped
    assert later["can_state"] == header_enum("WT_CAN_INIT_TIMEOUT")
    assert later["can_init_attempts"] >= 1 + later["ticks"] // 100 - 1
    # (no input, no corner started: the Status alone, every tenth tick, its 100 ms DBC cycle)
    status_ticks = cantools.database.load_file(str(DBC)).get_message_by_name("Status").cycle_time // 10
    assert later["can_tx_frames"] == 0 and later["can_tx_dropped"] >= later["ticks"] // status_ticks
    assert later["params_source"] == header_enum("WT_PARAMS_FLASH")


def test_watchdog_started_and_reloaded_once_per_tick(board) -> None:
    b = board(log_unimp=True)
    d = b.wait(lambda d: d["ticks"] >= 60, "60 ticks")
    b.close()
    writes = iwdg_writes(b.log)
    # RM0090 21.3: start (KR 0xCCCC), unlock (0x5555), prescaler /8 (PR 1), reload 399, first reload
    assert writes[:5] == [(0x0, 0xCCCC), (0x0, 0x5555), (0x4, 1), (0x8, 399), (0x0, 0xAAAA)]
    reloads = sum(1 for w in writes[5:] if w == (0x0, 0xAAAA))
    assert reloads >= d["ticks"] and all(w == (0x0, 0xAAAA) for w in writes[5:])
    assert d["wdt_reloads"] in (d["ticks"], d["ticks"] - 1)


def test_watchdog_not_reloaded_while_the_task_hangs(board) -> None:
    """The test image hangs inside its 50th tick: the SysTick interrupt still
    counts, but neither the task nor the watchdog reload runs again."""
    b = board(HANG_ELF, log_unimp=True)
    b.wait(lambda d: d["ticks"] >= 50, "the 50 ticks before the hang")
    ticks_addr = b.sym["s_ticks"]
    systick_then = b.words(ticks_addr, 1)[0]
    deadline = time.monotonic() + WAIT_S
    while b.words(ticks_addr, 1)[0] < systick_then + 100:   # another second of SysTick
        assert time.monotonic() < deadline
        time.sleep(0.1)
    d = b.diag()
    b.close()
    assert d["ticks"] == 50 and d["wdt_reloads"] == 50
    assert iwdg_writes(b.log).count((0x0, 0xAAAA)) == 51   # the one at start, then one per tick


def last_status(d: dict[str, int]) -> dict:
    """The Status frame the firmware last sent, decoded with cantools from the DBC."""
    data = d["status_lo"].to_bytes(4, "little") + d["status_hi"].to_bytes(4, "little")
    return cantools.database.load_file(str(DBC)).decode_message("Status", data, decode_choices=True)


@pytest.mark.parametrize("change, source, uses_sector", [
    ((), "WT_PARAMS_FLASH", True),
    (("--corrupt",), "WT_PARAMS_DEFAULTS_BAD_CRC", False),
    (("--set-word", "0", "0x12345678"), "WT_PARAMS_DEFAULTS_BAD_HEADER", False),   # bad magic, good CRC
    (("--set-word", "32", "0x1"), "WT_PARAMS_FLASH", True),                        # edited, CRC rewritten
    # the image's effect set is fixed at the built-in table's (wt_params.h, WT_EFFECTS_FIXED): a good
    # sector with one effect more (tread_ribs) or one less (pad_node) is refused
    (("--set-word", "16", ("TREAD_RIBS", "")), "WT_PARAMS_DEFAULTS_EFFECTS", False),
    (("--set-word", "16", ("", "PAD_NODE")), "WT_PARAMS_DEFAULTS_EFFECTS", False),
])
def test_parameter_sector_crc_and_fallback(board, tmp_path: Path, change: tuple[str | tuple[str, str], ...],
                                           source: str, uses_sector: bool) -> None:
    elf = image_copy(tmp_path, *(effects_word(*c) if isinstance(c, tuple) else c for c in change))
    b = board(elf)
    d = b.wait(lambda d: d["ticks"] >= 20, "20 ticks")
    assert d["params_source"] == header_enum(source)
    params_ptr = b.words(b.sym["s_app"], 1)[0]   # wt_app_t.params, its first member
    expect = b.sym["wt_stm32_params_sector_table"] if uses_sector else b.sym["wt_params_default"]
    assert params_ptr == expect
    # ... and the Status frame says so (no input on this bus-less board: TPMS missing)
    status = last_status(d)
    assert str(status["ModelState"]) == ("WAIT_TPMS" if uses_sector else "DEFAULT_PARAMS")
    assert str(status["stTpmsFL"]) == "MISSING"


def test_linked_crc_is_zlib_crc32_of_the_sector(tmp_path: Path) -> None:
    import zlib
    dump = tmp_path / "p.bin"
    crc = tmp_path / "c.bin"
    subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", "--only-section=.wt_params", str(ELF), str(dump)],
                   check=True)
    subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", "--only-section=.wt_params_crc", str(ELF), str(crc)],
                   check=True)
    body = dump.read_bytes()
    assert body[:4] == b"WTP1"
    assert int.from_bytes(crc.read_bytes(), "little") == zlib.crc32(body) != 0


@pytest.mark.parametrize("pclk_hz, bitrate, brp, ts1", [
    (42_000_000, 500_000, 6, 11),    # 168 MHz HCLK / 4: 14 quanta
    (42_000_000, 1_000_000, 3, 11),
    (16_000_000, 500_000, 2, 13),    # the HSI fallback: 16 quanta
    (16_000_000, 1_000_000, 1, 13),
    (7_000_000, 1_000_000, None, None),   # 7 quanta per bit: too few, no timing
])
def test_can_bit_timing(tmp_path: Path, pclk_hz: int, bitrate: int, brp: int | None, ts1: int | None) -> None:
    import ctypes
    lib_path = tmp_path / "libbt.so"
    subprocess.run(["cc", "-std=c11", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
                    str(ROOT / "firmware" / "ports" / "stm32f4" / "wt_stm32_bittiming.c"), "-o", str(lib_path)],
                   check=True)

    class Timing(ctypes.Structure):
        _fields_ = [("brp", ctypes.c_uint32), ("ts1_tq", ctypes.c_uint32), ("ts2_tq", ctypes.c_uint32),
                    ("sjw_tq", ctypes.c_uint32)]

    t = Timing()
    rc = ctypes.CDLL(str(lib_path)).wt_can_timing(ctypes.c_uint32(pclk_hz), ctypes.c_uint32(bitrate),
                                                  ctypes.byref(t))
    if brp is None:
        assert rc == -1
        return
    assert rc == 0 and (t.brp, t.ts1_tq, t.ts2_tq, t.sjw_tq) == (brp, ts1, 2, 1)
    quanta = 1 + t.ts1_tq + t.ts2_tq
    assert pclk_hz == bitrate * t.brp * quanta                      # exact bit rate
    assert 0.85 <= (1 + t.ts1_tq) / quanta <= 0.875                 # sample point


def test_stack_use_on_the_running_part_within_the_static_bound(board, tmp_path: Path) -> None:
    """The firmware paints its stack and measures the deepest use once a
    second; the static worst case of tools/arm/budget.py must bound it."""
    j = tmp_path / "budget.json"
    subprocess.run([sys.executable, str(ROOT / "tools" / "arm" / "budget.py"), str(ELF), "--objdir",
                    str(ELF.parent / "obj"), "--flash-max", "32768", "--ram-max", "8192", "--stack-max", "1024",
                    "--entry", "wt_stm32_reset", "--isr", "wt_stm32_systick_irq,wt_stm32_can_tx_irq,"
                    "wt_stm32_can_rx0_irq,wt_stm32_can_sce_irq,wt_stm32_fault", "--json", str(j)],
                   check=True, capture_output=True)
    static = json.loads(j.read_text())
    b = board()
    d = b.wait(lambda d: d["ticks"] >= 1000 and d["stack_peak_bytes"] > 0, "1000 ticks and a stack measurement")
    # main's path without the interrupts (only SysTick fires under QEMU, 32 B frame, no locals)
    assert 200 < d["stack_peak_bytes"] <= static["stack_main_bytes"] + 64
    assert d["stack_peak_bytes"] <= static["stack_bytes"]


def test_fault_is_recorded_and_stops_the_task(board) -> None:
    """The test image executes an undefined instruction in its 50th tick: the
    fault handler records it in .noinit (UsageFault UNDEFINSTR, the PC in the
    faulting function) and spins, so neither the task nor the watchdog
    reload runs again (on the part, the IWDG then resets it)."""
    elf = ROOT / "build" / "arm" / "stm32f4" / "test" / "wheeltherm-stm32f4-fault.elf"
    b = board(elf)
    fault_addr = b.sym["wt_stm32_last_fault"]
    deadline = time.monotonic() + WAIT_S
    while b.words(fault_addr, 1)[0] != 0x57544447:
        assert time.monotonic() < deadline, "no fault recorded"
        time.sleep(0.1)
    magic, cfsr, hfsr, pc, lr = b.words(fault_addr, 5)
    assert cfsr & (1 << 16), f"CFSR 0x{cfsr:08x}: UNDEFINSTR expected"
    main_start = b.sym["main"]
    assert main_start <= pc < main_start + 0x400, f"PC 0x{pc:08x} outside main (0x{main_start:08x})"
    d1 = b.diag()
    time.sleep(0.5)
    d2 = b.diag()
    assert d1["ticks"] == d2["ticks"] == 50 and d2["wdt_reloads"] == 50
