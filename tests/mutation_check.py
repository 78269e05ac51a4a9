"""Mutation check: does the test suite tell the right laws from plausible wrong ones?

Each mutant is a patch in tests/mutants/ (``NAME.patch``: its first line ``NAME: what is
wrong``, then a unified diff against the sources). For each mutant the check copies the
working tree (the files git tracks or would track, as they are on disk) into a scratch
directory, applies the patch there with ``git apply``, builds that copy into a wheel, unpacks
the wheel into a directory of its own, runs the physics tests against it (PYTHONPATH puts the
mutant first) and prints a table: a mutant is killed when at least one test fails. The sources
in the repository are never touched, and normal builds carry no trace of the mutants. Not part
of the default test run (pytest collects only test_*.py; ``tests/test_mutants_apply.py`` checks
that every patch still applies); run it on demand:

    python tests/mutation_check.py                 # every mutant, the tests in TESTS
    python tests/mutation_check.py HALF_WALL_SPEED --keep

Each build takes a few minutes (the whole engine is recompiled); the result of the last run is
in docs/testing.md.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MUTANTS_DIR = ROOT / "tests" / "mutants"

# The tests run against each mutant (paths relative to the repository).
TESTS = ["tests/validation", "tests/test_blow_up.py"]

BUILD_TIMEOUT = 3600  # s per build (a loaded 2-core machine)
TEST_TIMEOUT = 1800  # s per test run
GIT_TIMEOUT = 600  # s per git call


def mutants() -> dict[str, str]:
    """{name: description} of the patches in tests/mutants/, from each patch's first line."""
    found = {}
    for patch in sorted(MUTANTS_DIR.glob("*.patch")):
        first = patch.read_text().split("\n", 1)[0]
        name, sep, description = first.partition(": ")
        if name != patch.stem or not sep or not description.strip():
            raise ValueError(f"{patch}: the first line must be '{patch.stem}: <what is wrong>'")
        found[name] = description.strip()
    return found


def patch_path(name: str) -> Path:
    return MUTANTS_DIR / f"{name}.patch"


def scratch_copy(dest: Path) -> Path:
    """Copy the working tree's files (tracked or untracked but not ignored, as on disk) into
    ``dest``; returns ``dest``. Nothing in the repository or its .git changes."""
    cmd = ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"]
    listed = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=GIT_TIMEOUT)
    for rel in filter(None, listed.stdout.decode().split("\0")):
        src = ROOT / rel
        if not src.is_file():  # deleted in the working tree, or a submodule
            continue
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dest / rel)
    return dest


def apply_patch(name: str, tree: Path) -> None:
    """Apply the mutant's patch to the copy in ``tree`` (an error if it does not apply)."""
    cmd = ["git", "apply", "--verbose", str(patch_path(name))]
    r = subprocess.run(cmd, cwd=tree, capture_output=True, text=True, timeout=GIT_TIMEOUT)
    if r.returncode != 0:
        raise RuntimeError(f"{name}.patch does not apply:\n{r.stderr}")


def build(name: str, work: Path) -> Path:
    """Copy the tree, apply the mutant, build the wheel and unpack it; returns the directory to
    put on PYTHONPATH."""
    tree = scratch_copy(work / "src")
    apply_patch(name, tree)
    wheels = work / "wheel"
    cmd = [
        sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet",
        str(tree), "-w", str(wheels), f"--config-settings=build-dir={work / 'build'}",
    ]  # fmt: skip
    subprocess.run(cmd, check=True, timeout=BUILD_TIMEOUT)
    (wheel,) = wheels.glob("tumbler-*.whl")
    site = work / "site"
    with zipfile.ZipFile(wheel) as z:
        z.extractall(site)
    return site


def run_tests(site: Path | None, tests: list[str]) -> tuple[int, int, list[str]]:
    """(failed, total, names of the failed tests) of a pytest run against the build in
    ``site`` (None: the installed tumbler)."""
    env = dict(os.environ)
    if site is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(site), *filter(None, [env.get("PYTHONPATH")])])
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rf", *tests]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=TEST_TIMEOUT)
    if site is not None:  # make sure the mutant, not the installed package, was tested
        probe = subprocess.run([sys.executable, "-c", "import tumbler; print(tumbler.__file__)"],
                               env=env, capture_output=True, text=True, timeout=60)  # fmt: skip
        assert probe.stdout.strip().startswith(str(site)), probe.stdout + probe.stderr
    failed = re.findall(r"^FAILED (\S+)", r.stdout, flags=re.MULTILINE)
    counts = {k: int(v) for v, k in re.findall(r"(\d+) (passed|failed|error)", r.stdout)}
    total = sum(counts.values())
    if total == 0:
        raise RuntimeError(f"pytest ran nothing:\n{r.stdout}\n{r.stderr}")
    return counts.get("failed", 0) + counts.get("error", 0), total, failed


def main(argv: list[str] | None = None) -> int:
    known = mutants()
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mutants", nargs="*", default=list(known), help="default: all")
    p.add_argument("--tests", nargs="+", default=TESTS)
    p.add_argument("--workdir", type=Path, default=None, help="default: a temporary directory")
    p.add_argument("--keep", action="store_true", help="keep the builds")
    args = p.parse_args(argv)
    unknown = set(args.mutants) - set(known)
    if unknown:
        p.error(f"unknown mutants {sorted(unknown)}; known: {list(known)}")
    base = args.workdir or Path(tempfile.mkdtemp(prefix="tumbler-mutants-"))
    failed, total, _ = run_tests(None, args.tests)
    print(f"unmutated build: {failed} of {total} tests fail", flush=True)
    if failed:
        print("the unmutated suite must pass first", file=sys.stderr)
        return 2
    rows = []
    for mutant in args.mutants:
        start = time.perf_counter()
        site = build(mutant, base / mutant)
        failed, total, names = run_tests(site, args.tests)
        minutes = (time.perf_counter() - start) / 60
        rows.append((mutant, failed, total, names))
        print(f"{mutant}: {failed} of {total} tests fail ({minutes:.1f} min)", flush=True)
        for name in names:
            print(f"    {name}", flush=True)
        if not args.keep:
            shutil.rmtree(base / mutant)
    print("\n| mutant | deliberate error | tests failing | verdict |")
    print("|---|---|---|---|")
    for mutant, failed, total, _ in rows:
        verdict = "killed" if failed else "**survived**"
        print(f"| {mutant} | {known[mutant]} | {failed} of {total} | {verdict} |")
    return 0 if all(f for _, f, _, _ in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
