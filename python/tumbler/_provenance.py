"""Where this tumbler comes from: its version and git commit (recorded in every run file)."""

from __future__ import annotations

import subprocess
from pathlib import Path

#: The package version (``tumbler.__version__``; pyproject.toml states it too).
VERSION = "0.1.0"

_PACKAGE = Path(__file__).resolve().parent


def _live_commit() -> str:
    """The commit of the source tree this package is imported from, or "unknown"."""
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=_PACKAGE, capture_output=True, text=True, timeout=5
        )
        if commit.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "."],
            cwd=_PACKAGE.parent,
            capture_output=True,
            text=True,
            timeout=5,
        )
        return commit.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def git_commit() -> str:
    """The git commit of the tumbler sources (with "-dirty" for local changes), or "unknown".

    An installed package (``pip install .`` from a clone) reports the commit recorded when it
    was built (``tumbler/_build_info.py``, written by CMakeLists.txt); a source tree on
    ``PYTHONPATH`` asks git.
    """
    if (_PACKAGE / "_build_info.py").exists():
        # Imported only when present: a source tree on PYTHONPATH has no _build_info.py.
        from tumbler import _build_info

        return str(_build_info.GIT_COMMIT)
    return _live_commit()


def version_string() -> str:
    """``tumbler 0.1.0 (git <commit>)``."""
    return f"tumbler {VERSION} (git {git_commit()})"
