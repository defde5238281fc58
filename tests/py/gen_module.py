"""tools/gen_session.py as the module `gen_session`, for the tests.

It is a script in tools/, not part of a package, so the tests load it by
path, once.  It is registered in sys.modules under its own name so that its
dataclasses pickle by name (sessions and sweeps go to worker processes).
"""
from __future__ import annotations

import importlib.util
import sys
from functools import cache
from pathlib import Path
from types import ModuleType

GEN_SESSION = Path(__file__).resolve().parents[2] / "tools" / "gen_session.py"


@cache
def gen_session() -> ModuleType:
    spec = importlib.util.spec_from_file_location("gen_session", GEN_SESSION)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["gen_session"] = mod
    spec.loader.exec_module(mod)
    return mod
