"""Safe, checked reading of the files ``tdhl train`` writes (and the shipped policies).

Every load goes through here: torch files with ``weights_only=True`` (tensors and plain data,
never arbitrary objects), the flat baselines' metadata with an unpickler that admits only the
normaliser's classes, and every way a file can be unusable — missing, a directory, empty,
truncated, random bytes, a torch or zip file of something else — ends in one
:class:`CheckpointError` naming the file and what is wrong with it.
"""

from __future__ import annotations

import io
import os
import pickle
import warnings
import zipfile
import zlib
from pathlib import Path
from typing import Any

_ZIP_MAGIC = b"PK\x03\x04"


class CheckpointError(ValueError):
    """A checkpoint or policy file that cannot be used: the message names the file and says
    what is wrong with it (one line; raised ``from None``)."""


class StorageFullError(OSError):
    """A checkpoint could not be written because the disk is full (or the quota exceeded):
    ``errno`` is ENOSPC / EDQUOT (so :func:`tdhl.util.is_disk_full` holds), ``filename`` the
    file, and the message says that the previous checkpoint is intact and how to go on."""


def unusable(path: str | os.PathLike[str], what: str, why: str) -> CheckpointError:
    """The error for ``path`` not being a usable ``what`` (e.g. "readable TDHL-RL
    checkpoint")."""
    return CheckpointError(f"{path} is not a {what}: {why}")


def check_file(path: str | os.PathLike[str], what: str, missing: str | None = None) -> Path:
    """``path`` as a Path once it is a non-empty regular file that can be opened; a missing
    file is a :class:`FileNotFoundError` (``missing`` as its message), anything else a
    :class:`CheckpointError`."""
    p = Path(path)
    if p.is_dir():
        raise unusable(p, what, "it is a directory, not a file")
    if not p.exists():
        raise FileNotFoundError(missing or f"{p} does not exist")
    try:
        size = p.stat().st_size
        with p.open("rb"):
            pass
    except OSError as exc:
        raise unusable(p, what, f"it cannot be opened ({exc.strerror or exc})") from None
    if size == 0:
        raise unusable(p, what, "the file is empty (0 bytes)")
    return p


def archive_problem(data: bytes) -> str | None:
    """Why ``data`` is not a complete zip archive (None: it is one)."""
    if not data:
        return "it is empty (0 bytes)"
    # The archive's end record must end the file: a truncated checkpoint.zip can still hold
    # the end record of the model.zip stored inside it, which would pass for a whole archive.
    end = data.rfind(b"PK\x05\x06", max(0, len(data) - 65_557))
    comment = int.from_bytes(data[end + 20 : end + 22], "little") if end >= 0 else 0
    whole = end >= 0 and end + 22 + comment == len(data)
    if whole and zipfile.is_zipfile(io.BytesIO(data)):
        return None
    if data.startswith(_ZIP_MAGIC):
        return f"it is truncated or corrupt (an incomplete archive of {len(data):,} bytes)"
    return "unrecognised content (not an archive that tdhl writes)"


def load_torch(
    source: str | os.PathLike[str] | bytes, what: str, name: str | os.PathLike[str] | None = None
) -> Any:
    """``torch.load(..., weights_only=True)`` of a file (or the bytes of an archive entry called
    ``name``), with every failure a :class:`CheckpointError` about ``name`` (default: the
    file). Only the zip format of ``torch.save`` is read (tdhl has never written another)."""
    import torch

    if isinstance(source, bytes):
        data, label = source, name if name is not None else "<bytes>"
    else:
        p = check_file(source, what)
        label = name if name is not None else p
        data = p.read_bytes()
    problem = archive_problem(data)
    if problem is not None:
        raise unusable(label, what, problem)
    try:
        with warnings.catch_warnings():  # torch warns about pickle protocols on odd files
            warnings.simplefilter("ignore")
            return torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        why = "it holds Python objects other than tensors and plain data, which tdhl never loads"
    except Exception:  # whatever torch raises on a damaged archive: the file is the problem
        why = "it is corrupt (torch cannot read the archive)"
    raise unusable(label, what, why) from None


def read_zip(path: str | os.PathLike[str], what: str) -> dict[str, bytes]:
    """The entries of a zip file by name, every failure a :class:`CheckpointError`."""
    p = check_file(path, what)
    data = p.read_bytes()
    problem = archive_problem(data)
    if problem is not None:
        raise unusable(p, what, problem)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            return {n: zf.read(n) for n in zf.namelist()}
    except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, ValueError) as exc:
        raise unusable(p, what, f"it is corrupt ({exc})") from None


_SAFE_GLOBALS = {
    ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy.dtypes", "Float64DType"),
    ("numpy.dtypes", "Float32DType"),
    ("numpy.dtypes", "Int64DType"),
}
"""What the flat baselines' ``tdhl.pkl`` may name: VecNormalize's running statistics (numpy
arrays) in plain containers; anything else is refused."""


class _SafeUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in _SAFE_GLOBALS:
            raise pickle.UnpicklingError(f"refusing to load {module}.{name}")
        return super().find_class(module, name)


def safe_unpickle(data: bytes, label: str | os.PathLike[str], what: str) -> Any:
    """Unpickle ``data`` admitting only the classes of :data:`_SAFE_GLOBALS`."""
    try:
        return _SafeUnpickler(io.BytesIO(data)).load()
    except pickle.UnpicklingError:
        why = "it holds Python objects other than the normaliser's statistics"
    except Exception:  # any other failure of a restricted unpickler: damaged bytes
        why = "its metadata is corrupt"
    raise unusable(label, what, why) from None


__all__ = [
    "CheckpointError",
    "StorageFullError",
    "archive_problem",
    "check_file",
    "load_torch",
    "read_zip",
    "safe_unpickle",
    "unusable",
]
