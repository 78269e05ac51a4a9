"""The repository's scripts (reproduction/<name>.py, benchmarks/peers/<name>.py) as modules for
the tests: they are not part of the package."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def load_script(name: str, folder: str = "reproduction") -> ModuleType:
    """<folder>/<name>.py of the repository (reproduction/ by default; benchmarks/peers/ for
    the peer drivers), imported once (dataclasses look their module up in sys.modules)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / folder / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
