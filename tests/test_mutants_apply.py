"""The mutation check's patches (tests/mutants/, run by tests/mutation_check.py) still apply to
the sources, and the sources carry none of them: a refactor that moves the code a mutant edits
fails here, in a second, instead of when someone next runs the hour-long mutation check."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest
from mutation_check import MUTANTS_DIR, ROOT, mutants

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")

PATCHES = sorted(MUTANTS_DIR.glob("*.patch"))


def git_apply(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["git", "apply", *args], cwd=ROOT, capture_output=True, text=True, timeout=60
    )


def test_every_mutant_has_a_patch_with_its_description():
    """At least the eleven mutants of docs/testing.md, each named by its file and described."""
    found = mutants()
    assert len(found) == len(PATCHES) >= 11
    for name in (
        "UNCLAMPED_NORMAL",
        "TEN_SHELLS",
        "HERTZ_MEAN_RADIUS",
        "NO_WALL_ROLLING_CAP",
        "HALF_GRAVITY",
    ):
        assert name in found


@pytest.mark.parametrize("patch", PATCHES, ids=lambda p: p.stem)
def test_patch_applies_cleanly_and_is_not_applied_already(patch):
    """``git apply --check`` succeeds against the working tree, and the reverse does not (the
    tree is the unmutated one). Each patch changes at least one line of an existing file."""
    r = git_apply("--check", "--verbose", str(patch))
    assert r.returncode == 0, f"{patch.name} no longer applies; refresh it:\n{r.stderr}"
    assert git_apply("--check", "--reverse", str(patch)).returncode != 0, (
        f"{patch.name} is already applied to the sources"
    )
    text = patch.read_text()
    changed = [line for line in text.splitlines() if re.match(r"^[-+](?![-+]{2} )", line)]
    assert changed
    for path in re.findall(r"^\+\+\+ b/(\S+)", text, flags=re.MULTILINE):
        assert (ROOT / path).is_file(), path


def test_production_code_has_no_mutant_switches():
    """The mutants live only in the patches: no TUMBLER_MUTANT macro or CMake option remains."""
    files = [ROOT / "CMakeLists.txt", *(ROOT / "cpp").rglob("*.[ch]*")]
    hits = [str(f.relative_to(ROOT)) for f in files if "TUMBLER_MUTANT" in f.read_text()]
    assert hits == []
