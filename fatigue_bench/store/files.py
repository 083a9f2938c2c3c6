"""Writing and reading inside a run folder without ever leaving it, and one writer at a time.

* No file of a run folder is followed through a symbolic link: appends open with
  ``O_NOFOLLOW``, replacements write a fresh temporary file (``O_EXCL``) and rename it
  over the name, which replaces a link instead of writing through it.
  A file with another name (a hard link) is never written either: it would change the
  other name's file too.
* Reads are of regular files only, bounded in size.
* :class:`FolderLock` is an exclusive ``fcntl`` lock held for a writer's whole life; the
  kernel releases it when the process dies, even by ``kill -9``.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import socket
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..profile.errors import InputError

#: the largest JSON or YAML file of a run folder that is read back
MAX_METADATA_BYTES = 64 * 1024 * 1024


class NotInFolder(InputError):
    """A file of the run folder is not what it should be (a link, not a regular file)."""


def _refuse_link(path: Path) -> None:
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if stat.S_ISLNK(st.st_mode):
        raise NotInFolder.single(
            str(path),
            "is a symbolic link: a run folder's files are written in the folder itself, "
            "never through a link; remove the link",
        )
    _refuse_hard_link(path, st)


def _refuse_hard_link(path: Path, st: os.stat_result) -> None:
    """A regular file with another name elsewhere: writing it would write that one too."""
    if stat.S_ISREG(st.st_mode) and st.st_nlink > 1:
        raise NotInFolder.single(
            str(path),
            f"is a hard link ({st.st_nlink} names share it): a run folder's files are written "
            "in the folder itself, and writing this one would change the other names too; "
            "replace it with a copy of its own (cp, then mv over it) or remove the link",
        )


def _open_own(path: Path, flags: int, mode: int = 0o644) -> int:
    """``os.open`` of a file of the run folder, never through a symbolic or a hard link."""
    try:
        fd = os.open(path, flags | os.O_NOFOLLOW | os.O_CLOEXEC, mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            _refuse_link(path)
        raise
    try:
        _refuse_hard_link(path, os.fstat(fd))
    except BaseException:
        os.close(fd)
        raise
    return fd


def open_append(path: Path, binary: bool = True):
    """``path`` opened for appending (created if missing), never through a link."""
    fd = _open_own(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    return os.fdopen(fd, "ab" if binary else "a", newline=None if binary else "")


def truncate(path: Path, size: int) -> None:
    """Cut ``path`` to ``size`` bytes, never through a link."""
    fd = _open_own(path, os.O_WRONLY)
    try:
        os.ftruncate(fd, size)
    finally:
        os.close(fd)


def new_file_mode() -> int:
    """The mode ``open()`` gives a new file: 0o666 less the process's umask (``mkstemp``
    gives 0o600 whatever the umask, and a colleague's ``watch`` could not read the run).
    The umask is read by setting it: for that instant it is the stricter 0o077, so that a
    file another thread creates meanwhile is never more open than it would be."""
    mask = os.umask(0o077)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_writer(path: Path, fsync: bool = True) -> Iterator:
    """A binary file that replaces ``path`` in one step when the block ends without error
    (with the mode a new file gets under the umask)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, new_file_mode())
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_atomic(path: Path, data: bytes, fsync: bool = True) -> None:
    with atomic_writer(path, fsync) as f:
        f.write(data)


def write_json_atomic(path: Path, data: dict) -> None:
    write_atomic(path, (json.dumps(data, indent=2, allow_nan=True) + "\n").encode())


def read_regular(path: Path, limit: int = MAX_METADATA_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, never through a link."""
    flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            _refuse_link(path)
        raise
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise NotInFolder.single(str(path), "is not a regular file")
        data = f.read(limit + 1)
    if len(data) > limit:
        raise NotInFolder.single(str(path), f"is larger than {limit} bytes: not a run's file")
    return data


def make_empty_folder(path: Path, kind: str, hint: str) -> None:
    """Create ``path`` for a new ``kind`` ("run folder", "sweep folder"), which is never
    made over a folder that holds anything (InputError naming ``hint``, what to do)."""
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise InputError.single(
            str(path), f"already exists and is not empty: a {kind} is never overwritten; {hint}"
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError.single(str(path), f"cannot be created: {exc.strerror}") from None


def fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def not_a_link(path: Path) -> None:
    """Refuse a sub-folder of a run folder that is a link (writes would leave the folder)."""
    _refuse_link(path)


def writer_of(folder: Path, name: str = "run.lock") -> str:
    """Who writes ``folder`` now, in words ('' when no process holds its lock): a reader
    (a report, ``watch``) tells a run in progress from one that stopped."""
    try:
        fd = os.open(folder / name, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return ""
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return FolderLock._holder(fd)
    finally:
        os.close(fd)  # (a lock taken is released with it)
    return ""


class FolderLock:
    """An exclusive lock on a folder, held by one writer (a run, a resume, a sweep).

    The lock file says who holds it (process, host, command, since); a second writer
    is refused with exit 2, naming that process.
    """

    def __init__(self, folder: Path, name: str = "run.lock"):
        self.path = folder / name
        self._fd: int | None = None

    def acquire(self, command: str, since: str) -> None:
        try:
            fd = _open_own(self.path, os.O_RDWR | os.O_CREAT)
        except OSError as exc:
            raise InputError.single(
                str(self.path.parent), f"cannot be locked for writing: {exc.strerror}"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = self._holder(fd)
            os.close(fd)
            raise InputError.single(
                str(self.path.parent),
                f"is being written by another process ({holder}): one writer at a time, "
                "so two runs never mix their cycles in one folder; wait for it to end, "
                "or stop it",
            ) from None
        self._before = os.pread(fd, 4096, 0)  # what it said: a refused writer says it again
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "command": command,
            "since": since,
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        self._fd = fd

    @staticmethod
    def _holder(fd: int) -> str:
        try:
            info = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
            return (
                f"process {info.get('pid')} on {info.get('host')}, "
                f"'{info.get('command')}', since {info.get('since')}"
            )
        except (ValueError, OSError):
            return "a process that did not say who it is"

    def release(self, restore: bool = False) -> None:
        """Let go of the lock (``restore``: a writer refused before it wrote anything puts
        back what the lock file said, so that a refusal leaves the folder as it was)."""
        if self._fd is not None:
            if restore:
                os.ftruncate(self._fd, 0)
                os.pwrite(self._fd, self._before, 0)
            os.close(self._fd)  # closing the descriptor releases the lock
            self._fd = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def writer_alive(self) -> bool | None:
        """Whether a process holds the lock now, seen from outside without taking it (None:
        cannot tell). The holder it names is asked: on this host, whether that process
        lives; on another host, nothing can be told from here."""
        try:
            info = json.loads(read_regular(self.path, 4096).decode() or "{}")
        except (OSError, ValueError):
            return None
        pid, host = info.get("pid"), info.get("host")
        if not isinstance(pid, int) or host != socket.gethostname():
            return None
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:  # another user's process: it lives
            return True
        return True
