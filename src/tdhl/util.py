"""Small shared helpers: atomic file writes, thread caps, interrupts and worker set-up."""

from __future__ import annotations

import errno
import json
import os
import signal
import tempfile
from collections.abc import Mapping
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
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Text flavour of :func:`atomic_write_bytes` (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as pretty JSON atomically."""
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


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
    ``KeyboardInterrupt``."""
    signal.signal(signal.SIGTERM, _raise_terminated)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def worker_init() -> None:
    """Initializer of every worker pool: ignore SIGINT (the parent handles it and stops the
    workers), default SIGTERM, die with the parent, cap threads and silence PyBullet's banner."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent()
    quiet_import_pybullet()


def quiet_import_pybullet() -> None:
    """Import ``pybullet`` with its C-level "pybullet build time" banner sent to /dev/null
    (it prints on fd 1 at import, once per process, which litters every worker's output)."""
    import sys

    if "pybullet" in sys.modules:
        return
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):  # pragma: no cover - no usable fd 1
        import pybullet  # noqa: F401
        return
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 1)
            import pybullet  # noqa: F401
        finally:
            os.dup2(saved, 1)
            os.close(devnull)
    finally:
        os.close(saved)


def is_disk_full(exc: BaseException) -> bool:
    """True for the errors of a full disk or an exceeded quota."""
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)
