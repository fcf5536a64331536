"""What a result depends on, as digests: the package's code version and files' contents.

``tdhl reproduce`` and ``tdhl tune`` key their cached cells by these, so that a changed policy
file, catalog or any change to the code is never served from an old cell.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

_PACKAGE_ROOT = Path(__file__).resolve().parent
_SKIPPED_DIRS = frozenset({"__pycache__", "policies"})
"""Not part of the code version: byte-code caches, and the shipped policies (a cell that reads
one keys it by its own content, :func:`file_digest`)."""
_SUFFIXES = frozenset({".py", ".yaml", ".yml", ".urdf", ".obj", ".npz"})
_SKIPPED_FILES = frozenset({"assets/tuned.yaml"})
"""Not part of the code version: the tuned values, which :func:`tdhl.experiments.reproduce.plan`
writes into each train cell's own config (so its key has them): re-tuning one row changes that
row's cells only."""


def file_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 (first 16 hex digits) of a file's bytes; a clear error if it cannot be read.
    Memoised per (path, size, mtime): a cell's key is read many times per run."""
    p = Path(path)
    st = p.stat()
    return _digest(str(p.resolve()), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=1024)
def _digest(path: str, size: int, mtime_ns: int) -> str:
    p = Path(path)
    h = hashlib.sha256()
    try:
        with p.open("rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                h.update(block)
    except IsADirectoryError:
        raise ValueError(f"{p}: is a folder, not a file") from None
    return h.hexdigest()[:16]


_PINNED: list[str | None] = [None]


def pin_code_version(version: str | None) -> None:
    """Make :func:`code_version` return ``version`` in this process (None: compute it again).
    A run's worker processes are pinned to their parent's version, so that every cell of one
    run has its keys from one version even if the source changes on disk while it runs (a
    worker's own digest would then differ and look for its train cell under another key)."""
    _PINNED[0] = version


def code_version() -> str:
    """A digest of the package's code and assets (source files, catalog, URDF, meshes,
    sensor calibration tables; not the shipped policies nor the tuned values): any edit to
    what the program does changes it. Computed once per process (~10 ms), unless pinned
    (:func:`pin_code_version`)."""
    return _PINNED[0] or _computed_code_version()


@functools.cache
def _computed_code_version() -> str:
    h = hashlib.sha256()
    for root, dirs, files in os.walk(_PACKAGE_ROOT):
        dirs[:] = sorted(d for d in dirs if d not in _SKIPPED_DIRS)
        for name in sorted(files):
            path = Path(root) / name
            rel = path.relative_to(_PACKAGE_ROOT).as_posix()
            if path.suffix not in _SUFFIXES or rel in _SKIPPED_FILES:
                continue
            h.update(rel.encode())
            h.update(b"\0")
            h.update(path.read_bytes())
            h.update(b"\0")
    return h.hexdigest()[:16]
