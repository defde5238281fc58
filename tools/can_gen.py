#!/usr/bin/env python3
"""Generate the firmware's CAN code from the DBC with cantools, without floating point.

`cantools generate_c_source --no-floating-point-numbers` (45.1) still emits a
`<message>_<signal>_is_in_phys_range(double)` function per signal.  The fixed
firmware must not contain a double anywhere, so this runs the same generator
(cantools' own `generate`, the one the CLI calls) and leaves out exactly those
functions and their prototypes; everything else is cantools' text unchanged.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import cantools
from cantools.database.can.c_source import generate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))
from wheeltherm.atomic import write_atomic  # noqa: E402
from wheeltherm.errors import WheelthermError  # noqa: E402

# a prototype, with the doc comment cantools writes above it
PROTOTYPE = re.compile(r"/\*\*(?:(?!\*/).)*?\*/\s*bool \w+_is_in_phys_range\(double value\);\n\n?", re.S)
DEFINITION = re.compile(r"bool \w+_is_in_phys_range\(double value\)\n\{\n[^}]*\}\n\n?")


def strip_floating_point(text: str) -> str:
    text = DEFINITION.sub("", PROTOTYPE.sub("", text))
    if re.search(r"\b(double|float)\b", text):
        raise SystemExit("can_gen: floating point left in the generated code (cantools changed?)")
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dbc", type=Path)
    ap.add_argument("--database-name", required=True)
    ap.add_argument("-o", "--output-directory", type=Path, required=True)
    args = ap.parse_args(argv)
    db = cantools.database.load_file(str(args.dbc))
    name = args.database_name
    header, source, _, _ = generate(db, name, f"{name}.h", f"{name}.c", f"{name}_fuzzer.c",
                                    floating_point_numbers=False, use_round=True)
    args.output_directory.mkdir(parents=True, exist_ok=True)
    try:
        for path, text in ((args.output_directory / f"{name}.h", header),
                           (args.output_directory / f"{name}.c", source)):
            write_atomic(path, strip_floating_point(text).encode(), overwrite=True)
    except WheelthermError as e:
        print(f"can_gen: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
