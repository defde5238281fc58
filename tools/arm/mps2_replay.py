#!/usr/bin/env python3
"""Replay a session through the Cortex-M4 build under QEMU and through the
host build, and compare every output frame bit for bit.

The input frames are the ones `wheeltherm replay` feeds the firmware (from a
session CSV or a CAN log, through the DBC).  The host side is
build/bin/wheeltherm-ecu --stdio; the target side is the mps2 replay image
(firmware/ports/mps2, record layout in wt_replay.h) on
``qemu-system-arm -M mps2-an386`` with semihosting.

    mps2_replay.py [SESSION] [--seconds S] [--plugin build/arm/wt_icount.so]

Exit status 0 when both builds sent the same frames, 1 when not.
"""
from __future__ import annotations

import argparse
import os
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "host"))

from wheeltherm.logio import load_dbc  # noqa: E402
from wheeltherm.codec import Frames  # noqa: E402
from wheeltherm.replay import ECU_PATH, Source, last_tick, load_source, run_stdio  # noqa: E402

MPS2_ELF = ROOT / "build" / "arm" / "mps2" / "wt_mps2_replay.elf"
QEMU = os.environ.get("QEMU_SYSTEM_ARM", "qemu-system-arm")
RECORD = struct.Struct("<IHBx8s")  # wt_replay_record_t


@dataclass(frozen=True)
class Out:
    tick: int
    frame_id: int
    data: bytes


def truncated(src: Source, seconds: float | None) -> Source:
    if seconds is None:
        return src
    end_us = src.t0_us + int(seconds * 1e6)
    inputs = Frames.from_messages(f for f in src.inputs if int(round(f.timestamp * 1e6)) < end_us)
    return Source(src.path, inputs, src.measured, src.t0_us)


def input_records(src: Source) -> bytes:
    out = bytearray()
    for f in src.inputs:
        tick = last_tick(int(round(f.timestamp * 1e6)), src.t0_us)
        out += RECORD.pack(tick, f.arbitration_id, f.dlc, bytes(f.data).ljust(8, b"\0"))
    return bytes(out)


def parse_records(blob: bytes) -> list[Out]:
    if len(blob) % RECORD.size:
        raise ValueError(f"output of {len(blob)} bytes is not a whole number of {RECORD.size}-byte records")
    return [Out(t, i, d[:n]) for t, i, n, d in RECORD.iter_unpack(blob)]


def qemu_cmd(elf: Path, *argv: str, plugin: list[str] | None = None) -> list[str]:
    """QEMU's mps2-an386 running a semihosted image, ``argv`` its main's
    argv (none: main's argc is 0)."""
    config = ",".join(["enable=on", "target=native", *(f"arg={a}" for a in argv)])
    cmd = [QEMU, "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
           "-kernel", str(elf), "-semihosting-config", config]
    if plugin:
        cmd += ["-plugin", ",".join(plugin), "-d", "plugin"]
    return cmd


def run_target(src: Source, elf: Path = MPS2_ELF, plugin: list[str] | None = None,
               timeout: float = 1800) -> tuple[list[Out], str]:
    """Outputs of the target build, and QEMU's stderr (the plugin's report)."""
    with tempfile.TemporaryDirectory() as tmp:
        in_path, out_path = Path(tmp) / "in.bin", Path(tmp) / "out.bin"
        in_path.write_bytes(input_records(src))
        r = subprocess.run(qemu_cmd(elf, "replay", str(in_path), str(out_path), plugin=plugin), capture_output=True, text=True,
                           timeout=timeout, stdin=subprocess.DEVNULL)
        if r.returncode != 0:
            raise RuntimeError(f"{elf.name} under {QEMU} exited {r.returncode}: {r.stderr.strip()[-500:]}")
        return parse_records(out_path.read_bytes()), r.stderr


def run_host(src: Source, ecu: Path = ECU_PATH) -> list[Out]:
    res = run_stdio(src, ecu)
    if res.stopped:
        raise RuntimeError(res.stopped)
    return [Out(o.tick, o.frame.arbitration_id, bytes(o.frame.data)) for o in res.outputs]


def first_difference(host: list[Out], target: list[Out]) -> str | None:
    for i, (h, t) in enumerate(zip(host, target)):
        if h != t:
            return (f"frame {i}: host tick {h.tick} {h.frame_id:03X}#{h.data.hex().upper()}, "
                    f"target tick {t.tick} {t.frame_id:03X}#{t.data.hex().upper()}")
    if len(host) != len(target):
        return f"host sent {len(host)} frames, target {len(target)}"
    return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("session", type=Path, nargs="?", default=ROOT / "data" / "sample_session.csv")
    ap.add_argument("--seconds", type=float, help="only the first S seconds of the session")
    args = ap.parse_args(argv)
    src = truncated(load_source(args.session, load_dbc()), args.seconds)
    host = run_host(src)
    target, _ = run_target(src)
    diff = first_difference(host, target)
    ticks = len({o.tick for o in host})
    if diff:
        print(f"{args.session}: {len(src.inputs)} input frames, {ticks} ticks: DIFFERENT: {diff}")
        return 1
    print(f"{args.session}: {len(src.inputs)} input frames, {ticks} ticks, {len(host)} output frames: "
          "bit-identical (host fixed build and Cortex-M4 under QEMU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
