"""One writer per output file: an exclusive lock taken before anything touches the path.

A run (``tumbler run``, a recorded run into ``HDF5Output``, ``resume``) holds ``RUN.h5.lock`` (an
``flock`` on a small file next to the output) from before it looks at ``RUN.h5`` until it has
closed it. A second writer of the same path, in another process or in the same one, is refused
with :class:`OutputBusyError` before it opens, truncates or replaces anything. The kernel drops
the lock when its holder dies (SIGKILL included), so a stale ``.lock`` file never blocks a
later run; the holder removes it when it finishes.

New files are written under a temporary name in the same directory and renamed onto the output
once they hold a valid header and first sample (:func:`partial_path`), so that an existing
file is never truncated, and a kill during creation never leaves an unreadable output.

Readers (``tumbler info``, :class:`tumbler.io.Trajectory`) take no lock.
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
from pathlib import Path


class OutputBusyError(FileExistsError):
    """Another writer (this process or another one) holds the output file's lock."""


def lock_path(output: str | Path) -> Path:
    """``RUN.h5`` -> ``RUN.h5.lock``."""
    output = Path(output)
    return output.with_name(output.name + ".lock")


def partial_path(output: str | Path) -> Path:
    """The temporary name a new ``output`` is created under: ``.RUN.h5.partial`` (hidden, same
    directory, so that the final rename is atomic)."""
    output = Path(output)
    return output.with_name(f".{output.name}.partial")


class OutputLock:
    """An exclusive, non-blocking lock on ``output`` (see the module docstring).

    >>> with OutputLock("run.h5"):
    ...     ...  # create, write, close run.h5

    Raises :class:`OutputBusyError` if another writer holds it, and ``OSError`` (naming the
    directory) if the lock file cannot be created, e.g. in a read-only directory: both before
    anything has touched ``output``.
    """

    def __init__(self, output: str | Path) -> None:
        self.output = Path(output)
        self.path = lock_path(self.output)
        self._fd: int | None = None
        self.acquire()

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> None:
        if self._fd is not None:
            return
        directory = self.path.parent
        if not directory.is_dir():
            try:
                directory.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                raise OSError(
                    f"cannot create the output directory {directory}: {err.strerror}"
                ) from None
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as err:
                raise OSError(
                    f"cannot write in {directory} (the lock file {self.path.name} could not be "
                    f"created: {err.strerror}); choose a writable output directory"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                holder = _read_holder(fd)
                os.close(fd)
                if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise OutputBusyError(
                        f"{self.output} is being written by another tumbler run{holder}: "
                        "refusing to touch it (wait for that run to end, or choose another "
                        "output)"
                    ) from None
                raise
            # The holder before us may have removed the lock file after we opened it: then our
            # lock is on a dead inode, and a third writer could lock a new file. Retry.
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}\n".encode())
        self._fd = fd

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            self.path.unlink()
        except OSError:
            pass
        finally:
            os.close(fd)  # drops the flock

    def __enter__(self) -> OutputLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def __del__(self) -> None:  # a lock that was never released: drop it with the object
        fd = getattr(self, "_fd", None)
        if fd is not None:
            try:
                os.close(fd)
            except OSError:
                pass


def _read_holder(fd: int) -> str:
    try:
        text = os.pread(fd, 64, 0).decode(errors="replace").strip()
    except OSError:
        return ""
    return f" ({text})" if text.startswith("pid ") else ""


def check_writable(output: str | Path, force: bool = False) -> None:
    """Refuse, before a run starts, an output that cannot be written: an existing file without
    ``force``, a directory, a read-only file. (The lock has already shown that the directory is
    writable.)"""
    output = Path(output)
    if output.is_dir():
        raise IsADirectoryError(f"{output} is a directory; give a file name for the output")
    if output.exists() and not force:
        raise FileExistsError(f"{output} exists: use --resume to continue it or --force")


def check_free_space(output: str | Path, needed_bytes: float) -> None:
    """Refuse a run whose estimated file size exceeds the free space at ``output``."""
    directory = Path(output).parent
    try:
        free = shutil.disk_usage(directory).free
    except OSError:
        return
    if needed_bytes > free:
        raise OSError(
            f"{output}: the run would write about {_size(needed_bytes)} but only {_size(free)} "
            f"is free in {directory}; free space, record fewer frames (run.frame_every) or "
            "samples (run.sample_interval), or choose another disk"
        )


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(n) < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"  # pragma: no cover


def remove_stale_partial(output: str | Path) -> None:
    """Remove a temporary file left by a writer of ``output`` that was killed during creation
    (call with the lock held: nobody else is writing it)."""
    p = partial_path(output)
    try:
        p.unlink()
    except FileNotFoundError:
        pass
