"""Faults injected at a chosen system call with strace (Debian's ``strace`` package).

``strace -e inject=pwrite64:error=ENOSPC:when=N`` makes the N-th ``pwrite64`` of a process
fail with "No space left on device" (``when=N+``: that one and every later one), and
``-e inject=pwrite64:signal=KILL:when=N`` kills it on entering the N-th (that write never
happens). A program's writes are the same from run to run, so a reference run traced once says
which call writes what (its size and file offset), and a fault lands exactly there. Tests skip
where strace is missing or may not trace (no ptrace permission).
"""

from __future__ import annotations

import functools
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest

STRACE = shutil.which("strace")
TIMEOUT = 300  # s, for any one traced process


@functools.cache
def strace_problem() -> str | None:
    """Why strace cannot be used here, or None."""
    if STRACE is None:
        return "strace is not installed (Debian: apt-get install strace)"
    r = subprocess.run([STRACE, "-f", "-qq", "-o", "/dev/null", "-e", "trace=pwrite64",
                        "-e", "inject=pwrite64:error=ENOSPC:when=1", "true"],
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    if r.returncode != 0:
        return f"strace cannot trace here: {r.stderr.strip()[:200]}"
    return None


def require_strace() -> None:
    problem = strace_problem()
    if problem:
        pytest.skip(problem)


@dataclass(frozen=True)
class Call:
    """One traced system call: its 1-based number among the calls of its name, the
    arguments that matter and its result."""

    name: str
    number: int
    fd: int
    size: int  # bytes asked (pwrite64), else 0
    offset: int  # file offset (pwrite64), else 0
    result: int


_LINE = re.compile(r"^\d+\s+(\w+)\((.*)\)\s+=\s+(-?\d+)")


def _parse(line: str) -> tuple[str, str, int] | None:
    """(name, arguments, result) of a line "PID syscall(args) = result"; None for others."""
    m = _LINE.match(line)
    return None if m is None else (m.group(1), m.group(2), int(m.group(3)))


def trace(cmd: list[str], out: Path, calls: str = "pwrite64,fsync,fdatasync,rename",
          **kw) -> tuple[subprocess.CompletedProcess, list[Call]]:  # fmt: skip
    """Run ``cmd`` under strace, recording ``calls``; its result and the calls in order."""
    log = out.with_suffix(".strace")
    r = subprocess.run([STRACE, "-f", "-qq", "-s", "0", "-e", "signal=none", "-e",
                        f"trace={calls}", "-o", str(log), *cmd],
                       capture_output=True, text=True, timeout=TIMEOUT, **kw)  # fmt: skip
    counts: dict[str, int] = {}
    found = []
    for line in log.read_text().splitlines():
        parsed = _parse(line)
        if parsed is None:
            continue
        name, args, value = parsed
        counts[name] = counts.get(name, 0) + 1
        fields = [a.strip() for a in args.split(",")]
        fd = int(fields[0]) if fields and fields[0].isdigit() else -1
        size = offset = 0
        if name == "pwrite64":
            size, offset = int(fields[-2]), int(fields[-1])
        found.append(Call(name, counts[name], fd, size, offset, value))
    log.unlink()
    return r, found


def inject(cmd: list[str], number: int, fault: str, persistent: bool = False,
           **kw) -> subprocess.CompletedProcess:  # fmt: skip
    """Run ``cmd`` with ``fault`` ("error=ENOSPC", "signal=KILL", "signal=TERM") injected at
    its ``number``-th pwrite64 (``persistent``: and at every later one)."""
    when = f"{number}+" if persistent else str(number)
    return subprocess.run([STRACE, "-f", "-qq", "-o", "/dev/null", "-e", "trace=pwrite64",
                           "-e", f"inject=pwrite64:{fault}:when={when}", *cmd],
                          capture_output=True, text=True, timeout=TIMEOUT, **kw)  # fmt: skip
