"""The OpenCL context, queue and built kernels: built once, held, reused.

Programs are specialized with -D options (lighting mode, specular, outputs,
precision, ...) and cached per process in :class:`Device`; compiled
binaries persist across processes under ``<cache dir>/binaries``
(:class:`BinaryCache`: a program loads from its binary in a tenth of the
time the ICD's own source cache takes), and a build from source goes
through the ICD's cache (PoCL's kcache, ``$POCL_CACHE_DIR``, for which
pyopencl skips its cache) or else pyopencl's, under ``<cache dir>/pyopencl``.

Several processes sharing one cache folder (``bake batch --jobs N``, a Dask
cluster) race when they build the same program at once (PoCL issues #430,
#1480), and pyopencl's cache lock is a plain file that a killed process
leaves behind (the next build then waits a minute and fails).  So every
build here runs under an ``fcntl.flock`` on ``<cache dir>/kernel-build.lock``:
the kernel drops that lock when its holder dies, even by SIGKILL, and a
pyopencl lock file found while holding it can only be stale, so it is removed.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import threading
import time
import warnings

from .abi import BUILD_DEFINES
from .errors import BakeInputError
from .paths import default_cache_dir, kernel_dir

_NO_OPENCL_HELP = (
    "no OpenCL platform found: install one with `pip install 'pyopencl[pocl]'` "
    "(a CPU driver), or your GPU vendor's OpenCL driver"
)


def kernel_source(name: str) -> str:
    """The text of kernels/NAME as it is on disk."""
    with open(os.path.join(kernel_dir(), name), encoding="utf-8") as fh:
        return fh.read()


_INCLUDE = re.compile(r"^[ \t]*#[ \t]*include[ \t]+(?:<([\w.]+)>|BAKER_ANGLE\((\w+)\))[ \t]*"
                      r"(?:/\*[^\n]*?\*/[ \t]*|//[^\n]*)?$", re.MULTILINE)


def program_source(name: str, defines: dict[str, object] | None = None, depth: int = 0) -> str:
    """kernels/NAME with every ``#include <file>`` of kernels/ written in
    place (``BAKER_ANGLE(MACRO)``: the file the -D option MACRO names, in
    kernels/ or by absolute path), each
    behind a ``#line`` so errors still name the file and line.

    The program is built from this self-contained text because PoCL looks
    up an include in the process' working directory before any -I folder:
    a user's own baker.h or brick.cl beside their mesh would be compiled in
    (seen: a segfaulting build). Guards in the headers keep a header
    included twice from defining anything twice. It also makes the text
    pyopencl's binary cache keys on cover every file the program reads."""
    if depth > 8:
        raise RuntimeError(f"kernels/{name}: includes nested too deep")
    text = _pattern_file_text(name, defines)
    if text is None:
        text = kernel_source(name)

    def inline(match: re.Match) -> str:
        target = match.group(1) or str((defines or {}).get(match.group(2), ""))
        if not target:  # a branch that needs the define; an error only if it is taken
            return f'#error "build with -D{match.group(2)}"'
        # a kernels/ file by name, or (a -D option's) a registered pattern's
        # source beside its module by absolute path (patterns.source_path)
        named = re.fullmatch(r"[\w.]+", target) or (match.group(2) and os.path.isabs(target))
        kept = _pattern_file_text(target, defines) is not None
        if not named or not (kept or os.path.isfile(os.path.join(kernel_dir(), target))):
            raise RuntimeError(f"kernels/{name}: no kernels/{target!r} to include")
        line = text.count("\n", 0, match.end()) + 2
        return (f'#line 1 "{target}"\n{program_source(target, defines, depth + 1)}\n'
                f'#line {line} "{name}"')

    return _INCLUDE.sub(inline, text)


def _pattern_file_text(name: str, defines: dict[str, object] | None) -> str | None:
    """The text of a user's pattern file (-DPATTERN_SOURCE, -DPATTERN_DIGEST)
    as it was read when its bake's parameters were made
    (baker/patterns/_file.py), so a file changed since is not compiled in;
    None for every other file."""
    defines = defines or {}
    if "PATTERN_DIGEST" not in defines or name != defines.get("PATTERN_SOURCE"):
        return None
    from .patterns._file import source_text

    text = source_text(name, str(defines["PATTERN_DIGEST"]))
    if text is None:
        raise RuntimeError(f"{name}: its text of content {defines['PATTERN_DIGEST']} "
                           "was never read in this process")
    return text


# a compiler diagnostic: clang's "file:line:col: error: msg", PoCL's
# "error: file:line:col: msg"
_DIAGNOSTIC = re.compile(r"^(?:(?:fatal )?error: )?(?P<file>[^\s:][^:\n]*):(?P<line>\d+):"
                         r"(?:(?P<col>\d+):)?\s*(?:(?:fatal )?error:\s*)?(?P<msg>.*)$",
                         re.MULTILINE)


def pattern_compile_error(path: str, log: str) -> BakeInputError:
    """The one line a user's pattern file that does not compile gets: its
    first error in that file (file:line:column: the compiler's message),
    else the build's first error wherever it is."""
    errors = [m for m in _DIAGNOSTIC.finditer(log)
              if not m.group("msg").startswith(("warning", "note"))]
    own = [m for m in errors if os.path.abspath(m.group("file").strip('"')) == path]
    m = (own or errors or [None])[0]
    if m is None:
        tail = " ".join(log.strip().splitlines()[-3:])[:300]
        return BakeInputError(f"{path}: the OpenCL compiler refused the pattern: {tail}")
    where = f"{m.group('file')}:{m.group('line')}" + (f":{m.group('col')}" if m.group("col")
                                                       else "")
    if not own:
        return BakeInputError(f"{path}: the pattern does not compile: {where}: error: "
                              f"{m.group('msg').strip()}")
    return BakeInputError(f"{where}: error: {m.group('msg').strip()}")


# What the compiler said for each build of this process, in order:
# {"program": file, "log": text}, builds with an empty log left out.  Kept
# here, not warned: `bake --verbose` shows it and the --json report keeps it.
_BUILD_LOG: list[dict[str, str]] = []


def build_log(since: int = 0) -> list[dict[str, str]]:
    """The compiler's output of this process' builds from entry `since` on
    (``len(build_log())`` marks where a caller's builds begin)."""
    return _BUILD_LOG[since:]


def _compiler_log(prog, device) -> str:
    """The build log of `prog` on `device`, stripped ("" if the driver has none)."""
    import pyopencl as cl

    try:
        return str(prog.get_build_info(device, cl.program_build_info.LOG) or "").strip()
    except cl.Error:
        return ""


# The count clang prints on the process' stderr after a compile with
# diagnostics (PoCL compiles in-process); the diagnostics are in the log.
_CLANG_COUNT = re.compile(rb"^\d+ (?:warnings?|errors?)(?: and \d+ errors?)? generated\.\n?$")
_STDERR_LOCK = threading.Lock()


@contextlib.contextmanager
def quiet_compiler():
    """Run a program build without the ICD's own lines on the process'
    stderr: file descriptor 2 goes to a temporary file meanwhile, and what
    landed there (another thread's output, too) is written back after,
    less clang's "N warnings generated." lines (their diagnostics are in
    the program's build log)."""
    import tempfile

    with _STDERR_LOCK:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (AttributeError, OSError, ValueError):  # no usable stderr: nothing to quiet
            yield
            return
        with tempfile.TemporaryFile() as spool:
            os.dup2(spool.fileno(), 2)
            try:
                yield
            finally:
                with contextlib.suppress(AttributeError, OSError, ValueError):
                    sys.stderr.flush()
                os.dup2(saved, 2)
                os.close(saved)
                spool.seek(0)
                kept = b"".join(line for line in spool if not _CLANG_COUNT.match(line))
                if kept:
                    os.write(2, kept)


def list_devices() -> list[tuple[str, str, object]]:
    """[(spec "P:D", description, cl.Device)] for every OpenCL device."""
    import pyopencl as cl

    try:
        platforms = cl.get_platforms()
    except cl.Error:
        return []
    out = []
    for pi, platform in enumerate(platforms):
        try:
            devices = platform.get_devices()
        except cl.Error:
            continue
        for di, dev in enumerate(devices):
            out.append((f"{pi}:{di}", f"{platform.name.strip()} / {dev.name.strip()}", dev))
    return out


def pick_device(spec: str | None):
    """Choose an OpenCL device: SPEC is "P:D" (platform:device indices) or a
    case-insensitive substring of "platform / device"; default: the first
    GPU, else the first device, passing over one that cannot build a
    program where there are several.  Env BAKER_DEVICE gives a default SPEC."""
    import pyopencl as cl

    devices = list_devices()
    if not devices:
        raise BakeInputError(_NO_OPENCL_HELP)
    spec = spec or os.environ.get("BAKER_DEVICE") or None
    if spec:
        for key, desc, dev in devices:
            if spec == key or spec.lower() in desc.lower():
                return dev
        known = "; ".join(f"{k} = {d}" for k, d, _ in devices)
        raise BakeInputError(f"no OpenCL device matches --device {spec!r}; available: {known}")
    # GPUs first, then the rest, each kind in the platforms' order
    ordered = sorted((dev for _, _, dev in devices),
                     key=lambda dev: not dev.type & cl.device_type.GPU)
    if len(ordered) > 1:
        # a device that cannot build a program is passed over (PoCL from pip
        # beside a system PoCL on a CPU its LLVM does not know: _UNKNOWN_CPU)
        for dev in ordered:
            if device_builds(dev):
                return dev
    return ordered[0]


# What clang says when PoCL asks it for the CPU its LLVM named "generic": a
# CPU newer than that LLVM (PoCL 3.0 from pip has LLVM 14, which does not
# know AMD Zen 5), where no program builds at all.
_UNKNOWN_CPU = "unknown target CPU"


def unknown_cpu_help(device) -> str:
    """The one line for a device whose compiler does not know the CPU."""
    return (f"the OpenCL device {device.name.strip()!r} ({device.platform.version.strip()}) "
            f"cannot compile for this CPU, which its LLVM does not know: install a newer "
            f"PoCL (Debian and Ubuntu: apt install pocl-opencl-icd; bake then picks the "
            f"device that builds) or name another with --device")


def device_builds(dev) -> bool:
    """Whether a one-line program builds on `dev`: tried once per device,
    driver and platform version, the answer kept in ``<cache
    dir>/devices`` (a try costs 10-70 ms, reading the answer nothing), so
    only the first process on a machine with several devices pays it."""
    import hashlib

    import pyopencl as cl

    h = hashlib.sha256()
    for part in (dev.name, dev.version, dev.driver_version, dev.platform.name,
                 dev.platform.version):
        h.update(part.encode("utf-8", "surrogateescape") + b"\0")
    path = os.path.join(default_cache_dir(), "devices", h.hexdigest()[:32])
    with contextlib.suppress(OSError), open(path, encoding="ascii") as fh:
        return fh.read().strip() == "builds"
    with build_lock(), quiet_compiler():
        try:
            cl.Program(cl.Context([dev]), "__kernel void probe(__global int *a) { a[0] = 1; }"
                       ).build()
            builds = True
        except cl.Error:
            builds = False
    with contextlib.suppress(OSError):
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = f"{path}.tmp-{os.getpid()}"
        with open(tmp, "w", encoding="ascii") as fh:
            fh.write("builds\n" if builds else "cannot build\n")
        os.replace(tmp, path)
    return builds


# The work-group size of the launches over a mesh's triangles or vertices.
# Left to the driver, PoCL takes the largest size that divides the count
# and compiles a work-group function for each size it meets: a mesh it has
# not seen cost every cold bake 0.1-0.17 s of compiling (two such launches,
# measured on the Zen 5 with the system's PoCL 3.1), and a prime count ran
# in groups of one item.  Padded to a multiple of one size, every mesh runs
# the functions compiled once; those kernels return early past their count.
GROUP_1D = 64


def grid_1d(n: int) -> tuple[tuple[int], tuple[int]]:
    """((global,), (local,)) of a launch over n items, n rounded up to a
    multiple of GROUP_1D (at least one group)."""
    return (max(1, -(-int(n) // GROUP_1D)) * GROUP_1D,), (GROUP_1D,)


@contextlib.contextmanager
def build_lock():
    """Hold the inter-process program-build lock; yields the folder for
    pyopencl's binary cache (None: pyopencl's default, when the cache folder
    cannot be written or the platform has no fcntl)."""
    root = default_cache_dir()
    try:
        import fcntl

        os.makedirs(root, exist_ok=True)
        fd = os.open(os.path.join(root, "kernel-build.lock"), os.O_RDWR | os.O_CREAT, 0o644)
    except (ImportError, OSError):
        yield None
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        binary_dir = os.path.join(root, "pyopencl")
        with contextlib.suppress(OSError):
            os.makedirs(binary_dir, exist_ok=True)
            os.unlink(os.path.join(binary_dir, "lock"))  # stale: see module docstring
        yield binary_dir
    finally:
        os.close(fd)  # releases the flock


# The folder's size past which BinaryCache.store removes the binaries used
# longest ago (a PoCL binary is about 4 MB: some 60 variants).
BINARY_CACHE_BYTES = 256 << 20
# A temporary binary older than this was left by a writer that died.
STALE_TEMP_SECONDS = 600


class BinaryCache:
    """Built programs kept as device binaries, beside pyopencl's cache.

    pyopencl's cache skips a device whose driver caches its own source
    builds (``pyopencl.characterize.has_src_build_cache``: PoCL), and
    PoCL's cache still costs 45-60 ms a program on a hit (it preprocesses
    the source to find the entry), where a program from its binary builds
    in 5-10 ms: about 0.25 s of CPU in every bake's six programs
    (measured: docs/performance.md, Fixed costs).  The key is the source
    text (includes written in place), the build options and what names the
    compiler (device, driver and platform versions), so a binary is only
    ever loaded by the compiler that made it.  Used under ``build_lock``,
    so processes never race on a file; a binary that will not load is
    rebuilt from source and replaced."""

    def __init__(self, binary_dir: str | None, device, source: str, options: list[str]):
        import hashlib

        self.folder = None if binary_dir is None else os.path.join(
            os.path.dirname(binary_dir), "binaries")
        self.device = device
        h = hashlib.sha256()
        for part in (source, "\0".join(options), device.name, device.version,
                     device.driver_version, device.platform.name, device.platform.version):
            h.update(part.encode("utf-8", "surrogateescape"))
            h.update(b"\0")
        self.path = None if self.folder is None else os.path.join(
            self.folder, h.hexdigest() + ".bin")

    def load(self, context):
        """The program built from the kept binary, or None (none kept, or
        one the driver refuses)."""
        import pyopencl as cl

        if self.path is None:
            return None
        try:
            with open(self.path, "rb") as fh:
                binary = fh.read()
        except OSError:
            return None
        try:
            prog = cl.Program(context, [self.device], [binary]).build()
        except (cl.Error, cl.RuntimeError, ValueError):
            return None
        with contextlib.suppress(OSError):
            os.utime(self.path)  # used now: the last to go
        return prog

    def store(self, prog) -> None:
        """Keep `prog`'s binary (atomically: a temporary file, renamed),
        then trim the folder to BINARY_CACHE_BYTES.  A folder that cannot
        be written keeps nothing; the bake goes on."""
        import tempfile

        import pyopencl as cl

        if self.path is None:
            return
        try:
            binary = prog.get_info(cl.program_info.BINARIES)[0]
        except (cl.Error, IndexError):
            return
        if not binary:
            return
        tmp = None
        try:
            os.makedirs(self.folder, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=".tmp-")
            with os.fdopen(fd, "wb") as fh:
                fh.write(binary)
            os.replace(tmp, self.path)
            tmp = None
            self._trim()
        except OSError:
            pass
        finally:
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)

    def _trim(self) -> None:
        entries = []
        for entry in os.scandir(self.folder):
            if entry.name.startswith(".tmp-"):
                # an old one is a dead writer's (a live one renames its own
                # within the build); a recent one may be another lock's
                with contextlib.suppress(OSError):
                    if time.time() - entry.stat().st_mtime > STALE_TEMP_SECONDS:
                        os.unlink(entry.path)
            elif entry.name.endswith(".bin"):
                with contextlib.suppress(OSError):
                    st = entry.stat()
                    entries.append((st.st_mtime, st.st_size, entry.path))
        total = sum(e[1] for e in entries)
        for _, size, path in sorted(entries):
            if total <= BINARY_CACHE_BYTES:
                break
            if path != self.path:
                with contextlib.suppress(OSError):
                    os.unlink(path)
                    total -= size


class Device:
    """One OpenCL context + in-order queue, and the programs built on it.

    ``kernel(file, name, defines)`` returns a built ``cl.Kernel``; each
    (file, defines) variant is built once per process.
    """

    def __init__(self, spec: str | None = None):
        import pyopencl as cl

        self.cl = cl
        # before any build (and before a prebuild's thread starts), so the
        # mesh loader's catch_warnings saves and restores a state that has it
        warnings.filterwarnings("ignore", category=cl.CompilerWarning)
        self.device = pick_device(spec)
        self.context = cl.Context([self.device])
        self.queue = cl.CommandQueue(self.context)
        self.name = f"{self.device.platform.name.strip()} / {self.device.name.strip()}"
        self.has_fp64 = bool(self.device.double_fp_config)
        # sequential work (the skyline layout) runs on a CPU device only
        self.is_cpu = bool(self.device.type & cl.device_type.CPU)
        self._programs: dict[tuple, object] = {}
        self._kernels: dict[tuple, object] = {}
        self._lock = threading.Lock()
        self.build_seconds = 0.0
        self.builds = 0
        self.user_kernels = False  # a user's pattern file built here (its kernels may not return)

    def program(self, filename: str, defines: dict[str, object] | None = None):
        # every build gets the host's shared constants (baker/abi.py)
        defines = dict(sorted({**BUILD_DEFINES, **(defines or {})}.items()))
        key = (filename, tuple(defines.items()))
        prog = self._programs.get(key)
        if prog is not None:  # built: no wait on the lock for another thread's build
            return prog
        with self._lock:
            prog = self._programs.get(key)
            if prog is None:
                self.user_kernels |= "PATTERN_DIGEST" in defines
                # no -I: program_source writes every include in place, so the
                # build reads no folder, and the caches' keys (the text and
                # the options) do not change with where the package sits: a
                # fresh checkout or install reuses the binaries already built
                options = []
                for k, v in defines.items():
                    options.append(f"-D{k}" if v is True else f"-D{k}={v}")
                t0 = time.perf_counter()
                # pyopencl warns "Non-empty compiler output" for any log
                # (PoCL's are ABI notes on float16 arguments): the log is kept
                # below instead.  A filter for that category alone, kept for
                # the process (re-added here, which moves it first, never
                # twice): catch_warnings would swap the process-wide filters
                # while another thread's catch_warnings (the mesh loader,
                # beside a prebuild) swaps them back, letting the warning out
                warnings.filterwarnings("ignore", category=self.cl.CompilerWarning)
                with build_lock() as binary_dir, quiet_compiler():
                    try:
                        source = program_source(filename, defines)
                        binaries = BinaryCache(binary_dir, self.device, source, options)
                        prog = binaries.load(self.context)
                        if prog is None:
                            prog = self.cl.Program(self.context, source).build(
                                options=options, cache_dir=binary_dir
                            )
                            binaries.store(prog)
                    except self.cl.RuntimeError as exc:
                        if "PATTERN_DIGEST" in defines:  # a user's pattern file: theirs to fix
                            raise pattern_compile_error(str(defines["PATTERN_SOURCE"]),
                                                        str(exc)) from None
                        if _UNKNOWN_CPU in str(exc):  # no program builds here
                            raise BakeInputError(unknown_cpu_help(self.device)) from None
                        raise RuntimeError(
                            f"building {filename} {options} failed: {exc}"
                        ) from exc
                log = _compiler_log(prog, self.device)
                if log:
                    _BUILD_LOG.append({"program": filename, "log": log})
                self.build_seconds += time.perf_counter() - t0
                self.builds += 1
                self._programs[key] = prog
            return prog

    def prebuild(self, programs: list[tuple[str, dict[str, object] | None]]) -> Prebuild:
        """Build `programs` ((file name, defines) each, in order) on a thread
        of their own while the caller goes on: the OpenCL compiler runs
        without the GIL, so a cold bake's kernels (a tenth of a second each,
        even from the binary cache) are ready once its load and unwrap are
        done instead of after them.  A failed build is not kept: the
        caller's own build of that program fails as it would have."""
        thread = Prebuild(self, programs)
        thread.start()
        return thread

    def kernel(self, filename: str, name: str, defines: dict[str, object] | None = None):
        defines = dict(sorted((defines or {}).items()))
        key = (filename, name, tuple(defines.items()))
        k = self._kernels.get(key)
        if k is None:
            k = getattr(self.program(filename, defines), name)
            self._kernels[key] = k
        return k


class Prebuild(threading.Thread):
    """Device.prebuild's thread.  A build has the process' stderr spooled
    (quiet_compiler), so a caller that fails meanwhile calls cancel() before
    it reports: no further build starts, and the one under way ends and
    writes back what the caller wrote there."""

    def __init__(self, device: Device, programs: list[tuple[str, dict[str, object] | None]]):
        super().__init__(name="baker-prebuild", daemon=True)
        self.device, self.programs = device, programs
        self.stopped = threading.Event()

    def run(self) -> None:
        for filename, defines in self.programs:
            if self.stopped.is_set():
                return
            try:
                self.device.program(filename, defines)
            except Exception:  # raised again where the program is needed
                return

    def cancel(self, wait: bool = True) -> None:
        """No further builds; with `wait`, until the one under way is done."""
        self.stopped.set()
        if wait and self.is_alive():
            self.join()


def settle_stderr() -> None:
    """Wait for a build under way to give the process its stderr back, and
    let none start after: for a process about to exit, so that nothing it
    wrote meanwhile is left in a build's spool (quiet_compiler)."""
    _STDERR_LOCK.acquire()


class BufferPool:
    """Device buffers kept from one band to the next, one per name: a bake's
    bands are the same size but the last, and a fresh buffer costs the first
    kernel that writes it a page fault per page.  Holds at most one buffer a
    name, so memory stays that of one band."""

    def __init__(self, device: Device):
        self.device = device
        self._bufs: dict[str, object] = {}

    def clear(self) -> None:
        """Let every buffer go (the bands are done: a .tx's make_texture,
        after them, then has their memory)."""
        self._bufs.clear()

    def get(self, name: str, nbytes: int):
        """A READ_WRITE buffer of nbytes for `name` (its old contents, if any)."""
        buf = self._bufs.get(name)
        if buf is None or buf.size != nbytes:
            cl = self.device.cl
            buf = self._bufs[name] = None  # let the old one go first
            buf = self._bufs[name] = cl.Buffer(self.device.context, cl.mem_flags.READ_WRITE,
                                               max(nbytes, 1))
        return buf


# set while wait_interruptibly waits: a Ctrl-C then leaves a kernel running
# on the device, which the process must not wait for on its way out
_WAITING = threading.Event()


# set when such a wait was interrupted: wait_event stops waiting too
_ABANDONED = threading.Event()


# the wait_events under way (threads waiting on a pattern file's kernels)
_ACTIVE = [0]
_ACTIVE_LOCK = threading.Lock()
# set when Ctrl-C came while such a wait was under way
_LEFT = threading.Event()


def abandon_waits() -> None:
    """Ctrl-C (cli's SIGINT handler): every wait_event stops waiting; a
    kernel of a pattern file may be left running if one was waiting."""
    with _ACTIVE_LOCK:
        if _ACTIVE[0] or _WAITING.is_set():
            _LEFT.set()
    _ABANDONED.set()


def resume_waits() -> None:
    """A new bake of a pattern file: its waits wait again (after an earlier
    Ctrl-C this process survived)."""
    _ABANDONED.clear()


def kernel_left_running() -> bool:
    """Whether Ctrl-C came while this process waited on a user's pattern
    kernel, which may then run on (cli exits without the cleanup that
    would wait for it)."""
    return _LEFT.is_set() or _WAITING.is_set()


def wait_event(event, poll: float = 0.002) -> None:
    """Wait for one OpenCL event by polling (another thread's wait, e.g. the
    writer's for a block of pixels); raises RuntimeError once a
    wait_interruptibly was interrupted, so no thread waits on a kernel that
    may never end."""
    complete = 0  # CL_COMPLETE
    with _ACTIVE_LOCK:
        _ACTIVE[0] += 1
    try:
        while event.command_execution_status > complete:
            if _ABANDONED.is_set():
                raise RuntimeError("the bake was interrupted")
            time.sleep(poll)
    finally:
        with _ACTIVE_LOCK:
            _ACTIVE[0] -= 1


def wait_interruptibly(device: Device, poll: float = 0.002) -> None:
    """Wait for everything enqueued on the device's queue by polling a
    marker: a Python sleep, which Ctrl-C interrupts, where a blocking read
    would wait in the driver for as long as the kernel runs (a user's
    pattern that never returns)."""
    cl = device.cl
    marker = cl.enqueue_marker(device.queue)
    device.queue.flush()
    complete = cl.command_execution_status.COMPLETE
    _WAITING.set()
    try:
        status = marker.command_execution_status
        while status > complete:  # queued, submitted, running; negative: failed
            time.sleep(poll)
            status = marker.command_execution_status
    except BaseException:  # Ctrl-C: the kernel may run on, and nothing waits for it
        _LEFT.set()
        _ABANDONED.set()
        raise
    _WAITING.clear()


_default: dict[str | None, Device] = {}


def cpu_device(create: bool = True) -> Device | None:
    """A Device on a CPU, for sequential work (the skyline layout of
    baker/unwrap/skyline.py): one this process already made (the bake's
    own, so no second context), else, with `create`, the first CPU device
    of the first platform that has one; None when there is none (or OpenCL
    cannot start)."""
    for dev in list(_default.values()):
        if dev.is_cpu:
            return dev
    if not create:
        return None
    try:
        import pyopencl as cl

        key = next((k for k, _, d in list_devices() if d.type & cl.device_type.CPU), None)
        return None if key is None else get_device(key)
    except Exception:  # no pyopencl, no ICD, a context that fails: the caller's NumPy
        return None


def existing_device(fp64: bool = False) -> Device | None:
    """A Device this process already made (a CPU one first; with `fp64`,
    one with float64), or None: for work beside a bake that should start
    no context of its own (the OBJ's lines: baker/io/obj_lines.py)."""
    devices = [d for d in list(_default.values()) if d.has_fp64 or not fp64]
    return next((d for d in devices if d.is_cpu), devices[0] if devices else None)


def get_device(spec: str | None = None) -> Device:
    """The process-wide Device for SPEC (created on first use)."""
    dev = _default.get(spec)
    if dev is None:
        try:
            dev = Device(spec)
        except BakeInputError:
            raise
        except Exception as exc:  # pyopencl raises its own types when no ICD loads
            raise BakeInputError(f"{_NO_OPENCL_HELP} ({exc})") from None
        _default[spec] = dev
    return dev
