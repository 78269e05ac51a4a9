"""Environment for tests that start Python subprocesses (CLI, notebook, benchmark scripts).

The subprocess must import the same tumbler as the test process: the installed package in CI,
or the source tree (with its built extension) during development. So its location is taken from
the imported package, never assumed to be the source tree.
"""

from __future__ import annotations

import os
from pathlib import Path

import tumbler

PACKAGE_ROOT = Path(tumbler.__file__).resolve().parents[1]


def python_path() -> str:
    """PYTHONPATH that puts the tested tumbler first."""
    return os.pathsep.join([str(PACKAGE_ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])


def subprocess_env(**extra: str) -> dict[str, str]:
    """os.environ with that PYTHONPATH and the extra variables."""
    return {**os.environ, "PYTHONPATH": python_path(), **extra}


def lines_within(proc, idle_timeout: float):
    """The lines a subprocess (started with stdout=PIPE, binary) prints, each within
    ``idle_timeout`` seconds of the previous one: a process that stops making progress raises
    TimeoutError, one that is merely slow (a loaded machine) does not. Ends at end of file."""
    import select

    fd = proc.stdout.fileno()
    buffer = b""
    while True:
        ready, _, _ = select.select([fd], [], [], idle_timeout)
        if not ready:
            raise TimeoutError(f"no output for {idle_timeout} s")
        chunk = os.read(fd, 65536)
        if not chunk:
            if buffer:
                yield buffer.decode()
            return
        buffer += chunk
        while b"\n" in buffer:
            line, buffer = buffer.split(b"\n", 1)
            yield line.decode()
