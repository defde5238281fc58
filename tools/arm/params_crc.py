#!/usr/bin/env python3
"""Write the CRC of the parameter sector into a linked STM32F4 image.

The sector (firmware/ports/stm32f4/wt_stm32_params.h) is the ELF section
``.wt_params`` (header and table), followed by the 4-byte section
``.wt_params_crc``.  The CRC is zlib's CRC-32, computed here independently of
the firmware's own wt_stm32_crc32().

    params_crc.py IMAGE.elf            write the CRC
    params_crc.py IMAGE.elf --corrupt  flip one byte of the table, leave the
                                       CRC as it was (tests of the fallback)
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

OBJCOPY = os.environ.get("ARM_OBJCOPY", "arm-none-eabi-objcopy")


def section(elf: Path, name: str) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "s.bin"
        subprocess.run([OBJCOPY, "-O", "binary", f"--only-section={name}", str(elf), str(out)], check=True)
        return out.read_bytes()


def update(elf: Path, name: str, data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "s.bin"
        f.write_bytes(data)
        subprocess.run([OBJCOPY, f"--update-section={name}={f}", str(elf)], check=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("elf", type=Path)
    ap.add_argument("--corrupt", action="store_true", help="flip a byte of the table (keeps the CRC)")
    ap.add_argument("--set-word", nargs=2, metavar=("OFFSET", "VALUE"),
                    help="replace the 32-bit word at OFFSET of the sector by VALUE and write a new CRC")
    args = ap.parse_args(argv)
    body = bytearray(section(args.elf, ".wt_params"))
    if len(body) < 32 or len(section(args.elf, ".wt_params_crc")) != 4:
        print(f"{args.elf}: no parameter sector (.wt_params, .wt_params_crc)", file=sys.stderr)
        return 2
    if args.corrupt:
        body[len(body) // 2] ^= 0x01
        update(args.elf, ".wt_params", bytes(body))
        return 0
    if args.set_word:
        off, value = (int(v, 0) for v in args.set_word)
        body[off:off + 4] = (value & 0xFFFFFFFF).to_bytes(4, "little")
        update(args.elf, ".wt_params", bytes(body))
    crc = zlib.crc32(bytes(body))
    update(args.elf, ".wt_params_crc", crc.to_bytes(4, "little"))
    print(f"{args.elf}: parameter sector {len(body)} bytes, CRC-32 0x{crc:08X}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
