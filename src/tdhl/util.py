"""Small shared helpers: atomic file writes, thread caps, interrupts and worker set-up."""

from __future__ import annotations

import contextlib
import errno
import importlib
import json
import math
import os
import signal
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temp file in the same folder, fsync, then ``os.replace``.

    A reader never sees a half-written file, and a killed writer leaves the old file intact.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
        os.replace(tmp, target)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if is_disk_full(exc):  # one clear error naming the file (errno kept for is_disk_full)
            assert isinstance(exc, OSError)
            raise OSError(
                exc.errno,
                f"the disk is full: {target} could not be written; the previous "
                f"{target.name} (if any) is intact",
                str(target),
            ) from None
        raise
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Text flavour of :func:`atomic_write_bytes` (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, ±inf: a metric with no samples) made None, so
    that it is strict JSON (``null``) that any parser reads (jq, JavaScript), not Python's
    ``NaN`` extension."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def dumps_json(obj: Any, indent: int | None = None) -> str:
    """Strict JSON of ``obj`` (non-finite floats as ``null``, keys sorted): what every file and
    ``--json`` output a user reads is written with."""
    return json.dumps(json_safe(obj), indent=indent, sort_keys=True, allow_nan=False)


def atomic_write_json(path: str | os.PathLike[str], obj: Any, strict: bool = True) -> Path:
    """Write ``obj`` as pretty JSON atomically: strict JSON (:func:`dumps_json`), or with
    ``strict=False`` Python's JSON with NaN kept (internal caches read back by this package,
    whose metrics stay floats)."""
    text = dumps_json(obj, indent=2) if strict else json.dumps(obj, indent=2, sort_keys=True)
    return atomic_write_text(path, text + "\n")


def cast_floats(state: Mapping[str, Any], half: bool) -> dict[str, Any]:
    """A state dict with its floating tensors as float16 (``half``) or float32; other entries
    unchanged (the shipped policies store weights as float16)."""
    return {
        k: (v.half() if half else v.float()) if v.is_floating_point() else v
        for k, v in state.items()
    }


def lists_to_tuples(value: Any) -> Any:
    """``value`` with every (nested) list made a tuple: YAML lists as hashable config values."""
    return tuple(lists_to_tuples(v) for v in value) if isinstance(value, list) else value


def cap_threads(n: int = 1) -> None:
    """Cap BLAS/OpenMP/torch threads for worker processes on small machines."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, str(n))
    try:
        import torch

        torch.set_num_threads(n)
    except ImportError:  # pragma: no cover - torch is a dependency, but keep sim usable without
        pass


def die_with_parent() -> None:
    """Make this (worker) process receive SIGTERM when its parent dies (Linux; a no-op
    elsewhere). A pool initializer: a ``tdhl reproduce`` / ``tune`` / ``eval`` killed with
    SIGTERM or SIGKILL would otherwise leave its spawned workers running their cells."""
    import ctypes
    import multiprocessing
    import signal
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - no prctl: keep the default
        return
    parent = multiprocessing.parent_process()
    if parent is not None and os.getppid() != parent.pid:  # it died before the call
        os._exit(1)  # pragma: no cover


# -- interrupts ------------------------------------------------------------------------------
#
# The protocol every long-running command follows (``tdhl train|eval|reproduce|tune|probe``):
# * the CLI calls :func:`install_interrupt_handlers`, so SIGTERM raises :class:`Terminated` in
#   the main process just as SIGINT (Ctrl-C) raises ``KeyboardInterrupt``;
# * worker processes start with :func:`worker_init`: they ignore SIGINT (a Ctrl-C reaches the
#   whole foreground process group) and die with their parent, so only the parent decides;
# * library code that holds work catches ``KeyboardInterrupt``, stops its workers (terminate,
#   not join), keeps what is finished, and raises :class:`Interrupted` with one line saying what
#   was kept and how to go on;
# * the CLI prints that line and exits 130 (SIGINT) or 143 (SIGTERM).


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main process by the handler of :func:`install_interrupt_handlers`."""


class Interrupted(KeyboardInterrupt):
    """A command stopped by SIGINT/SIGTERM after keeping its finished work; ``kept`` says what
    was kept and how to resume."""

    def __init__(self, kept: str, signum: int = int(signal.SIGINT)) -> None:
        super().__init__(kept)
        self.kept = kept
        self.signum = signum


def interrupt_signum(exc: BaseException) -> int:
    """The signal behind an interrupt exception: SIGTERM for :class:`Terminated` (or an
    :class:`Interrupted` raised from one), SIGINT otherwise."""
    if isinstance(exc, Interrupted):
        return exc.signum
    return int(signal.SIGTERM) if isinstance(exc, Terminated) else int(signal.SIGINT)


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated()


def install_interrupt_handlers() -> None:
    """Main process: SIGTERM raises :class:`Terminated`; SIGINT keeps Python's
    ``KeyboardInterrupt``; a stopped worker's broken fd-sharing connection prints nothing
    (:func:`_quiet_peer_loss`)."""
    signal.signal(signal.SIGTERM, _raise_terminated)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    _quiet_peer_loss()


def _quiet_peer_loss() -> None:
    """Drop the traceback that multiprocessing's resource-sharer thread prints when the peer
    it hands a file descriptor to (torch tensors travel to pool workers that way) dies during
    the hand-over — what a stopped worker does; it is reported through ``sys.excepthook``
    straight from that thread. Every other error still prints."""
    import sys

    if getattr(sys.excepthook, "_tdhl_quiet", False):
        return
    previous = sys.excepthook

    def hook(kind: type[BaseException], value: BaseException, tb: Any) -> None:
        if issubclass(kind, (EOFError, ConnectionError)):
            frame = tb
            while frame is not None:
                if frame.tb_frame.f_code.co_filename.endswith("resource_sharer.py"):
                    return
                frame = frame.tb_next
        previous(kind, value, tb)

    hook._tdhl_quiet = True  # type: ignore[attr-defined]
    sys.excepthook = hook


def worker_init() -> None:
    """Initializer of every worker pool: ignore SIGINT (the parent handles it and stops the
    workers), end on SIGTERM without leaving a pool queue locked (:func:`_worker_sigterm`), die
    with the parent and silence PyBullet's banner."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_sigterm)
    signal.signal(signal.SIGALRM, _worker_sigterm)  # the retry of a deferred exit
    _quiet_peer_loss()
    die_with_parent()
    quiet_import_pybullet()


@contextlib.contextmanager
def spawning_workers() -> Iterator[None]:
    """Ignore SIGINT in this (main) process while worker processes are spawned, so that they
    start with it ignored too — a Ctrl-C during their start-up, before :func:`worker_init`
    runs, would otherwise print a traceback from each. A Ctrl-C in that window is lost: the
    spawn takes well under a second. (Blocking SIGINT instead, to keep that Ctrl-C, does not
    protect the workers: multiprocessing's resource tracker unblocks it when it starts.)
    Outside the main thread this is a no-op."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


_DEFERRED_EXITS = [0]
_MAX_DEFERRED_EXITS = 20
"""Retries (50 ms apart) of an exit deferred while a result is being sent: then it exits anyway
(the parent has stopped reading)."""


def _worker_sigterm(signum: int, frame: Any) -> None:
    """SIGTERM in a pool worker (``pool.terminate()``, a SIGTERM to the whole process group,
    the parent's death). Dying at once (the default) is wrong in the pool's queue I/O: a worker
    killed while it waits for work holds the task queue's lock, one killed while it sends a
    result the result queue's, and the parent's ``pool.terminate()`` then waits on that lock for
    ever. So: waiting for work, SystemExit (it unwinds, releasing the lock); sending, exit once
    sent; anywhere else, ``os._exit`` at once (no lock is held, nothing is printed)."""
    where = _queue_call(frame)
    if where == "get":
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends it at once
        raise SystemExit(128 + signal.SIGTERM)
    if where == "put" and _DEFERRED_EXITS[0] < _MAX_DEFERRED_EXITS:
        _DEFERRED_EXITS[0] += 1
        signal.setitimer(signal.ITIMER_REAL, 0.05)
        return
    os._exit(128 + signal.SIGTERM)


def _queue_call(frame: Any) -> str | None:
    """``get`` / ``put`` when ``frame`` is inside that method of a multiprocessing queue."""
    queues = os.path.join("multiprocessing", "queues.py")
    while frame is not None:
        code = frame.f_code
        if code.co_name in ("get", "put") and code.co_filename.endswith(queues):
            return str(code.co_name)
        frame = frame.f_back
    return None


def quiet_import_pybullet() -> None:
    """Import ``pybullet`` with its C-level "pybullet build time" banner (printed on stderr at
    import, once per process, which litters every worker's output) sent to /dev/null."""
    import sys

    if "pybullet" in sys.modules:
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = (os.dup(1), os.dup(2))
    except (OSError, ValueError):  # pragma: no cover - no usable fds
        importlib.import_module("pybullet")
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        importlib.import_module("pybullet")
    finally:
        _flush_c_stdio()  # the banner may sit in a C stdio buffer
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (devnull, *saved):
            os.close(fd)


def _flush_c_stdio() -> None:
    import ctypes

    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no libc
        pass


def is_disk_full(exc: BaseException) -> bool:
    """True for the errors of a full disk or an exceeded quota."""
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)
