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

None of the names beside an output is written through a symbolic link or into anything but a
regular file: the lock file is opened with ``O_NOFOLLOW`` and refused if it is a link or not a
regular file, temporary files are created with ``O_EXCL | O_NOFOLLOW`` (:func:`replace_file`),
and an existing output that is not a regular file (a device, a FIFO, a directory) is refused
even with ``force`` (:func:`check_writable`). A link planted at one of those names would
otherwise have the file it points to truncated or overwritten.

Readers (``tumbler info``, :class:`tumbler.io.Trajectory`) take no lock.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import html
import os
import re
import shutil
import stat
import tempfile
from pathlib import Path

#: Suffixes of the files tumbler writes beside an output (``RUN.xdmf``, ``RUN.h5.lock``,
#: ``.RUN.h5.partial``): an output of such a name would be, or collide with, one of them.
RESERVED_SUFFIXES = (".xdmf", ".lock", ".partial", ".tmp")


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


def sidecar_path(output: str | Path) -> Path:
    """The XDMF sidecar of ``output``: ``RUN.h5`` -> ``RUN.xdmf`` (as always), any other name
    -> the whole name + ``.xdmf`` (``RUN.hdf5`` -> ``RUN.hdf5.xdmf``, ``RUN`` -> ``RUN.xdmf``),
    so that ``a.h5`` and ``a.hdf5`` do not share one. The one pair that still would, ``RUN`` and
    ``RUN.h5``, is refused when the second is written (:func:`check_sidecar`)."""
    output = Path(output)
    if output.suffix == ".h5":
        return output.with_suffix(".xdmf")
    return output.with_name(output.name + ".xdmf")


#: how a tumbler sidecar names its HDF5 file: ``Format="HDF">RUN.h5:/path``
_SIDECAR_REFERENCE = re.compile(r'Format="HDF">([^<]*?):/')
_SIDECAR_HEAD = '<?xml version="1.0" ?>\n<Xdmf Version="3.0">'


def check_sidecar(output: str | Path) -> None:
    """Refuse (FileExistsError) to write ``output``'s sidecar over a file that is not its own:
    the sidecar of another HDF5 file of the folder that still exists (``RUN`` and ``RUN.h5``
    share ``RUN.xdmf``), or a file that is not a tumbler sidecar at all. Nothing the user did
    not name is overwritten."""
    output = Path(output)
    sidecar = sidecar_path(output)
    if not os.path.lexists(sidecar):
        return
    check_regular(sidecar, "sidecar")
    try:
        with open(sidecar, encoding="utf-8", errors="replace") as f:
            text = f.read(65536)
    except OSError:
        return  # unreadable: the rename replaces it, and nothing of it can be lost to a reader
    found = _SIDECAR_REFERENCE.search(text)
    if found is None:
        if text.startswith(_SIDECAR_HEAD):
            return  # a tumbler sidecar of a file without frames yet
        raise FileExistsError(
            f"{sidecar}, where the XDMF sidecar of {output} goes, exists and is "
            "not a tumbler sidecar: refusing to replace it (move it, or give "
            "the output another name)"
        )
    other = html.unescape(found.group(1))
    if other != output.name and (output.parent / other).exists():
        raise FileExistsError(
            f"{sidecar} is the XDMF sidecar of {output.parent / other}, and "
            f"{output} would need the same one: give the output another "
            "name (RUN.h5 has RUN.xdmf, any other name NAME.xdmf "
            "appended)"
        )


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
                # O_NOFOLLOW: a link planted at the lock's name must not get its target
                # truncated; O_NONBLOCK: a FIFO there must not hang the open.
                fd = os.open(
                    self.path,
                    os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW | os.O_NONBLOCK,
                    0o644,
                )
            except OSError as err:
                if err.errno == errno.ELOOP:
                    raise OSError(_not_regular(self.path, "the lock file")) from None
                raise OSError(
                    f"cannot write in {directory} (the lock file {self.path.name} could not be "
                    f"created: {err.strerror}); choose a writable output directory"
                ) from None
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                raise OSError(_not_regular(self.path, "the lock file"))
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


def _not_regular(path: Path, what: str) -> str:
    kind = "a symbolic link" if path.is_symlink() else "not a regular file"
    return (
        f"{what} {path} is {kind}: refusing to write through it (remove it, or choose "
        "another output)"
    )


def check_name(output: str | Path, what: str = "output", reserved: bool = True) -> None:
    """Refuse an output name that tumbler cannot record faithfully: a newline or another
    control character in it (the path is stored in the file and printed in one-line
    messages; ``tumbler info`` and the tables could not show it), or a name ending like one of
    the files tumbler writes beside an output (:data:`RESERVED_SUFFIXES`: ``-o run.xdmf``
    would be replaced by its own sidecar; ``reserved=False``: not checked, for files that
    have no sidecar)."""
    text = os.fspath(output)
    if any(ord(c) < 32 or ord(c) == 127 for c in text):
        raise ValueError(
            f"the {what} name {text!r} holds a newline or another control "
            "character: choose a name without"
        )
    name = Path(text).name.lower()
    for suffix in RESERVED_SUFFIXES if reserved else ():
        if name.endswith(suffix):
            raise ValueError(
                f"the {what} {text} ends in {suffix}, the name of a file tumbler "
                "writes beside an output (RUN.xdmf, RUN.h5.lock, .RUN.h5.partial, "
                "*.tmp): give the HDF5 file a name such as RUN.h5"
            )


def check_regular(path: str | Path, what: str = "output") -> None:
    """Refuse an existing ``path`` that is not a regular file (a device, a FIFO, a socket, a
    directory; a link to one): tumbler replaces files, never other things, ``--force`` or
    not. A link to a regular file is allowed (a rename replaces the link, not its target)."""
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:  # absent, or a dangling link (a rename replaces the link only)
        return
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(f"{path} is a directory; give a file name for the {what}")
    if not stat.S_ISREG(st.st_mode):
        raise OSError(
            f"the {what} {path} exists and is not a regular file (a device, FIFO or "
            "socket): tumbler replaces only regular files, with --force or "
            "not"
        )


def check_writable(output: str | Path, force: bool = False) -> None:
    """Refuse, before a run starts, an output that cannot be written: a name tumbler cannot
    record (:func:`check_name`), an existing file without ``force``, a directory or anything
    else that is not a regular file (even with ``force``), a sidecar name another run's
    sidecar holds (:func:`check_sidecar`), a link at the temporary name. (The lock has
    already shown that the directory is writable.)"""
    output = Path(output)
    check_name(output)
    check_regular(output)
    if output.exists() and not force:
        raise FileExistsError(f"{output} exists: use --resume to continue it or --force")
    check_sidecar(output)
    sidecar = sidecar_path(output)
    for tmp in (partial_path(output), sidecar.with_name(sidecar.name + ".tmp")):
        if tmp.is_symlink() or (tmp.exists() and not tmp.is_file()):
            raise OSError(_not_regular(tmp, "the temporary file"))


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
    (call with the lock held: nobody else is writing it). A symbolic link or anything but a
    regular file at that name is refused (OSError), not removed: tumbler did not put it there.
    Create the new file exclusively afterwards (h5py's mode ``"x"``: ``O_CREAT | O_EXCL``, which
    fails on a link planted in between)."""
    p = partial_path(output)
    try:
        st = p.lstat()
    except FileNotFoundError:
        return
    if not stat.S_ISREG(st.st_mode):
        raise OSError(_not_regular(p, "the temporary file"))
    p.unlink(missing_ok=True)


def create_exclusive(path: str | Path) -> int:
    """Create ``path`` for writing, failing if anything (a link included) is at that name
    (``O_CREAT | O_EXCL | O_NOFOLLOW``); returns the descriptor."""
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_temporary(path: str | Path, suffix: str = ".tmp") -> tuple[int, Path]:
    """A new hidden file beside ``path`` under a unique name (``.NAME.<random><suffix>``,
    created exclusively: never through a link), with the permissions a new file gets (the
    umask's, not mkstemp's 0600): (its descriptor, open for writing; its path)."""
    path = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.fchmod(fd, 0o666 & ~_umask())
    return fd, Path(name)


def _fsync_directory(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # some file systems do not sync directories
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def replacing(path: str | Path, text: bool = False, tmp: str | Path | None = None):
    """A file to write that replaces ``path`` atomically once the block ends: a new temporary
    file in the same folder (created with ``O_EXCL | O_NOFOLLOW``, so never through a link),
    synced, renamed onto ``path`` (which must be a regular file or absent,
    :func:`check_regular`), then the folder synced; an exception in the block removes the
    temporary file and leaves ``path`` as it was. ``text``: a text file, else binary. ``tmp``:
    the temporary name (the caller holds a lock that makes it its own: a regular file left
    there by a killed writer is replaced, a link or anything else refused); None: a fresh
    unique hidden name."""
    path = Path(path)
    check_regular(path, "file")
    if tmp is None:
        fd, tmp = new_temporary(path)
    else:
        tmp = Path(tmp)
        try:
            fd = create_exclusive(tmp)
        except FileExistsError:
            if not stat.S_ISREG(tmp.lstat().st_mode):
                raise OSError(_not_regular(tmp, "the temporary file")) from None
            tmp.unlink()  # a killed writer's leftover (the caller's lock says so)
            fd = create_exclusive(tmp)
        except OSError as err:
            if err.errno == errno.ELOOP:
                raise OSError(_not_regular(tmp, "the temporary file")) from None
            raise
    try:
        with os.fdopen(fd, "w" if text else "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_directory(path.parent)


def replace_file(path: str | Path, data: str | bytes, tmp: str | Path | None = None) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`replacing`). Returns ``path``."""
    raw = data.encode() if isinstance(data, str) else bytes(data)
    with replacing(path, tmp=tmp) as f:
        f.write(raw)
    return Path(path)
