"""What the user sees while a run goes: progress bars that end at 100 %, a settling line, the
version and provenance of the build."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import tumbler
import tumbler.recording
from subprocess_env import subprocess_env
from tumbler._progress import in_notebook, tqdm_class
from tumbler._provenance import git_commit

from .conftest import small_config

ROOT = Path(__file__).resolve().parents[2]
ENV = subprocess_env()


class _DriftingClock:
    """Just enough of a Simulation for the run loop: its clock runs a hair fast, as round-off in
    the engine's accumulated time can make it (t_end = n dt is computed beforehand)."""

    n_particles, dt, sort_every = 10, 0.1, 0

    def __init__(self):
        self.step_count, self.time = 0, 0.0

    def step(self, n):
        self.step_count += n
        self.time = self.step_count * self.dt * (1 + 1e-8)

    def check_step_budget(self, n, what, allow_large=False):
        assert n == 10  # the run loop asks before stepping: 1 s of dt = 0.1 s


def test_progress_bar_does_not_overshoot(capsys):
    """The last sample lands past t_end by round-off: no "clamping frac" TqdmWarning (an error
    under pytest's filterwarnings), no negative ETA, the bar ends at 100 %."""
    res = tumbler.recording.run(
        _DriftingClock(), 1.0, sample_interval=0.1, observers={}, progress=True
    )
    assert len(res.time) == 11
    err = capsys.readouterr().err
    assert "100%" in err and "-00:00" not in err


def test_settle_shows_progress(capsys):
    experiment = tumbler.from_config(small_config(), threads=1)
    experiment.settle(max_time=0.03, progress=True)
    err = capsys.readouterr().err
    assert re.search(r"settling: t = 0\.03 s \(at most 0\.03 s\)", err), err
    assert "E_kin/E_ref" in err
    experiment.settle(max_time=0.01)  # quiet by default
    assert "settling" not in capsys.readouterr().err


def test_no_text_bar_in_a_notebook_without_widgets(monkeypatch):
    class ZMQInteractiveShell:  # what Jupyter's kernel runs
        pass

    ipython = pytest.importorskip("IPython")
    monkeypatch.setattr(ipython, "get_ipython", lambda: ZMQInteractiveShell())
    assert in_notebook()
    try:
        import ipywidgets  # noqa: F401
    except ImportError:
        assert tqdm_class() is None
    else:
        assert tqdm_class().__module__ == "tqdm.notebook"
    monkeypatch.setattr(ipython, "get_ipython", lambda: None)
    assert not in_notebook() and tqdm_class().__module__ == "tqdm.std"


def test_version_and_python_dash_m():
    run = subprocess.run([sys.executable, "-m", "tumbler", "--version"], env=ENV,
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith(f"tumbler {tumbler.__version__} (git ")
    helped = subprocess.run([sys.executable, "-m", "tumbler", "--help"], env=ENV,
                            capture_output=True, text=True, timeout=120)  # fmt: skip
    assert helped.returncode == 0 and "export" in helped.stdout


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="the sources are not a git clone")
def test_git_commit_is_known_when_built_from_a_clone():
    """Installed (pip install . from a clone) the package is outside the clone: the commit
    comes from the build (tumbler/_build_info.py); from the source tree, from git."""
    commit = git_commit()
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?", commit), commit
    package = Path(tumbler.__file__).resolve().parent
    if package.is_relative_to(ROOT):
        assert not (package / "_build_info.py").exists()
    else:
        assert (package / "_build_info.py").exists()
