#!/usr/bin/env python3
"""Cortex-M4 figures for `make bench`: instructions per 100 Hz tick under
QEMU (tools/arm/wt_icount.c on the mps2 replay image), a cycle estimate from
the instruction mix, and the STM32F4 image's size, RAM and stack
(tools/arm/budget.py).

The tick measured is wt_app_tick() of the bundled session's first
``seconds`` (default 120 s), leaving out the first 600 ticks (corners wait
for their TPMS reading up to 5 s, and those ticks are cheaper).

Port transport: the replay image's wt_port_send() copies each frame into a
RAM buffer (as a bus port does into a TX mailbox); the buffer goes to the
semihosting file after wt_app_tick() returns, outside the count.  The whole
tick is counted without wt_port_send() (what a port's send costs is the
port's, not the issue's tick) and the send is printed beside it as "port
transport"; the other figures are parts of the whole tick.
Targets of issue 9: whole tick <= 1500 instructions, core <= 1000.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "host"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import mps2_replay  # noqa: E402
from wheeltherm.logio import load_dbc  # noqa: E402
from wheeltherm.replay import load_source  # noqa: E402

PLUGIN = ROOT / "build" / "arm" / "wt_icount.so"
STM32_ELF = ROOT / "build" / "arm" / "stm32f4" / "wheeltherm-stm32f4.elf"
SKIP_TICKS = 600
CPU_HZ = 168e6
TARGET_TICK, TARGET_CORE = 1500, 1000
# function, calls per tick; None: called on some ticks only (the slow inputs,
# converted when their 1 Hz frame came), counted from the first tick and
# taken per measured tick of wt_app_tick; "@": called on some ticks only (the
# output frames, on their DBC send schedule: a corner's outputs converted when
# one of its frames is sent), counted over the measured ticks of wt_app_tick
MEASURED = [("wt_app_tick", 1), ("wt_model_step", 1), ("wt_inputs_fast_to_model", 1),
            ("wt_inputs_slow_to_model", None), ("wt_model_output", "@"),
            ("wt_crc8_e2e_8", "@"), ("wt_port_send", "@")]


def frames_per_tick() -> float:
    """The ECU's output frames per 10 ms tick from the DBC's cycle times
    (wheeltherm.busload): 1.3 with PredB at 50 ms, PredA and Status at 100 ms."""
    from wheeltherm.busload import bus_load
    return bus_load(load_dbc(), "WheelTherm").frames_per_s / 100.0


LINE = re.compile(r"^icount (\S+) (.*)$", re.M)


def symbols(elf: Path) -> dict[str, int]:
    out = subprocess.run(["arm-none-eabi-nm", str(elf)], check=True, capture_output=True, text=True).stdout
    return {p[2]: int(p[0], 16) for p in (line.split() for line in out.splitlines()) if len(p) == 3}


def per_tick(session: Path, seconds: float) -> dict[str, dict[str, float]]:
    src = mps2_replay.truncated(load_source(session, load_dbc()), seconds)
    syms = symbols(mps2_replay.MPS2_ELF)
    args = [str(PLUGIN)] + [f"fn=0x{syms[name]:x}:{name}:{n if n == '@' else SKIP_TICKS * (n or 0)}"
                            for name, n in MEASURED]
    _, log = mps2_replay.run_target(src, plugin=args)
    counts = {name: {k: int(v) for k, v in (f.split("=") for f in fields.split())}
              for name, fields in LINE.findall(log)}
    res: dict[str, dict[str, float]] = {}
    for name, n in MEASURED:
        kv = counts.get(name, {"calls": 0, "insns": 0, "max": 0})
        ticks = kv["calls"] / n if isinstance(n, int) else counts["wt_app_tick"]["calls"]
        res[name] = {k: v / ticks for k, v in kv.items() if k not in ("calls", "min", "max")}
        res[name]["max_per_call"] = kv["max"]
        res[name]["ticks"] = ticks
        res[name]["calls_per_tick"] = kv["calls"] / counts["wt_app_tick"]["calls"]
    return res


def inputs_per_tick(t: dict[str, dict[str, float]]) -> float:
    """Input conversion a tick: the fast half every tick, the slow half when its frame came."""
    return t["wt_inputs_fast_to_model"]["insns"] + t["wt_inputs_slow_to_model"]["insns"]


def image_budget() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        j = Path(tmp) / "b.json"
        subprocess.run([sys.executable, str(ROOT / "tools" / "arm" / "budget.py"), str(STM32_ELF),
                        "--objdir", str(STM32_ELF.parent / "obj"), "--flash-max", "32768", "--ram-max", "8192",
                        "--stack-max", "1024", "--entry", "wt_stm32_reset", "--isr",
                        "wt_stm32_systick_irq,wt_stm32_can_tx_irq,wt_stm32_can_rx0_irq,wt_stm32_can_sce_irq,"
                        "wt_stm32_fault", "--json", str(j)], check=True, capture_output=True, text=True)
        return json.loads(j.read_text())


def measure(session: Path = ROOT / "data" / "sample_session.csv", seconds: float = 120.0) -> dict:
    t = per_tick(session, seconds)
    tick, core, send = t["wt_app_tick"], t["wt_model_step"], t["wt_port_send"]
    whole = tick["insns"] - send["insns"]
    whole_cycles = tick["cycles"] - send["cycles"]
    b = image_budget()
    return {
        "ticks_measured": int(tick["ticks"]),
        "tick_instructions": round(whole, 1),
        "tick_instructions_max": int(tick["max_per_call"] - send["insns"]),
        "tick_cycles_estimated": round(whole_cycles, 1),
        "tick_us_at_168MHz": round(whole_cycles / CPU_HZ * 1e6, 2),
        "port_transport_instructions": round(send["insns"], 1),
        "tick_with_port_transport_instructions": round(tick["insns"], 1),
        "tick_target": TARGET_TICK,
        "tick_met": whole <= TARGET_TICK,
        "core_instructions": round(core["insns"], 1),
        "core_cycles_estimated": round(core["cycles"], 1),
        "core_target": TARGET_CORE,
        "core_met": core["insns"] <= TARGET_CORE,
        "core_mix": {k: round(core[k], 1) for k in ("alu", "loads", "stores", "ldrd", "multi", "mul", "mull",
                                                     "div", "branches", "taken")},
        "inputs_instructions": round(inputs_per_tick(t), 1),
        "output_conversion_instructions": round(t["wt_model_output"]["insns"], 1),
        "crc_instructions": round(t["wt_crc8_e2e_8"]["insns"], 1),
        "frames_per_tick": round(t["wt_crc8_e2e_8"]["calls_per_tick"], 3),
        "frames_per_tick_dbc": round(frames_per_tick(), 3),
        "flash_bytes": b["flash_bytes"],
        "ram_bytes": b["ram_bytes"],
        "stack_worst_bytes": b["stack_bytes"],
        "float_symbols": len(b["float_symbols"]),
    }


def profile(session: Path = ROOT / "data" / "sample_session.csv", seconds: float = 60.0, top: int = 40,
            outer: bool = False) -> str:
    """Where one tick's instructions go: per innermost (inlined) function and
    source line, from the plugin's per-instruction counts and addr2line;
    with ``outer``, wt_num.h's operations count at the line that calls them."""
    src = mps2_replay.truncated(load_source(session, load_dbc()), seconds)
    syms = symbols(mps2_replay.MPS2_ELF)
    with tempfile.TemporaryDirectory() as tmp:
        prof = Path(tmp) / "profile.txt"
        args = [str(PLUGIN), f"fn=0x{syms['wt_app_tick']:x}:wt_app_tick:0", f"profile={prof}"]
        out, _ = mps2_replay.run_target(src, plugin=args)
        rows = [line.split() for line in prof.read_text().splitlines()]
    ticks = len({o.tick for o in out})
    addrs = [r[0] for r in rows]
    a2l = subprocess.run(["arm-none-eabi-addr2line", "-e", str(mps2_replay.MPS2_ELF), "-f", "-i", "-a", *addrs],
                         check=True, capture_output=True, text=True).stdout.splitlines()
    where: dict[str, tuple[str, str]] = {}
    i = 0
    while i < len(a2l):
        addr = a2l[i].removeprefix("0x").lstrip("0") or "0"
        func, line = a2l[i + 1], a2l[i + 2]      # the innermost inlined frame comes first
        i += 3
        if outer:                                # the first frame outside the numeric layer
            while "wt_num.h" in line and i + 1 < len(a2l) and not a2l[i].startswith("0x"):
                func, line = a2l[i], a2l[i + 1]
                i += 2
        where[addr] = (func, line.split(" (")[0].replace(str(ROOT) + "/", ""))
        while i < len(a2l) and not a2l[i].startswith("0x"):
            i += 1
    by_func: dict[str, float] = {}
    by_line: dict[str, float] = {}
    for addr, n in rows:
        func, line = where.get(addr.lstrip("0") or "0", ("?", "?"))
        by_func[func] = by_func.get(func, 0.0) + int(n) / ticks
        by_line[line] = by_line.get(line, 0.0) + int(n) / ticks
    total = sum(by_func.values())
    lines = [f"{total:.0f} instructions per tick (wt_app_tick, callees included, {ticks} ticks)", "", "by function:"]
    lines += [f"  {v:8.1f}  {k}" for k, v in sorted(by_func.items(), key=lambda kv: -kv[1])[:top]]
    lines += ["", "by source line:"]
    lines += [f"  {v:8.1f}  {k}" for k, v in sorted(by_line.items(), key=lambda kv: -kv[1])[:top]]
    return "\n".join(lines)


def quick(seconds: float) -> str:
    """The tick and core figures alone, without the image budget (no STM32
    image needed): the quickest re-measure after a change to the core or app
    (rebuild build/arm/mps2/wt_mps2_replay.elf first)."""
    t = per_tick(ROOT / "data" / "sample_session.csv", seconds)
    tick, core, send = t["wt_app_tick"], t["wt_model_step"], t["wt_port_send"]
    return (f"whole tick {tick['insns'] - send['insns']:.1f} (max {tick['max_per_call'] - send['insns']:.0f}), "
            f"core {core['insns']:.1f}, inputs {inputs_per_tick(t):.1f}, "
            f"output conversion {t['wt_model_output']['insns']:.1f}, crc {t['wt_crc8_e2e_8']['insns']:.1f} "
            f"instructions per tick over {tick['ticks']:.0f} ticks; {t['wt_crc8_e2e_8']['calls_per_tick']:.3f} "
            f"frames a tick (DBC: {frames_per_tick():.3f}); port transport (wt_port_send, RAM "
            f"buffer, not in the whole tick) {send['insns']:.1f}, tick with it {tick['insns']:.1f}")


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser(description="Cortex-M4 figures of make bench (mps2 image under QEMU)")
    ap.add_argument("--profile", action="store_true", help="where a tick's instructions go")
    ap.add_argument("--outer", action="store_true", help="with --profile: count wt_num.h at its caller's line")
    ap.add_argument("--quick", action="store_true", help="tick and core only, no image budget")
    ap.add_argument("--seconds", type=float, default=120.0, help="of the session, for --quick (default 120)")
    args = ap.parse_args()
    if args.profile:
        print(profile(outer=args.outer))
    elif args.quick:
        print(quick(args.seconds))
    else:
        print(json.dumps(measure(), indent=2))
