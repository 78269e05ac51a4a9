"""Mutation check: does the test suite tell the right laws from plausible wrong ones?

Rebuilds the engine once per deliberate error (a compile-time macro in the C++,
``TUMBLER_MUTANT_<NAME>``, set through the CMake cache variable ``TUMBLER_MUTANT``; normal
builds define none, so the mutants cost nothing), unpacks each build into a directory of its
own, runs the physics tests against it (PYTHONPATH puts the mutant first) and prints a table:
a mutant is killed when at least one test fails. Not part of the default test run (pytest
collects only test_*.py); run it on demand:

    python tests/mutation_check.py                 # every mutant, the tests in TESTS
    python tests/mutation_check.py HALF_WALL_SPEED --keep

Each build takes a few minutes (the whole engine is recompiled); the result of the last run is
in docs/testing.md.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MUTANTS = {
    "UNCLAMPED_NORMAL": "normal force k xi - gamma v_n without the max(0, .) clamp",
    "TEXTBOOK_DAMPING": "damping ratio from the textbook -ln e / sqrt(pi^2 + ln^2 e)",
    "NO_PAIR_ROLLING": "no rolling resistance between particles",
    "HALF_WALL_SPEED": "the cylinder's surface speed Omega R_d / 2",
    "SPRING_NEVER_RESET": "a wall's static-friction spring kept when its contact ends",
    "NO_END_WALL_SPRING": "no static-friction spring (no tangential force) at the end walls",
    "TANGENTIAL_AT_CENTRE": "tangential forces applied at the centre (no torque)",
}

# The tests run against each mutant (paths relative to the repository).
TESTS = ["tests/validation", "tests/test_blow_up.py"]

BUILD_TIMEOUT = 3600  # s per build (a loaded 2-core machine)
TEST_TIMEOUT = 1800  # s per test run


def build(mutant: str, work: Path) -> Path:
    """Build the wheel with TUMBLER_MUTANT=mutant and unpack it; returns the directory to put
    on PYTHONPATH."""
    wheels = work / "wheel"
    cmd = [
        sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", str(ROOT),
        "-w", str(wheels),
        f"--config-settings=cmake.define.TUMBLER_MUTANT={mutant}",
        f"--config-settings=build-dir={work / 'build'}",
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
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=TEST_TIMEOUT)  # fmt: skip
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
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mutants", nargs="*", default=list(MUTANTS), help="default: all")
    p.add_argument("--tests", nargs="+", default=TESTS)
    p.add_argument("--workdir", type=Path, default=None, help="default: a temporary directory")
    p.add_argument("--keep", action="store_true", help="keep the builds")
    args = p.parse_args(argv)
    unknown = set(args.mutants) - set(MUTANTS)
    if unknown:
        p.error(f"unknown mutants {sorted(unknown)}; known: {list(MUTANTS)}")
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
            subprocess.run(["rm", "-rf", str(base / mutant)], check=True, timeout=600)
    print("\n| mutant | deliberate error | tests failing | verdict |")
    print("|---|---|---|---|")
    for mutant, failed, total, _ in rows:
        verdict = "killed" if failed else "**survived**"
        print(f"| {mutant} | {MUTANTS[mutant]} | {failed} of {total} | {verdict} |")
    return 0 if all(f for _, f, _, _ in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
