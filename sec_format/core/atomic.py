"""Writing outputs so that nothing on disk is ever lost or half-written.

One mechanism for every writer of the toolkit (re-exported by
:mod:`sec_format.core.document` as ``atomic_file`` and ``atomic_write``):

* a regular file (or a path not there yet) is written to a temporary file
  beside it, synced and renamed over it; a failure removes the temporary file
  and leaves the old file whole. A symlink is followed: its target is replaced
  and the link stays a link.
* ``-`` is standard output; a FIFO, a character device (``/dev/null``,
  ``/dev/stdout``) or a socket is written through, never replaced. The data is
  gathered first, so a failure writes nothing there either.
* a folder (GraphML ``--split``) is built beside the target and swapped in with
  one atomic ``renameat2(RENAME_EXCHANGE)`` where the system has it, so readers
  and concurrent writers always see a whole folder; elsewhere it falls back to
  two renames, retried when a concurrent writer got in between.
* every temporary file and folder is locked (``flock``) while its writer lives;
  the next write to the same target removes those whose writer died (killed
  mid-write), and leaves the live ones of concurrent writers alone.
* new files and folders get the permissions the umask allows (``0o666`` and
  ``0o777`` less the umask); a replaced file or folder keeps its mode.

A write that fails raises :class:`~sec_format.core.errors.WriteError` naming the output.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import stat
import sys
import tempfile
from pathlib import Path
from typing import IO, Callable, Iterator

from .errors import Location, SecError, WriteError

try:  # POSIX; elsewhere temporary files are not locked and not cleaned up
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

__all__ = ["STDIO", "atomic_file", "atomic_write", "atomic_folder", "output_folder", "output_guard", "clean_stale",
           "current_umask"]

#: The name that means standard output (when written) and standard input (when read).
STDIO = "-"
_SPOOL_BYTES = 64 * 1024 * 1024
#: Guards called with (name as given, resolved path, is_folder) before anything is written.
_GUARDS: list[Callable[[str, Path, bool], None]] = []


@contextlib.contextmanager
def output_guard(check: Callable[[str, Path, bool], None]) -> Iterator[None]:
    """Run ``check`` before every write made inside the block (the CLI refuses to overwrite its inputs)."""
    _GUARDS.append(check)
    try:
        yield
    finally:
        _GUARDS.remove(check)


def current_umask() -> int:
    """The process umask, read without changing it where the system allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_through(name: str) -> bool:
    """True for ``-`` and for what must be written into rather than replaced (FIFO, device, socket, /dev/fd/N)."""
    if name == STDIO:
        return True
    try:
        st = os.stat(name)
    except OSError:
        return False
    if not stat.S_ISREG(st.st_mode) and not stat.S_ISDIR(st.st_mode):
        return True
    # /dev/stdout, /dev/fd/N and /proc/self/fd/N name an open descriptor even when it is a file
    # (`sec convert x.json /dev/stdout >> log`): write into it, never rename over what it points at
    real = os.path.realpath(name)
    return real.startswith(("/dev/", "/proc/")) or os.path.abspath(name).startswith(("/dev/", "/proc/"))


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str]) -> Iterator[IO[bytes]]:
    """An open binary file whose contents replace ``path`` only when the block succeeds (see the module)."""
    name = os.fspath(path)
    through = _write_through(name)
    target = Path(name) if through else Path(os.path.realpath(name))
    for check in list(_GUARDS):
        check(name, target, False)
    if through:
        with _through(name) as fh:
            yield fh
        return
    if target.is_dir():
        raise WriteError("is a folder; give a file name", Location(file=name))
    fd, tmp, lock = _begin(name, target, folder=False)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _mode(target, 0o666))
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, SecError):
            raise _write_error(name, exc) from exc
        raise
    finally:
        os.close(lock)


def atomic_write(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` through :func:`atomic_file`."""
    with atomic_file(path) as fh:
        fh.write(data.encode("utf-8") if isinstance(data, str) else data)


def _fd_of(name: str) -> int | None:
    """The descriptor ``/dev/stdout``, ``/dev/stderr``, ``/dev/fd/N`` or ``/proc/self/fd/N`` names."""
    fixed = {"/dev/stdin": 0, "/dev/stdout": 1, "/dev/stderr": 2}
    if name in fixed:
        return fixed[name]
    m = re.fullmatch(r"/(?:dev|proc/self)/fd/(\d+)", name)
    return int(m.group(1)) if m else None


@contextlib.contextmanager
def _through(name: str) -> Iterator[IO[bytes]]:
    """Gather the output, then copy it into stdout, a FIFO or a device: nothing is written if the block fails."""
    with tempfile.SpooledTemporaryFile(max_size=_SPOOL_BYTES) as spool:
        yield spool  # type: ignore[misc]
        spool.seek(0)
        try:
            if name == STDIO:
                sys.stdout.flush()
                out = sys.stdout.buffer
                shutil.copyfileobj(spool, out)
                out.flush()
            elif _fd_of(name) is not None:  # an open descriptor: write into it as it is (append mode kept)
                sys.stdout.flush()
                sys.stderr.flush()
                with os.fdopen(os.dup(_fd_of(name)), "wb") as out:  # type: ignore[arg-type]
                    shutil.copyfileobj(spool, out)
            else:
                with open(name, "wb") as out:
                    shutil.copyfileobj(spool, out)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise _write_error("<stdout>" if name == STDIO else name, exc) from exc


@contextlib.contextmanager
def atomic_folder(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A new empty folder that replaces the folder ``path`` as a whole when the block succeeds."""
    name = os.fspath(path)
    if name == STDIO:
        raise WriteError("a folder cannot be written to standard output", Location(file="-"))
    target = Path(os.path.realpath(name))
    if target.exists() and not target.is_dir():
        raise WriteError("exists and is not a folder", Location(file=name))
    for check in list(_GUARDS):
        check(name, target, True)
    _, tmp, lock = _begin(name, target, folder=True)
    built = Path(tmp)
    try:
        yield built
        os.chmod(built, _mode(target, 0o777))
        _swap_in(built, target)
    except BaseException as exc:
        shutil.rmtree(built, ignore_errors=True)
        if isinstance(exc, OSError) and not isinstance(exc, SecError):
            raise _write_error(name, exc) from exc
        raise
    finally:
        os.close(lock)


def output_folder(path: str | os.PathLike[str]) -> Path:
    """The folder ``path`` that outputs are written into, made (with its parents) if missing.

    A folder that cannot be made (a file in the way, no permission, no space)
    is a :class:`~sec_format.core.errors.WriteError` naming it, like any output that
    cannot be written (the CLI's exit 73), not an unreadable input.
    """
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not os.access(folder, os.W_OK | os.X_OK):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), os.fspath(folder))
    except OSError as exc:
        raise _write_error(os.fspath(path), exc) from exc
    return folder


def _begin(name: str, target: Path, folder: bool) -> tuple[int, str, int]:
    """Clean up after dead writers of ``target``, then a locked temporary file or folder beside it."""
    clean_stale(target.parent, target.name)
    try:
        return _locked_temp(target.parent, target.name, folder)
    except OSError as exc:
        raise _write_error(name, exc) from exc


def _mode(target: Path, base: int) -> int:
    """The mode of the existing ``target``, else ``base`` less the umask."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        return base & ~current_umask()


def _write_error(name: str, exc: OSError) -> WriteError:
    return WriteError(f"cannot write: {exc.strerror or exc}", Location(file=name))


# ------------------------------------------------------------ folder swap
def _exchange(a: Path, b: Path) -> bool | None:
    """Swap ``a`` and ``b`` atomically: True done, False ``b`` missing, None not supported here."""
    if sys.platform != "linux":
        return None
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err == errno.ENOENT:
        return False
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EPERM):
        return None
    raise OSError(err, os.strerror(err), str(b))


def _swap_in(built: Path, target: Path, tries: int = 100) -> None:
    """Put the folder ``built`` at ``target``; what was there is removed. Safe under concurrent writers."""
    for _ in range(tries):
        swapped = _exchange(built, target)
        if swapped:  # ``built`` now holds the previous folder
            shutil.rmtree(built, ignore_errors=True)
            return
        if swapped is None and target.exists():
            # no atomic exchange: move the old folder aside under a cleanable temporary name
            aside = Path(tempfile.mkdtemp(prefix=f".{_temp_stem(target.parent, target.name)}.", suffix=".tmp",
                                          dir=target.parent))
            try:
                os.rename(target, aside / "previous")
            except FileNotFoundError:
                pass
            finally:
                shutil.rmtree(aside, ignore_errors=True)
        try:
            os.rename(built, target)
            return
        except OSError as exc:  # a concurrent writer put its folder there in between: swap again
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
    raise OSError(errno.EBUSY, "too many concurrent writers", str(target))


# ------------------------------------------------------------ temporary files and their clean-up
#: what a temporary name adds to its stem: the dot before it, ``.`` + 8 random characters and ``.tmp``
_TEMP_EXTRA = len(".") + len(".xxxxxxxx.tmp")


def _name_max(directory: str | os.PathLike[str]) -> int:
    """The longest file name (in bytes) ``directory`` takes (``NAME_MAX``, 255 where it cannot be asked)."""
    try:
        return os.pathconf(directory, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        return 255


def _temp_stem(directory: str | os.PathLike[str], name: str) -> str:
    """The stem of the temporary names for ``name``: ``name`` itself, or cut to fit ``NAME_MAX``.

    A temporary name is ``.STEM.XXXXXXXX.tmp``; for a long (legal) output name
    that would be too long, so the stem is the name's first bytes and a hash of
    the whole name (``.aaaa…~1f2e3d4c.XXXXXXXX.tmp``), the same for every write to it.
    """
    raw = os.fsencode(name)
    room = _name_max(directory) - _TEMP_EXTRA
    if len(raw) <= room:
        return name
    import hashlib

    tag = "~" + hashlib.sha256(raw).hexdigest()[:8]
    return os.fsdecode(raw[:max(room - len(tag), 1)]) + tag


def _locked_temp(directory: Path, name: str, folder: bool) -> tuple[int, str, int]:
    """A new temporary file (or folder) for ``name``, locked for as long as the returned lock fd is open."""
    prefix = f".{_temp_stem(directory, name)}."
    while True:
        if folder:  # the folder's own descriptor is the lock; no file descriptor to write to (-1)
            tmp = tempfile.mkdtemp(prefix=prefix, suffix=".tmp", dir=directory)
            try:
                fd = os.open(tmp, os.O_RDONLY)
            except FileNotFoundError:  # a cleaner took it before we could lock it: make another
                continue
        else:
            fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=directory)
        if fcntl is None:  # pragma: no cover
            return (-1, tmp, fd) if folder else (fd, tmp, os.dup(fd))
        fcntl.flock(fd, fcntl.LOCK_EX)
        try:  # a cleaner may have removed it between creation and lock: then make another
            if os.stat(tmp, follow_symlinks=False).st_ino == os.fstat(fd).st_ino:
                return (-1, tmp, fd) if folder else (fd, tmp, os.dup(fd))
        except FileNotFoundError:
            pass
        os.close(fd)


def _stale_pattern(name: str) -> re.Pattern[str]:
    # ours: .NAME.XXXXXXXX.tmp; earlier versions also left .NAME.XXXXXXXX and .NAME.old.XXXXXXXX folders
    return re.compile(rf"^\.{re.escape(name)}\.(?:old\.)?[a-z0-9_]{{8}}(?:\.tmp)?$")


def clean_stale(directory: str | os.PathLike[str], name: str) -> list[str]:
    """Remove the temporary files and folders of writes to ``name`` in ``directory`` whose writer died.

    A temporary file is removed only when its lock can be taken, that is when
    no live process is writing it. Returns the names removed.
    """
    if fcntl is None:  # pragma: no cover
        return []
    pattern = _stale_pattern(_temp_stem(directory, name))
    removed: list[str] = []
    try:
        entries = os.listdir(directory)
    except OSError:
        return removed
    for entry in entries:
        if not pattern.match(entry):
            continue
        path = os.path.join(directory, entry)
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue  # a live writer holds it
        try:
            st = os.stat(path, follow_symlinks=False)
            if st.st_ino != os.fstat(fd).st_ino:
                continue
            if stat.S_ISDIR(st.st_mode):
                shutil.rmtree(path, ignore_errors=True)
            elif stat.S_ISREG(st.st_mode):
                os.unlink(path)
            else:
                continue
            removed.append(entry)
        except OSError:
            pass
        finally:
            os.close(fd)
    return removed
