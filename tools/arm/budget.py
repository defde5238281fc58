#!/usr/bin/env python3
"""Size, RAM, worst-case stack and floating-point check of a Cortex-M image.

Figures:
  flash  every allocated section with a load address in flash (code,
         constants, the .data image, the parameter sector)
  RAM    .stack (the reserved main stack), .data, .bss, .noinit
  stack  the deepest call path from the reset entry, plus every interrupt
         handler's deepest path and its 32-byte exception frame, as if all
         of them nested at once (an upper bound).  Frame sizes come from GCC's
         -fstack-usage, the call edges from -fcallgraph-info (the .ci files
         beside the objects); functions with neither (libgcc, newlib) are read
         off the disassembly (push/stmdb/sub sp in the prologue, bl/b.w to
         other functions).  An indirect call may reach any function whose
         address is stored in the image outside the vector table.
  float  no symbol of a floating-point routine (libgcc soft-float, newlib
         libm or printf's float conversion) and no FPU instruction

Exit status 1 when a budget is exceeded or floating point is found.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

PREFIX = os.environ.get("ARM_PREFIX", "arm-none-eabi-")
EXC_FRAME = 32  # R0-R3, R12, LR, PC, xPSR; no FP context (soft-float)
FLASH_START, FLASH_END = 0x08000000, 0x08100000
# libgcc's soft-float and conversion helpers, newlib's libm and float printf
FLOAT_SYM = re.compile(
    r"^(__aeabi_(d|f)\w+|__aeabi_[iu]?l?2[df]|__aeabi_[df]2\w+|__\w*(sf|df)[0-9]?(i|f)?\d?"
    r"|__(float|fix|fixuns|extend|trunc)\w*(sf|df)\w*|_dtoa_r|__ieee754_\w+|sqrtf?|expf?|powf?|logf?"
    r"|_printf_float|__kernel_\w+)$")
FPU_INSN = re.compile(r"\s(v(add|sub|mul|div|mov|ldr|str|cvt|cmp|sqrt|push|pop|neg|abs|fma|mla)\S*)\s")


def run(*cmd: str) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


@dataclass
class Func:
    name: str
    frame: int | None = None
    calls: set[str] = field(default_factory=set)
    source: str = ""


def read_ci(objdir: Path) -> dict[str, Func]:
    funcs: dict[str, Func] = {}
    node = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
    edge = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
    for ci in sorted(objdir.glob("*.ci")):
        for line in ci.read_text().splitlines():
            if m := node.match(line):
                title, label = m[1], m[2]
                bytes_m = re.search(r"\\n(\d+) bytes \((\w+)", label)
                if bytes_m:
                    f = funcs.setdefault(title, Func(title))
                    f.frame = int(bytes_m[1])
                    f.source = ci.name
                    if bytes_m[2] not in ("static",):
                        f.source += f" ({bytes_m[2]})"
            elif m := edge.match(line):
                funcs.setdefault(m[1], Func(m[1])).calls.add(m[2])
    return funcs


def short(title: str) -> str:
    return title.rsplit(":", 1)[-1]


def disasm_funcs(elf: Path) -> tuple[dict[str, Func], list[str]]:
    """Frames and call edges of every function, read off the disassembly,
    and the FPU instructions found."""
    text = run(f"{PREFIX}objdump", "-d", "--no-show-raw-insn", str(elf))
    funcs: dict[str, Func] = {}
    fpu: list[str] = []
    cur: Func | None = None
    prologue = 0
    head = re.compile(r"^[0-9a-f]+ <([^>]+)>:$")
    for line in text.splitlines():
        if m := head.match(line):
            cur = funcs.setdefault(m[1], Func(m[1], frame=0, source="disassembly"))
            prologue = 0
            continue
        if cur is None or not line.startswith(" "):
            continue
        prologue += 1
        ins = line.split("\t")
        if len(ins) < 2:
            continue
        op = ins[1].strip()
        args = ins[2].strip() if len(ins) > 2 else ""
        if FPU_INSN.search(f" {op} "):
            fpu.append(f"{cur.name}: {op} {args}")
        if prologue <= 6:
            if op in ("push", "push.w") or (op.startswith("stmdb") and args.startswith("sp!")):
                regs = re.search(r"\{([^}]*)\}", args)
                if regs:
                    n = 0
                    for r in regs[1].split(","):
                        r = r.strip()
                        if "-" in r:
                            a, b = (int(x.strip()[1:]) for x in r.split("-"))
                            n += b - a + 1
                        else:
                            n += 1
                    cur.frame = (cur.frame or 0) + 4 * n
            elif re.match(r"sub(\.w|w)?$", op) and args.startswith("sp"):
                imm = re.search(r"#(\d+)", args)
                if imm:
                    cur.frame = (cur.frame or 0) + int(imm[1])
        if op in ("bl", "blx", "b.w", "b") and (t := re.search(r"<([^>+]+)>", args)):
            if t[1] != cur.name:
                cur.calls.add(t[1])
    return funcs, fpu


def address_taken(elf: Path, funcs: set[str]) -> set[str]:
    """Functions whose (Thumb) address is stored as a word in the image, outside the vector table."""
    syms = {}
    for line in run(f"{PREFIX}nm", str(elf)).splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] in "tT" and parts[2] in funcs:
            syms[int(parts[0], 16) | 1] = parts[2]
    taken: set[str] = set()
    for sec in sections(elf):
        if sec.name in (".isr_vector", ".vectors") or sec.type == "NOBITS" or sec.size == 0 or "A" not in sec.flags:
            continue
        data = section_bytes(elf, sec.name)
        for i in range(0, len(data) - 3, 2):
            w = int.from_bytes(data[i:i + 4], "little")
            if w in syms:
                taken.add(syms[w])
    return taken


@dataclass
class Section:
    name: str
    type: str
    addr: int
    lma: int
    size: int
    flags: str


def sections(elf: Path) -> list[Section]:
    out = []
    lma = {}
    for line in run(f"{PREFIX}objdump", "-h", "-w", str(elf)).splitlines():
        p = line.split()
        if len(p) >= 7 and p[0].isdigit():
            lma[p[1]] = int(p[4], 16)
    for line in run(f"{PREFIX}readelf", "-S", "-W", str(elf)).splitlines():
        m = re.match(r"\s*\[\s*\d+\]\s+(\S+)\s+(\S+)\s+([0-9a-f]+)\s+[0-9a-f]+\s+([0-9a-f]+)\s+\S+\s+(\S*)", line)
        if m and m[1] != "NULL":
            out.append(Section(m[1], m[2], int(m[3], 16), lma.get(m[1], int(m[3], 16)), int(m[4], 16), m[5]))
    return out


def section_bytes(elf: Path, name: str) -> bytes:
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "s.bin"
        subprocess.run([f"{PREFIX}objcopy", "-O", "binary", f"--only-section={name}", str(elf), str(out)],
                       check=True)
        return out.read_bytes()


class Stack:
    def __init__(self, ci: dict[str, Func], dis: dict[str, Func], taken: set[str]) -> None:
        self.funcs: dict[str, Func] = {}
        for name, f in dis.items():
            self.funcs[name] = f
        by_short: dict[str, list[str]] = {}
        for title in ci:
            by_short.setdefault(short(title), []).append(title)
        self.ci = ci
        # GCC's frames and edges win over the disassembly where it has them
        for title, f in ci.items():
            if f.frame is None:
                continue
            name = short(title)
            d = self.funcs.get(name)
            calls = {short(c) for c in f.calls}
            if "__indirect_call" in calls:
                calls.discard("__indirect_call")
                calls |= {f"@indirect:{c}" for c in taken}
            if d is not None:
                calls |= {c for c in d.calls if c not in calls}   # calls GCC added itself (libgcc)
            self.funcs[name] = Func(name, f.frame, calls, f.source)
        self.unknown: set[str] = set()
        self.memo: dict[str, tuple[int, list[str]]] = {}

    def worst(self, name: str, path: tuple[str, ...] = ()) -> tuple[int, list[str]]:
        name = name.removeprefix("@indirect:")
        if name in path:
            raise SystemExit(f"budget: recursion through {' -> '.join(path + (name,))}: no stack bound")
        if name in self.memo:
            return self.memo[name]
        f = self.funcs.get(name)
        if f is None:
            self.unknown.add(name)
            return 0, [f"{name}?"]
        best, best_path = 0, []
        for c in sorted(f.calls):
            d, p = self.worst(c, path + (name,))
            if d > best:
                best, best_path = d, p
        res = ((f.frame or 0) + best, [f"{name}({f.frame or 0})"] + best_path)
        self.memo[name] = res
        return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("elf", type=Path)
    ap.add_argument("--objdir", type=Path, required=True)
    ap.add_argument("--flash-max", type=int, required=True)
    ap.add_argument("--ram-max", type=int, required=True)
    ap.add_argument("--stack-max", type=int, required=True)
    ap.add_argument("--entry", required=True)
    ap.add_argument("--isr", default="", help="comma-separated interrupt handlers")
    ap.add_argument("--quiet-ok", action="store_true", help="one line per figure")
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args(argv)

    secs = sections(args.elf)
    flash = sum(s.size for s in secs if "A" in s.flags and FLASH_START <= s.lma < FLASH_END)
    params = sum(s.size for s in secs if s.name.startswith(".wt_params"))
    ram_secs = {s.name: s.size for s in secs if "A" in s.flags and 0x20000000 <= s.addr < 0x20100000}
    ram = sum(ram_secs.values())
    stack_reserved = ram_secs.get(".stack", 0)

    ci = read_ci(args.objdir)
    dis, fpu = disasm_funcs(args.elf)
    taken = address_taken(args.elf, set(dis))
    st = Stack(ci, dis, taken)
    main_depth, main_path = st.worst(args.entry)
    isrs = [i for i in args.isr.split(",") if i]
    isr_depth = 0
    isr_lines = []
    for i in isrs:
        d, p = st.worst(i)
        isr_depth += d + EXC_FRAME
        isr_lines.append(f"    {i}: {d} + {EXC_FRAME} frame: {' > '.join(p)}")
    stack = main_depth + isr_depth

    floats = sorted({line.split()[-1] for line in run(f"{PREFIX}nm", str(args.elf)).splitlines()
                     if FLOAT_SYM.match(line.split()[-1])})

    ok_flash, ok_ram, ok_stack = flash <= args.flash_max, ram <= args.ram_max, stack <= args.stack_max
    ok_reserved = stack <= stack_reserved if stack_reserved else True
    ok_float = not floats and not fpu
    mark = lambda ok: "ok" if ok else "OVER BUDGET"  # noqa: E731
    print(f"{args.elf.name}: flash {flash} B of {args.flash_max} ({flash / 1024:.1f} KiB, parameter sector "
          f"{params} B) {mark(ok_flash)}")
    print(f"{args.elf.name}: RAM {ram} B of {args.ram_max} ("
          + ", ".join(f"{k} {v}" for k, v in sorted(ram_secs.items())) + f") {mark(ok_ram)}")
    print(f"{args.elf.name}: worst-case stack {stack} B of {args.stack_max} (main {main_depth}, interrupts "
          f"{isr_depth} nested; reserved {stack_reserved}) {mark(ok_stack and ok_reserved)}")
    if not args.quiet_ok:
        print(f"    {args.entry}: {main_depth}: {' > '.join(main_path)}")
        print("\n".join(isr_lines))
        if st.unknown:
            print(f"    not found (counted as 0): {', '.join(sorted(st.unknown))}")
    print(f"{args.elf.name}: floating point: "
          + ("none" if ok_float else "FOUND " + ", ".join(floats + fpu[:5])))
    if args.json:
        import json
        args.json.write_text(json.dumps({"flash_bytes": flash, "ram_bytes": ram, "stack_bytes": stack,
                                         "stack_main_bytes": main_depth, "params_bytes": params,
                                         "float_symbols": floats}, indent=2) + "\n")
    return 0 if (ok_flash and ok_ram and ok_stack and ok_reserved and ok_float and not st.unknown) else 1


if __name__ == "__main__":
    sys.exit(main())
