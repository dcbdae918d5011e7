"""Files written atomically, and the one place that knows temporary names.

Every file the tool writes (textures, UV meshes, cache entries, batch
sidecars, bench reports) is written under a temporary name in its final
folder and renamed into place with ``os.replace``, so a failed or killed
run leaves earlier files untouched and nothing half written.  A temporary
name is ``.<stem>.tmp-<pid>-<hex><ext>``: hidden, beside its final file,
keeping the extension (OpenImageIO and NumPy choose a format by it) and the
writer's process id, by which :func:`sweep_dead_temps` tells what a killed
run left from what a live one is still writing.
"""

from __future__ import annotations

import errno
import glob
import os
import secrets
import tempfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TypeVar

from ..errors import BakeInputError, BakeWriteError

TEMP_MARK = ".tmp-"
F = TypeVar("F")


def temp_path(final: str | os.PathLike) -> str:
    """A fresh temporary name for `final`, in its folder (see the module docstring)."""
    folder, name = os.path.split(os.path.abspath(os.fspath(final)))
    stem, ext = os.path.splitext(name)
    return os.path.join(folder, f".{stem}{TEMP_MARK}{os.getpid()}-{secrets.token_hex(4)}{ext}")


@dataclass
class Transaction:
    """Stage files under temporary names; ``commit`` renames them into place
    in the order they were staged, ``abort`` deletes them.

    As a context manager it commits on success and aborts on any exception."""

    staged: list[tuple[str, str]] = field(default_factory=list)
    # folders stage() made for its files, removed again by abort() if empty
    made: list[str] = field(default_factory=list)

    def stage(self, final: str) -> str:
        """The temporary path to write `final` to (its folder made if missing)."""
        self._make_folder(os.path.dirname(os.path.abspath(final)))
        tmp = temp_path(final)
        self.staged.append((tmp, final))
        return tmp

    def staged_path(self, final: str) -> str | None:
        """The temporary file staged for `final` (None if it is not staged here),
        e.g. a texture that a .usdz packages before either is renamed into place."""
        return next((tmp for tmp, f in self.staged if f == final), None)

    def _make_folder(self, folder: str) -> None:
        missing = []
        while not os.path.isdir(folder):
            missing.append(folder)
            folder = os.path.dirname(folder)
        for f in reversed(missing):
            try:
                os.mkdir(f)
            except FileExistsError:  # another writer made it meanwhile: theirs
                continue
            self.made.append(f)

    def adopt(self, other: Transaction) -> None:
        """Take over another transaction's staged files (committed after ours)."""
        self.staged += other.staged
        self.made += other.made
        other.staged, other.made = [], []

    def commit(self) -> list[str]:
        done = []
        for tmp, final in self.staged:
            os.replace(tmp, final)
            done.append(final)
        self.staged, self.made = [], []
        return done

    def abort(self) -> None:
        for tmp, _ in self.staged:
            try:
                os.unlink(tmp)
            except OSError:  # never written, or already renamed into place
                pass
        for folder in reversed(self.made):
            try:
                os.rmdir(folder)
            except OSError:  # something else was put there meanwhile: keep it
                pass
        self.staged, self.made = [], []

    def __enter__(self) -> Transaction:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.abort()


def atomic_write(path: str | os.PathLike, data: bytes | str | Callable[[str], object]) -> str:
    """Write `path` atomically: bytes, text (UTF-8), or a callable that writes
    the file at the temporary path it is given.  Returns `path`."""
    final = os.fspath(path)
    with Transaction() as txn:
        tmp = txn.stage(final)
        if callable(data):
            data(tmp)
        else:
            mode, enc = ("wb", None) if isinstance(data, bytes) else ("w", "utf-8")
            with open(tmp, mode, encoding=enc) as fh:
                fh.write(data)
    return final


def _pid_alive(pid: int) -> bool:
    """Whether process `pid` may still write: it exists and is not a zombie
    (a killed process whose parent, also killed, has not been reaped yet)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read()
    except OSError:
        return True  # no procfs: assume it runs
    end = stat.rfind(b")")  # "pid (comm) state ...": comm may hold spaces
    return stat[end + 2 : end + 3] != b"Z"


def _writer_pid(path: str) -> int | None:
    try:
        return int(path.rsplit(TEMP_MARK, 1)[-1].split("-", 1)[0])
    except ValueError:
        return None


def sweep_dead_temps(folder: str | os.PathLike, stem_glob: str = "*") -> int:
    """Delete the temporary files in `folder` whose final file's stem matches
    the glob `stem_glob` (default: all) and whose writer, a process on this
    machine, is gone: what a killed run left.  Returns how many were removed."""
    removed = 0
    pattern = os.path.join(os.fspath(folder), f".{stem_glob}{TEMP_MARK}*")
    for path in glob.glob(pattern):
        pid = _writer_pid(path)
        if pid is None or pid == os.getpid() or _pid_alive(pid):
            continue
        try:
            os.unlink(path)
            removed += 1
        except OSError:
            pass
    return removed


def sweep_temps_of(finals: Iterable[str]) -> int:
    """:func:`sweep_dead_temps` for the temporaries of the files `finals` and of
    their siblings (``<stem>_<name>.<ext>``, the extra outputs)."""
    return sum(sweep_dead_temps(os.path.dirname(os.path.abspath(f)),
                                glob.escape(os.path.splitext(os.path.basename(f))[0]) + "*")
               for f in finals)


def format_for(path: str, formats: Mapping[str, F], what: str) -> F:
    """The entry of `formats` (by lower-case extension) for `path`, or a
    BakeInputError naming the extensions that can be written."""
    if os.path.isdir(path):
        raise BakeInputError(f"cannot write {what} {path!r}: it is a directory; name a file in it")
    ext = os.path.splitext(path)[1].lower()
    if ext not in formats:
        raise BakeInputError(
            f"cannot write {what} {path!r}: unknown extension {ext or '(none)'!r}; "
            f"use {', '.join(formats)}"
        )
    return formats[ext]


def check_writable(path: str, flag: str = "--out") -> None:
    """Fail early (before any work) if `path` cannot be written. A missing
    output folder is fine when it can be made (Transaction.stage makes it).
    flag: the option that named `path`, which the message says to change."""
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise BakeInputError(f"output path is a directory: {path}; name a file in it")
    existing = folder
    while not os.path.isdir(existing):
        if os.path.exists(existing):
            raise BakeInputError(f"output folder {existing} is a file, not a folder")
        existing = os.path.dirname(existing)
    # os.access() answers "yes" for root even on a read-only mount: try it
    try:
        fd, probe = tempfile.mkstemp(prefix=".baker-probe-", dir=existing)
    except OSError as exc:
        raise BakeInputError(
            f"output folder is not writable: {existing} ({_why_not(exc)}); "
            f"choose another {flag} folder"
        ) from None
    os.close(fd)
    os.unlink(probe)
    if os.path.exists(path) and not os.path.isfile(path):
        raise BakeInputError(f"output path exists and is not a regular file: {path}")


def _why_not(exc: OSError) -> str:
    """A plain reason a file cannot be created in a folder that exists."""
    reasons = {errno.EACCES: "permission denied", errno.EPERM: "permission denied",
               errno.EROFS: "a read-only file system", errno.ENOSPC: "no space left",
               errno.EDQUOT: "disk quota exceeded"}
    return reasons.get(exc.errno, "the system does not allow new files there")


# why the system refuses a write, in words: the errors that stop a bake with
# exit status 5 (BakeWriteError) rather than an internal error
WRITE_REFUSALS = {
    errno.ENOSPC: "no space left on the device",
    errno.EFBIG: "file too large (the file system's or the process's file-size limit, "
                 "ulimit -f)",
    errno.EDQUOT: "disk quota exceeded",
    errno.EIO: "input/output error",
    errno.EROFS: "the file system is read-only",
}


def write_refusal(path: str) -> OSError | None:
    """Why writes to the (staged, temporary) file `path` fail now, found by
    appending to it until a write fails (at most 4 MiB; the file is about to
    be deleted): the OSError, or None when the writes succeed.  For writers
    that report a failure without its errno (OpenImageIO, OpenUSD)."""
    probe = None
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    except FileNotFoundError:  # the writer removed it: a new file beside it
        try:
            fd, probe = tempfile.mkstemp(prefix=".baker-probe-",
                                         dir=os.path.dirname(os.path.abspath(path)))
        except OSError as exc:
            return exc
    except OSError as exc:
        return exc
    try:
        chunk = bytes(1 << 16)
        for _ in range(64):
            os.write(fd, chunk)
        os.fsync(fd)
    except OSError as exc:
        return exc
    finally:
        os.close(fd)
        if probe is not None:
            os.unlink(probe)
    return None


def write_error(final: str, exc: OSError | None, detail: str = "") -> BakeWriteError:
    """The one-line BakeWriteError for a failed write of the output `final`:
    its cause from `exc`'s errno, else `detail` (the writer's own words)."""
    errno_ = getattr(exc, "errno", None)
    if errno_ in WRITE_REFUSALS:
        cause = f"{WRITE_REFUSALS[errno_]} ({errno.errorcode[errno_]})"
    elif exc is not None and getattr(exc, "strerror", None):
        cause = exc.strerror
    else:
        cause = detail or "the system refused the write"
    return BakeWriteError(f"cannot write {final}: {cause}; earlier files are untouched")


def as_write_error(exc: BaseException, final: str, staged: str | None = None):
    """`exc` as a BakeWriteError naming `final` when it is the system refusing
    a write (an OSError of WRITE_REFUSALS, or one without an errno whose
    `staged` file now refuses writes); else None (the error stands)."""
    if isinstance(exc, BakeWriteError) or not isinstance(exc, OSError):
        return None
    if exc.errno in WRITE_REFUSALS:
        return write_error(final, exc)
    if exc.errno is None and staged is not None:
        why = write_refusal(staged)
        if why is not None and why.errno in WRITE_REFUSALS:
            return write_error(final, why)
    return None


def check_not_input(path: str, source: object) -> None:
    """Refuse to write over the mesh being baked (e.g. ``bake wall.obj --out
    wall.png`` would write its UV mesh to wall.obj)."""
    if not isinstance(source, str | os.PathLike) or not os.path.exists(path):
        return
    if os.path.exists(source) and os.path.samefile(path, source):
        raise BakeInputError(
            f"the UV mesh would overwrite the input mesh {os.fspath(source)}: "
            "pass --mesh-out OTHER.obj or --no-mesh-out"
        )

