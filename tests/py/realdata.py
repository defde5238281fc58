"""Where the real CAN logs written elsewhere live (../shared/realdata beside the
checkout; WHEELTHERM_REALDATA overrides).  They are read in place, never copied."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _find() -> Path:
    candidates = [os.environ.get("WHEELTHERM_REALDATA"), ROOT.parent / "shared" / "realdata",
                  Path("/work/shared/realdata")]
    for c in candidates:
        if c and (Path(c) / "civic-type-r-turnonanddrive.log").exists():
            return Path(c)
    raise FileNotFoundError("real CAN logs not found: set WHEELTHERM_REALDATA to the shared/realdata folder "
                            f"(looked in {', '.join(str(c) for c in candidates if c)})")


REALDATA = _find()
