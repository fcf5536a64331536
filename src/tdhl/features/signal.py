"""Signal-processing primitives for tactile streams (paper §3.4.1): causal low-pass, time-domain
statistics (``F_time``) and DFT band energies (``F_freq``).

Every function works along the **last** axis (time) and accepts any leading shape, so one call
handles all pads (and channels) at once. Units follow the input: if ``x`` is in N, energies are in
N², rates in N/s, and so on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy import signal as sps

from tdhl.arrays import Array

N_TIME_FEATURES = 5
"""Length of the last axis of :func:`time_features`."""
TIME_FEATURE_NAMES: tuple[str, ...] = ("peak", "mean", "std", "rms", "rate")
"""Names of the :func:`time_features` columns, in order."""

_MAX_MATRIX_BLOCK = 256
"""Blocks up to this many samples are filtered by exact precomputed block matrices (fast for the
short per-tick blocks); longer ones go through :func:`scipy.signal.sosfilt`."""


class StreamingLowpass:
    """Causal Butterworth low-pass applied block by block, keeping the filter state between calls.

    Filtering a signal in consecutive blocks gives the same result (to float rounding) as one
    :func:`scipy.signal.sosfilt` call over the whole signal with the same initial state. The state
    ``zi`` has scipy's layout ``(n_sections, *shape, 2)``.

    Short blocks (the 1–10 samples of one control tick) are filtered with block matrices computed
    once per block length from the filter itself, which costs a few µs instead of the ~50 µs of
    ``sosfilt``'s per-call overhead.

    A *bank* of filters is one object whose rows (axis 0 of ``shape``) have their own cutoff and
    start mode: pass sequences of length ``shape[0]`` for ``cutoff_hz`` and/or ``steady_start``.
    One call then filters every channel of a tick at once.

    Args:
        cutoff_hz: −3 dB cutoff frequency (Hz), ``0 < cutoff_hz < rate_hz / 2``; or one per row.
        rate_hz: sampling rate of the stream (Hz).
        order: Butterworth order (≥ 1).
        shape: leading shape of every block (e.g. ``(n_pads,)``); blocks are ``(*shape, n)``.
        steady_start: if true, the first block after construction/:meth:`reset` starts the filter
            in the steady state of its first sample (a constant input then passes unchanged, with
            no start-up ramp from zero); if false, the filter starts at rest (zero state), which
            suits zero-mean signals such as vibration. Or one flag per row.
    """

    def __init__(
        self,
        cutoff_hz: float | Sequence[float],
        rate_hz: float,
        order: int = 2,
        shape: tuple[int, ...] = (),
        steady_start: bool | Sequence[bool] = True,
    ) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive finite number, got {rate_hz!r}")
        if int(order) != order or order < 1:
            raise ValueError(f"order must be an integer ≥ 1, got {order!r}")
        if any(int(s) != s or s < 1 for s in shape):
            raise ValueError(f"shape must hold positive integers, got {shape!r}")
        self.shape = tuple(int(s) for s in shape)
        self.rate_hz = float(rate_hz)
        self.order = int(order)
        if isinstance(cutoff_hz, int | float):
            self.bank = False
            cutoffs = [float(cutoff_hz)]
        else:
            self.bank = True
            cutoffs = [float(c) for c in cutoff_hz]
            if not self.shape or len(cutoffs) != self.shape[0]:
                raise ValueError(
                    f"cutoff_hz: a sequence needs one cutoff per row of shape={self.shape}, "
                    f"got {len(cutoffs)}"
                )
        for c in cutoffs:
            if not (math.isfinite(c) and 0 < c < rate_hz / 2):
                raise ValueError(
                    f"cutoff_hz must satisfy 0 < cutoff_hz < rate_hz/2 = {rate_hz / 2:g} Hz, "
                    f"got {cutoff_hz!r}"
                )
        if isinstance(steady_start, bool | np.bool_):
            steady = np.array([bool(steady_start)])
        else:
            steady = np.array([bool(b) for b in steady_start])
            if not self.shape or steady.shape != self.shape[:1]:
                raise ValueError(
                    f"steady_start: a sequence needs one flag per row of shape={self.shape}"
                )
        self.steady_start: NDArray[np.bool_] = steady
        """Steady-start flag per row (one entry when the same for all rows)."""
        self.cutoff_hz: float | tuple[float, ...] = tuple(cutoffs) if self.bank else cutoffs[0]
        sos = [
            np.asarray(
                sps.butter(self.order, c, btype="low", fs=self.rate_hz, output="sos"),
                dtype=np.float64,
            )
            for c in cutoffs
        ]
        self.sos: Array = np.stack(sos) if self.bank else sos[0]
        """Second-order sections ``(n_sections, 6)``; ``(shape[0], n_sections, 6)`` for a bank."""
        self.n_sections = int(self.sos.shape[-2])
        # Steady state per unit input, (rows, S, 2), masked by the steady-start flags and shaped
        # to broadcast against (*shape, S, 2).
        zi_rows = np.stack([np.asarray(sps.sosfilt_zi(x), dtype=np.float64) for x in sos])
        zi_rows = zi_rows * steady.astype(np.float64)[:, None, None]
        ones = (1,) * max(len(self.shape) - 1, 0)
        self._zi_steady: Array = (
            zi_rows.reshape(zi_rows.shape[0], *ones, self.n_sections, 2)
            if self.shape
            else zi_rows[0]
        )
        self._blocks: dict[int, Array] = {}
        # Internal state layout (*shape, S*2); `zi` exposes scipy's (S, *shape, 2).
        self._state: Array = np.zeros((*self.shape, 2 * self.n_sections))
        self._started = False

    def reset(self) -> None:
        """Forget the stream: the next block starts the filter afresh (see ``steady_start``)."""
        self._state = np.zeros((*self.shape, 2 * self.n_sections))
        self._started = False

    @property
    def zi(self) -> Array:
        """Current filter state, :func:`scipy.signal.sosfilt` layout ``(n_sections, *shape, 2)``."""
        s = self._state.reshape(*self.shape, self.n_sections, 2)
        return np.ascontiguousarray(np.moveaxis(s, -2, 0))

    def _block_matrix(self, n: int) -> Array:
        """``M`` with ``[y, z'] = [x, z] @ M`` for a block ``x`` of ``n`` samples, ``z`` the
        flattened state before and ``z'`` after it (``(rows, n+m, n+m)`` for a bank). Built by
        running ``sosfilt`` on unit inputs and unit states, so it uses exactly scipy's state
        convention."""
        cached = self._blocks.get(n)
        if cached is not None:
            return cached
        n_s = self.n_sections
        m = 2 * n_s
        mats = []
        for sos in self.sos.reshape(-1, n_s, 6):
            y_x, z_x = sps.sosfilt(sos, np.eye(n), axis=-1, zi=np.zeros((n_s, n, 2)))
            zi_basis = np.eye(m).reshape(m, n_s, 2).transpose(1, 0, 2)  # (S, m, 2)
            y_z, z_z = sps.sosfilt(sos, np.zeros((m, n)), axis=-1, zi=zi_basis)
            mat = np.empty((n + m, n + m))
            mat[:n, :n] = np.asarray(y_x, dtype=np.float64)  # input → output
            mat[n:, :n] = np.asarray(y_z, dtype=np.float64)  # state → output
            mat[:n, n:] = np.asarray(z_x, dtype=np.float64).transpose(1, 0, 2).reshape(n, m)
            mat[n:, n:] = np.asarray(z_z, dtype=np.float64).transpose(1, 0, 2).reshape(m, m)
            mats.append(mat)
        out = np.stack(mats) if self.bank else mats[0]
        self._blocks[n] = out
        return out

    def __call__(self, x_block: Array) -> Array:
        """Filter one block ``(*shape, n)`` (time last); returns the filtered block (same shape)."""
        x = np.asarray(x_block, dtype=np.float64)
        if x.shape[:-1] != self.shape or x.ndim != len(self.shape) + 1:
            raise ValueError(f"x_block must have shape (*{self.shape}, n_samples), got {x.shape}")
        n = x.shape[-1]
        if n == 0:
            return x.copy()
        if not self._started:
            z0 = x[..., :1, None] * self._zi_steady  # (*shape, S, 2); 0 where not steady
            self._state = z0.reshape(*self.shape, 2 * self.n_sections)
            self._started = True
        if n <= _MAX_MATRIX_BLOCK:
            xz = np.concatenate((x, self._state), axis=-1)
            mat = self._block_matrix(n)
            if self.bank:
                yz = (xz.reshape(self.shape[0], -1, xz.shape[-1]) @ mat).reshape(xz.shape)
            else:
                yz = xz @ mat
            self._state = yz[..., n:]
            y: Array = yz[..., :n]
            return y
        zi = self.zi
        if self.bank:
            ys, zs = [], []
            for r in range(self.shape[0]):
                y_r, z_r = sps.sosfilt(self.sos[r], x[r], axis=-1, zi=zi[:, r])
                ys.append(np.asarray(y_r, dtype=np.float64))
                zs.append(np.asarray(z_r, dtype=np.float64))
            y_s, z_s = np.stack(ys), np.stack(zs, axis=1)
        else:
            y_r, z_r = sps.sosfilt(self.sos, x, axis=-1, zi=zi)
            y_s, z_s = np.asarray(y_r, dtype=np.float64), np.asarray(z_r, dtype=np.float64)
        self._state = np.ascontiguousarray(np.moveaxis(z_s, 0, -2)).reshape(
            *self.shape, 2 * self.n_sections
        )
        return y_s


def time_features(x: Array, dt_s: float) -> Array:
    """Time-domain statistics ``F_time`` along the last axis.

    Returns ``(*x.shape[:-1], 5)``: peak ``max|x|``, mean, standard deviation, RMS, and mean rate
    of change ``mean(|diff(x)|) / dt_s`` (units of ``x`` per second; 0 for a single sample).
    """
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] == 0:
        raise ValueError(f"x needs at least one sample along the last axis, got shape {a.shape}")
    from tdhl.features import _kernels

    flat = np.ascontiguousarray(a.reshape(-1, a.shape[-1]))
    out = np.empty((flat.shape[0], N_TIME_FEATURES))
    _kernels.time_features_2d(flat, float(dt_s), out)
    return out.reshape(*a.shape[:-1], N_TIME_FEATURES)


def time_features_reference(x: Array, dt_s: float) -> Array:
    """The numpy reference of :func:`time_features` (same definitions)."""
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] == 0:
        raise ValueError(f"x needs at least one sample along the last axis, got shape {a.shape}")
    n = a.shape[-1]
    mean = a.sum(axis=-1) * (1.0 / n)
    d = a - mean[..., None]
    var = np.einsum("...i,...i->...", d, d) * (1.0 / n)
    out = np.empty((*a.shape[:-1], N_TIME_FEATURES))
    out[..., 0] = np.abs(a).max(axis=-1)
    out[..., 1] = mean
    out[..., 2] = np.sqrt(var)
    out[..., 3] = np.sqrt(var + mean * mean)  # RMS² = variance + mean² (exact, no cancellation)
    if n > 1:
        out[..., 4] = np.abs(np.diff(a, axis=-1)).sum(axis=-1) * (1.0 / ((n - 1) * dt_s))
    else:
        out[..., 4] = 0.0
    return out


def hann(n: int) -> Array:
    """Periodic (DFT-even) Hann window of ``n`` samples."""
    return 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)


def power_spectrum(x: Array, rate_hz: float) -> tuple[Array, Array]:
    """One-sided power spectrum of the mean-removed, Hann-windowed signal along the last axis.

    Returns ``(freqs_hz, power)`` with ``power`` of shape ``(*x.shape[:-1], n//2 + 1)``, normalised
    so that its sum over all bins equals ``Σ((x − x̄)·w)² / Σw²`` — about the signal's variance (a
    sine of amplitude ``A`` sums to ``A²/2``). Units: those of ``x`` squared.
    """
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
    a = np.asarray(x, dtype=np.float64)
    n = a.shape[-1]
    if n < 2:
        raise ValueError(f"need at least 2 samples along the last axis, got shape {a.shape}")
    w = hann(n)
    return rfft_freqs(n, rate_hz), _power(a, w, _one_sided_gain(n, w))


def rfft_freqs(n: int, rate_hz: float) -> Array:
    """Bin frequencies (Hz) of an ``n``-sample :func:`numpy.fft.rfft` at ``rate_hz``."""
    return np.asarray(np.fft.rfftfreq(n, 1.0 / rate_hz), dtype=np.float64)


def _one_sided_gain(n: int, w: Array) -> Array:
    """Per-bin scale turning ``|rfft|²`` into the normalised one-sided power of
    :func:`power_spectrum` (doubles every bin but DC and, for even ``n``, Nyquist)."""
    g = np.full(n // 2 + 1, 2.0)
    g[0] = 1.0
    if n % 2 == 0:
        g[-1] = 1.0
    return g / (n * float(np.sum(w * w)))


def _power(a: Array, w: Array, gain: Array) -> Array:
    """Normalised one-sided power of ``(a − mean)·w`` for the periodic Hann ``w``."""
    n = a.shape[-1]
    if n < 4:
        spec = np.fft.rfft((a - a.mean(axis=-1, keepdims=True)) * w, axis=-1)
    else:
        # rfft((a − μ)·w) = rfft(a·w) − μ·rfft(w), and the periodic Hann's DFT is n/2 at bin 0,
        # −n/4 at bins ±1 and 0 elsewhere: remove the mean with two scalar updates, not a pass.
        spec = np.fft.rfft(a * w, axis=-1)
        mu = a.sum(axis=-1) * (1.0 / n)
        spec[..., 0] -= mu * (n / 2)
        spec[..., 1] += mu * (n / 4)
    p: Array = (spec.real**2 + spec.imag**2) * gain
    return p


def band_matrix(freqs_hz: Array, bands_hz: Sequence[tuple[float, float]]) -> Array:
    """``(n_bins, n_bands)`` 0/1 matrix assigning bin ``f`` to band ``(lo, hi)`` when
    ``lo < f ≤ hi`` (a band with ``lo == 0`` also takes the DC bin)."""
    f = np.asarray(freqs_hz, dtype=np.float64)
    m = np.zeros((f.size, len(bands_hz)))
    for j, (lo, hi) in enumerate(bands_hz):
        if not (0 <= lo < hi):
            raise ValueError(f"bands_hz[{j}] = {(lo, hi)!r} must satisfy 0 ≤ lo < hi")
        sel = (f > lo) & (f <= hi)
        if lo == 0:
            sel |= f == 0
        m[sel, j] = 1.0
    return m


def band_energies(x: Array, rate_hz: float, bands_hz: Sequence[tuple[float, float]]) -> Array:
    """Energy per frequency band (``F_freq``) along the last axis.

    The signal is mean-removed and Hann-windowed, transformed with :func:`numpy.fft.rfft`, and the
    normalised one-sided power of :func:`power_spectrum` is summed per band ``(lo, hi]`` Hz (the
    first band takes DC when ``lo == 0``). A sine of amplitude ``A`` contributes ``A²/2`` in total,
    so the units are those of ``x`` squared (N² for forces). Returns ``(*x.shape[:-1], n_bands)``.
    """
    freqs, p = power_spectrum(x, rate_hz)
    out: Array = p @ band_matrix(freqs, bands_hz)
    return out


def dominant_frequency_hz(
    x: Array, rate_hz: float, min_hz: float = 1.0, max_hz: float | None = None
) -> Array:
    """Frequency of the strongest spectral peak along the last axis (Hz).

    Uses the power of :func:`power_spectrum` over bins with ``min_hz ≤ f ≤ max_hz`` (``max_hz``
    defaults to Nyquist) and refines the peak bin by parabolic interpolation of the log power,
    giving sub-bin accuracy. Returns an array of shape ``x.shape[:-1]`` (0-d for a 1-D ``x``);
    entries whose in-range spectrum is all zero are 0.
    """
    freqs, p = power_spectrum(x, rate_hz)
    lo, hi = spectral_bin_range(freqs, min_hz, max_hz)
    return peak_from_power(p, lo, hi, float(freqs[1] - freqs[0]))[0]


def spectral_bin_range(freqs_hz: Array, min_hz: float, max_hz: float | None) -> tuple[int, int]:
    """First and last bin index with ``min_hz ≤ f ≤ max_hz`` (``max_hz`` None: Nyquist)."""
    top = float(freqs_hz[-1]) if max_hz is None else max_hz
    idx = np.flatnonzero((freqs_hz >= min_hz) & (freqs_hz <= top))
    if idx.size == 0:
        raise ValueError(
            f"no DFT bin in [min_hz, max_hz] = [{min_hz!r}, {top!r}] Hz "
            f"(bins span {freqs_hz[0]:g}–{freqs_hz[-1]:g} Hz)"
        )
    return int(idx[0]), int(idx[-1])


def peak_from_power(p: Array, lo_bin: int, hi_bin: int, df_hz: float) -> tuple[Array, Array]:
    """``(dominant frequency (Hz), tonality)`` from power spectra ``(..., n_bins)``, searching bins
    ``lo_bin..hi_bin`` (bin ``k`` is at ``k·df_hz``).

    The peak bin is refined by a parabola through the log power at bins ``k−1, k, k+1`` (Gaussian
    interpolation: error well under 0.1 bin for a Hann-windowed tone); no refinement at the ends
    of the range. Tonality is the fraction of the in-range power within ±1 bin of the peak (≈ 1
    for a pure tone, ≈ 3/n_bins for white noise). Both are 0 where the in-range power is all 0.
    """
    from tdhl.features import _kernels

    lead = p.shape[:-1]
    rows = np.ascontiguousarray(np.asarray(p, dtype=np.float64).reshape(-1, p.shape[-1]))
    f_dom = np.zeros(rows.shape[0])
    tonal = np.zeros(rows.shape[0])
    _kernels.peaks_of_rows(rows, lo_bin, hi_bin, df_hz, f_dom, tonal)
    return f_dom.reshape(lead), tonal.reshape(lead)


def rfft_plan(n: int) -> tuple[NDArray[np.int64], NDArray[np.complex128], NDArray[np.complex128]]:
    """Radices and twiddles of the compiled real FFT of ``n`` samples
    (:func:`tdhl.features._kernels.rfft_row`): ``(factors, tw, tw_half)``.

    Even ``n`` runs one complex FFT of length ``L = n/2``, odd ``n`` one of length ``L = n``;
    ``factors`` are radices with product ``L`` (4s, then 2, 3, 5, other primes),
    ``tw[t] = exp(−2πi t/L)`` and ``tw_half[k] = exp(−2πi k/n)`` for ``k = 0…n//2``.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    size = n // 2 if n % 2 == 0 else n
    factors: list[int] = []
    rest, d = size, 2
    while rest % 4 == 0:
        factors.append(4)
        rest //= 4
    while rest > 1:
        while rest % d == 0:
            factors.append(d)
            rest //= d
        d += 1
    tw = np.exp(-2j * np.pi * np.arange(size) / size)
    tw_half = np.exp(-2j * np.pi * np.arange(n // 2 + 1) / n)
    return np.array(factors, dtype=np.int64), tw, tw_half


def compiled_rfft(x: Array) -> NDArray[np.complex128]:
    """:func:`numpy.fft.rfft` along the last axis by the compiled FFT of the feature extractor
    (the same values to rounding; used to test it)."""
    from tdhl.features import _kernels

    a = np.ascontiguousarray(np.asarray(x, dtype=np.float64))
    if a.ndim == 0 or a.shape[-1] == 0:
        raise ValueError(f"x needs at least one sample along the last axis, got shape {a.shape}")
    n = a.shape[-1]
    factors, tw, tw_half = rfft_plan(n)
    rows = a.reshape(-1, n)
    out = np.empty((rows.shape[0], n // 2 + 1), dtype=np.complex128)
    ones = np.ones(n)
    za = np.empty(tw.size, dtype=np.complex128)
    zb = np.empty_like(za)
    for r in range(rows.shape[0]):
        _kernels.rfft_row(rows[r], ones, 0.0, factors, tw, tw_half, za, zb, out[r])
    return out.reshape(*a.shape[:-1], n // 2 + 1)
