"""Per-modality tactile features ``F_p``, ``F_t``, ``F_T`` (paper §3.2.1, §3.4.1).

:class:`TactileFeatureExtractor` turns the stream of :class:`~tdhl.sensors.frame.TactileFrame`
objects (one per 100 Hz control tick) into three fixed-length float32 vectors per tick:

* ``pressure`` (``F_p``): contact geometry of the latest pressure-array sample, ``F_time`` of the
  low-passed total normal force (100 Hz) and of the low-passed thin-film force (1 kHz) over the
  window, and ``F_freq`` (DFT band energies) of the film: everything the pressure-sensing
  hardware (array and film) measures.
* ``texture`` (``F_t``): ``F_time`` and ``F_freq`` of the low-passed vibration (1 kHz) over the
  window, its dominant frequency (≈ ``v/λ`` while sliding over a texture of period ``λ``), how
  tonal the spectrum is, the RMS of the latest tick, and statistics of the slip degree δ (which
  the suite estimates from the vibration channel, so it belongs to this modality: a
  pressure-only agent must not see it).
* ``temperature`` (``F_T``): low-passed contact temperature per pad: latest, window mean, drop below
  the pad baseline, signed rate of change, and ``F_time`` of the drop.

Layout per modality (``P`` pads, ``B`` = ``len(config.bands_hz)``; per-pad blocks are repeated for
pad 0, 1, …; :meth:`TactileFeatureExtractor.feature_names` gives every entry's name):

==============  ===========================================================  ================
modality        entries                                                      length
==============  ===========================================================  ================
pressure        per pad: ``force_n, area_cm2, cx_mm, cy_mm, orient_c,          ``P·(20+B)``
                orient_s, moment_major_mm2, moment_minor_mm2, peak_n,
                mean_mpa``; ``force.{peak,mean,std,rms,rate}``;
                ``film.{peak,mean,std,rms,rate}``; ``film.band{lo}_{hi}hz``
texture         per pad: ``vib.{peak,mean,std,rms,rate}``,                     ``P·(9+B) + 7``
                ``vib.band{lo}_{hi}hz``, ``vib.freq_100hz, vib.tonality,
                vib.rms_tick, vib.broadband_per_load`` (non-tonal vibration RMS
                per N of the pad's film force: μ·s(v) up to a gain); then once: ``slip.latest``,
                ``slip.{peak,mean,std,rms,rate}``, ``slip.per_load`` (mean δ over
                the summed mean film force: a friction estimate while sliding)
temperature     per pad: ``temp_c, temp_mean_c, drop_k, slope``,               ``9·P``
                ``drop.{peak,mean,std,rms,rate}``
==============  ===========================================================  ================

With the defaults (2 pads, 5 bands) that is 50 + 35 + 18 = 103 values.

Units and scaling (chosen so every entry is O(0.1–100) and a linear model can use them):

* forces in N (δ in N); contact area in cm²; centroid in mm; principal second moments in mm²;
  mean contact pressure in MPa (N/mm²); temperatures in °C, drops in K;
* the contact orientation is not given as the angle θ of :func:`pressure_features` (which jumps
  by π for patches near the y axis and is arbitrary for round ones) but as the continuous pair
  ``orient_c, orient_s = a·cos 2θ, a·sin 2θ`` with anisotropy ``a = (λ₁−λ₂)/(λ₁+λ₂)`` ∈ [0, 1]
  (λ the principal moments): 0 for a round patch, (1, 0) for a line along x, (−1, 0) along y;
* every ``rate`` (mean ``|Δx|/Δt``) and the temperature ``slope`` are per ``config.rate_unit_s``
  seconds (default 0.1 s: N per 0.1 s, K per 0.1 s), not per second;
* band energies ``E`` (N², see :func:`~tdhl.features.signal.band_energies`) are reported as
  ``ln(1 + E / config.energy_ref_n2)`` (0 for silence, ≈ 9 for 1 N RMS at the default
  ``energy_ref_n2`` = 1e-4 N² = (0.01 N)²);
* ``vib.freq_100hz`` is the dominant vibration frequency divided by 100 Hz; it and
  ``vib.tonality`` (fraction of the vibration power within ±1 DFT bin of the peak, 0–1) are 0
  while the window's vibration RMS is below ``sqrt(energy_ref_n2)``.

Before the window has filled after :meth:`~TactileFeatureExtractor.reset`, the history is padded
as if the sensors had been steady: level channels (force, film, temperature, slip) with the first
filtered sample, vibration with zeros. Inputs must be finite.

This module depends on numpy, scipy and numba (the compiled tick of
:mod:`tdhl.features._kernels`) only: no pybullet, no simulator.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array
from tdhl.features.signal import (
    TIME_FEATURE_NAMES,
    StreamingLowpass,
    _one_sided_gain,
    _power,
    band_matrix,
    hann,
    rfft_freqs,
    rfft_plan,
    spectral_bin_range,
    time_features,
)
from tdhl.sensors.frame import TactileFrame
from tdhl.sensors.grid import GRIPPER_PADS, TAXEL_AREA_M2, TAXELS_PER_SIDE, taxel_coords_1d

Vec32 = NDArray[np.float32]

MODALITIES: tuple[str, ...] = ("pressure", "texture", "temperature")
"""Modality names in the order of the paper's ``F = [F_p, F_t, F_T]``."""


def normalize_modalities(value: object, name: str = "modalities") -> tuple[str, ...]:
    """``value`` as a tuple of distinct names from :data:`MODALITIES`.

    Takes a tuple or list of names, or one string: a name (``"pressure"`` → ``("pressure",)``)
    or comma-separated names (``"pressure,texture"``). Raises :class:`ValueError` naming
    ``name``, the value and the known names.
    """
    if isinstance(value, str):
        names: tuple[object, ...] = tuple(part.strip() for part in value.split(","))
    elif isinstance(value, (tuple, list)):
        names = tuple(value)
    else:
        raise ValueError(
            f"{name}={value!r} is not a modality name or a list of them; "
            f"known: {', '.join(MODALITIES)}"
        )
    unknown = [m for m in names if m not in MODALITIES]
    if not names or unknown or len(set(names)) != len(names):
        why = (
            f"unknown {', '.join(map(repr, unknown))}"
            if unknown
            else "names repeat"
            if names
            else "empty"
        )
        raise ValueError(
            f"{name}={value!r}: {why}; give a non-empty set of distinct names from "
            f"{', '.join(MODALITIES)} (one name, a comma-separated string or a list)"
        )
    return tuple(str(m) for m in names)


N_PRESSURE_FEATURES = 9
PRESSURE_FEATURE_NAMES: tuple[str, ...] = (
    "force_n",
    "area_m2",
    "cx_m",
    "cy_m",
    "angle_rad",
    "moment_major_m2",
    "moment_minor_m2",
    "peak_n",
    "mean_pa",
)
"""Columns of :func:`pressure_features` (SI units)."""

_GEOMETRY_NAMES: tuple[str, ...] = (
    "force_n",
    "area_cm2",
    "cx_mm",
    "cy_mm",
    "orient_c",
    "orient_s",
    "moment_major_mm2",
    "moment_minor_mm2",
    "peak_n",
    "mean_mpa",
)
"""Per-pad contact-geometry entries of ``F_p`` (see the module docstring)."""

_COORDS: Array = taxel_coords_1d()


def _contact_stats(pressure: Array, threshold_n: float) -> list[list[float]]:
    """Raw contact statistics (SI) of each taxel map in ``pressure`` (leading axes flattened):
    ``[force, area, cx, cy, Sxx, Syy, Sxy, peak, mean pressure]`` with ``S`` the force-weighted
    central second moments of the taxel centres; all 0 where nothing touches."""
    p = np.asarray(pressure, dtype=np.float64)
    if p.ndim < 2 or p.shape[-2:] != (TAXELS_PER_SIDE, TAXELS_PER_SIDE):
        raise ValueError(
            f"pressure must have shape (..., {TAXELS_PER_SIDE}, {TAXELS_PER_SIDE}), got {p.shape}"
        )
    if not threshold_n >= 0:
        raise ValueError(f"threshold_n must be ≥ 0, got {threshold_n!r}")
    from tdhl.features import _kernels

    flat = np.ascontiguousarray(p.reshape(-1, TAXELS_PER_SIDE * TAXELS_PER_SIDE))
    sums = np.empty((flat.shape[0], 8))
    # One compiled pass: Σw, Σwx, Σwy, Σwx², Σwy², Σwxy, touching taxels, peak (w > threshold).
    _kernels.contact_moments(flat, float(threshold_n), _COORDS, _COORDS, sums)
    rows: list[list[float]] = []
    # The per-map arithmetic is a dozen scalars: plain Python is far cheaper than numpy calls.
    for f, sx, sy, sxx, syy, sxy, n, peak in sums.tolist():
        if not f > 0:
            rows.append([0.0] * 9)
            continue
        cx, cy = sx / f, sy / f
        area = n * TAXEL_AREA_M2
        rows.append(
            [
                f,
                area,
                cx,
                cy,
                max(sxx / f - cx * cx, 0.0),
                max(syy / f - cy * cy, 0.0),
                sxy / f - cx * cy,
                peak,
                f / area,
            ]
        )
    return rows


def _principal(sxx: float, syy: float, sxy: float) -> tuple[float, float, float]:
    """``(λ_major, λ_minor, angle of the major axis from +x in [-π/2, π/2))``."""
    half_diff = 0.5 * (sxx - syy)
    root = math.hypot(half_diff, sxy)
    mid = 0.5 * (sxx + syy)
    if root <= 1e-9 * mid:  # isotropic (to rounding): no defined axis
        return mid + root, max(mid - root, 0.0), 0.0
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    if angle >= math.pi / 2:
        angle -= math.pi
    return mid + root, max(mid - root, 0.0), angle


def pressure_features(pressure: Array, threshold_n: float) -> Array:
    """Contact geometry of pressure-array samples ``(..., n, n)``, ``n`` =
    :data:`~tdhl.sensors.grid.TAXELS_PER_SIDE` (N per taxel).

    Only taxels reading more than ``threshold_n`` count as touching; their readings are the
    weights ``w``. Returns ``(..., 9)`` in SI units, columns :data:`PRESSURE_FEATURE_NAMES`:

    0. total force ``Σw`` (N);
    1. contact area: touching taxels × taxel area (m²);
    2–3. force-weighted centroid ``x``, ``y`` (m, pad frame: column ``j`` ↔ x, row ``i`` ↔ y,
         coordinates of :func:`~tdhl.sensors.grid.taxel_coords_1d`);
    4. principal-axis angle of the major axis from +x (rad, in ``[-π/2, π/2)``; 0 when the
       patch is isotropic);
    5–6. the major and minor principal second moments about the centroid (m²): eigenvalues of
         the ``w``-weighted covariance of the taxel centres, major ≥ minor;
    7. peak taxel force (N);
    8. mean contact pressure: force / area (Pa).

    Every column is 0 where no taxel exceeds the threshold.
    """
    rows = []
    for f, area, cx, cy, sxx, syy, sxy, peak, mean_pa in _contact_stats(pressure, threshold_n):
        major, minor, angle = _principal(sxx, syy, sxy)
        rows.append([f, area, cx, cy, angle, major, minor, peak, mean_pa])
    lead = np.shape(pressure)[:-2]
    return np.array(rows, dtype=np.float64).reshape(*lead, N_PRESSURE_FEATURES)


def _scaled_geometry(stats: list[list[float]]) -> list[list[float]]:
    """The extractor's 10 contact-geometry entries per map (units of the module docstring)."""
    out = []
    for f, area, cx, cy, sxx, syy, sxy, peak, mean_pa in stats:
        major, minor, _ = _principal(sxx, syy, sxy)
        trace = sxx + syy
        oc, os_ = ((sxx - syy) / trace, 2.0 * sxy / trace) if trace > 0 else (0.0, 0.0)
        out.append(
            [
                f,
                area * 1e4,
                cx * 1e3,
                cy * 1e3,
                oc,
                os_,
                major * 1e6,
                minor * 1e6,
                peak,
                mean_pa * 1e-6,
            ]
        )
    return out


def _default_bands() -> tuple[tuple[float, float], ...]:
    return ((0.0, 20.0), (20.0, 50.0), (50.0, 100.0), (100.0, 200.0), (200.0, 500.0))


@dataclass(frozen=True)
class FeatureConfig:
    """Settings of :class:`TactileFeatureExtractor` (all validated on construction)."""

    window_ticks: int = 20
    """rolling-window length in control ticks (20 = 0.2 s at 100 Hz); ≥ 2"""
    tick_rate_hz: float = 100.0
    """control-tick rate = sample rate of the pressure array, temperature and slip δ (Hz)"""
    samples_per_tick: int = 10
    """film/vibration samples per tick ``K`` (their rate is ``tick_rate_hz·K`` = 1 kHz)"""
    filter_order: int = 2
    """order of every Butterworth low-pass"""
    force_cutoff_hz: float = 20.0
    """low-pass cutoff of the total array force, sampled at ``tick_rate_hz`` (Hz)"""
    film_cutoff_hz: float = 200.0
    """low-pass cutoff of the thin-film force, sampled at ``fast_rate_hz`` (Hz)"""
    vibration_cutoff_hz: float = 400.0
    """low-pass cutoff of the vibration channel, sampled at ``fast_rate_hz`` (Hz)"""
    temperature_cutoff_hz: float = 10.0
    """low-pass cutoff of the contact temperature, sampled at ``tick_rate_hz`` (Hz)"""
    slip_cutoff_hz: float = 20.0
    """low-pass cutoff of the slip degree δ, sampled at ``tick_rate_hz`` (Hz)"""
    bands_hz: tuple[tuple[float, float], ...] = field(default_factory=_default_bands)
    """DFT bands ``(lo, hi]`` (Hz) for the film and vibration energies; ``hi ≤ fast_rate_hz/2``"""
    contact_threshold_n: float = 0.005
    """a taxel reading above this force touches (N); a 10 N press on a flat face spreads only
    ~0.01 N on each of the 1,024 taxels, so this sits well below the array's 0.1 N spec"""
    per_load_min_n: float = 0.5
    """floor of the load in ``slip.per_load`` (N), so an untouched pad does not divide by 0"""
    baseline_temperature_c: float = 33.0
    """temperature of the heated pad out of contact (°C)"""
    min_frequency_hz: float = 10.0
    """lowest frequency considered for the dominant vibration frequency (Hz)"""
    energy_ref_n2: float = 1e-4
    """band energies are reported as ln(1 + E/energy_ref_n2); also the vibration power floor (N²)"""
    rate_unit_s: float = 0.1
    """rates of change are reported per this many seconds (s)"""
    modalities: tuple[str, ...] = MODALITIES
    """enabled modalities, a non-empty subset of ("pressure", "texture", "temperature")"""

    @property
    def fast_rate_hz(self) -> float:
        """Sample rate of the film and vibration channels (Hz)."""
        return self.tick_rate_hz * self.samples_per_tick

    def __post_init__(self) -> None:
        # Accept lists (e.g. from YAML) for the tuple fields; the dataclass stays hashable.
        if isinstance(self.bands_hz, list):
            bands = [tuple(b) if isinstance(b, list) else b for b in self.bands_hz]
            object.__setattr__(self, "bands_hz", tuple(bands))
        # A list (e.g. from YAML) or one name as a string; unknown names are refused here.
        mods = normalize_modalities(self.modalities, "FeatureConfig.modalities")
        object.__setattr__(self, "modalities", mods)

        def bad(name: str, why: str) -> ValueError:
            return ValueError(f"FeatureConfig.{name} {why}, got {getattr(self, name)!r}")

        for name, lo in (("window_ticks", 2), ("samples_per_tick", 1), ("filter_order", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise bad(name, f"must be an integer ≥ {lo}")
        for name in (
            "tick_rate_hz",
            "contact_threshold_n",
            "energy_ref_n2",
            "rate_unit_s",
        ):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise bad(name, "must be a positive finite number")
        if not (
            isinstance(self.baseline_temperature_c, int | float)
            and math.isfinite(self.baseline_temperature_c)
        ):
            raise bad("baseline_temperature_c", "must be a finite number")
        for name, rate in (
            ("force_cutoff_hz", self.tick_rate_hz),
            ("temperature_cutoff_hz", self.tick_rate_hz),
            ("slip_cutoff_hz", self.tick_rate_hz),
            ("film_cutoff_hz", self.fast_rate_hz),
            ("vibration_cutoff_hz", self.fast_rate_hz),
        ):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and 0 < v < rate / 2):
                raise bad(name, f"must satisfy 0 < cutoff < Nyquist = {rate / 2:g} Hz")
        nyq = self.fast_rate_hz / 2
        n_fast = self.window_ticks * self.samples_per_tick
        freqs = rfft_freqs(n_fast, self.fast_rate_hz)
        if not isinstance(self.bands_hz, tuple) or len(self.bands_hz) == 0:
            raise bad("bands_hz", "must be a non-empty tuple of (lo, hi) pairs")
        for j, band in enumerate(self.bands_hz):
            ok = isinstance(band, tuple) and len(band) == 2
            ok = ok and all(isinstance(b, int | float) and math.isfinite(b) for b in band)
            if not ok or not (0 <= band[0] < band[1] <= nyq):
                raise ValueError(
                    f"FeatureConfig.bands_hz[{j}] must be a pair (lo, hi) with "
                    f"0 ≤ lo < hi ≤ {nyq:g} Hz (Nyquist), got {band!r}"
                )
            if not band_matrix(freqs, [band]).any():
                raise ValueError(
                    f"FeatureConfig.bands_hz[{j}] = {band!r} holds no DFT bin at the window's "
                    f"{freqs[1]:g} Hz resolution (widen it or lengthen window_ticks)"
                )
        if not (
            isinstance(self.min_frequency_hz, int | float) and 0 <= self.min_frequency_hz < nyq
        ):
            raise bad("min_frequency_hz", f"must satisfy 0 ≤ min_frequency_hz < {nyq:g} Hz")


@dataclass(frozen=True)
class ModalFeatures:
    """One tick's feature vectors (float32, 1-D, fixed length; layout in the module docstring).

    A modality that is not enabled is a zero-length vector.
    """

    pressure: Vec32
    """``F_p``: contact geometry, force and film statistics, film band energies."""
    texture: Vec32
    """``F_t``: vibration statistics, band energies, dominant frequency, tonality, tick RMS."""
    temperature: Vec32
    """``F_T``: contact temperature level, drop below baseline, rate of change, statistics."""

    def as_vector(self) -> Vec32:
        """``F = [F_p, F_t, F_T]`` (enabled modalities only, in that order)."""
        return np.concatenate([self.pressure, self.texture, self.temperature])

    @property
    def dims(self) -> dict[str, int]:
        """Length of each modality's vector (0 where disabled)."""
        return {m: int(getattr(self, m).shape[0]) for m in MODALITIES}


_NO_FEATURES: Array = np.zeros(0)
_NO_SPECTRUM: Array = np.zeros((0, 0))


class TactileFeatureExtractor:
    """Streaming extractor of ``F_p``, ``F_t``, ``F_T`` from :class:`TactileFrame` objects.

    Keeps low-pass filter states and rolling windows across calls of :meth:`update` (one per
    control tick); :meth:`reset` at the start of each episode. Each tick is one compiled call
    (:func:`tdhl.features._kernels.extractor_tick`) instead of dozens of small numpy calls;
    :class:`ReferenceFeatureExtractor` is the numpy reference it is tested against.
    """

    def __init__(self, config: FeatureConfig | None = None, n_pads: int = GRIPPER_PADS) -> None:
        if isinstance(n_pads, bool) or not isinstance(n_pads, int) or n_pads < 1:
            raise ValueError(f"n_pads must be an integer ≥ 1, got {n_pads!r}")
        cfg = FeatureConfig() if config is None else config
        self.config = cfg
        self.n_pads = n_pads
        p = n_pads
        w = cfg.window_ticks
        k = cfg.samples_per_tick
        order = cfg.filter_order
        slow, fast = cfg.tick_rate_hz, cfg.fast_rate_hz
        # Two filter banks. Slow rows (tick rate): total force per pad, temperature drop
        # (baseline − T) per pad, slip δ. Fast rows: film per pad, vibration per pad (vibration
        # starts at rest, the level channels in their first sample's steady state).
        self._lp_slow = StreamingLowpass(
            [cfg.force_cutoff_hz] * p + [cfg.temperature_cutoff_hz] * p + [cfg.slip_cutoff_hz],
            slow,
            order,
            (2 * p + 1,),
        )
        self._lp_fast = StreamingLowpass(
            [cfg.film_cutoff_hz] * p + [cfg.vibration_cutoff_hz] * p,
            fast,
            order,
            (2 * p,),
            steady_start=[True] * p + [False] * p,
        )
        n_fast = w * k
        self._hann = hann(n_fast)
        self._gain = _one_sided_gain(n_fast, self._hann)
        self._freqs = rfft_freqs(n_fast, fast)
        self._bands = band_matrix(self._freqs, cfg.bands_hz)
        self._lo_bin, self._hi_bin = spectral_bin_range(self._freqs, cfg.min_frequency_hz, None)
        self._df_hz = float(self._freqs[1] - self._freqs[0])
        t = np.arange(w) / slow
        tc = t - t.mean()
        self._slope_w = tc / float(np.sum(tc * tc))  # least-squares slope weights (1/s)
        self._vib_floor = math.sqrt(cfg.energy_ref_n2)
        self._enabled = frozenset(cfg.modalities)
        # Rolling windows: slow rows [force_p…, drop_p…, slip]; fast rows [film_p…, vib_p…].
        self._slow = np.zeros((2 * p + 1, w))
        self._fast = np.zeros((2 * p, n_fast))
        # Where each enabled modality sits in the tick's vector (disabled: empty).
        dims = self.dims(cfg, p)
        self._slices: list[slice] = []
        start = 0
        for m in MODALITIES:
            self._slices.append(slice(start, start + dims[m]))
            start += dims[m]
        self._out = np.zeros(start)
        self._setup_kernel(dims)
        self._n_updates = 0

    def _setup_kernel(self, dims: dict[str, int]) -> None:
        """Pack constants, states and work space of :func:`_kernels.extractor_tick` into its
        three buffers (one kernel argument each instead of dozens)."""
        from tdhl.features import _kernels as kn

        cfg = self.config
        p = self.n_pads
        k = cfg.samples_per_tick
        w = cfg.window_ticks
        n = w * k
        n_bins = n // 2 + 1
        rs, rf = 2 * p + 1, 2 * p
        m = 2 * self._lp_slow.n_sections
        n_b = len(cfg.bands_hz)
        segments = {
            kn.I_O_SCALARS: kn.N_SCALARS,
            kn.I_O_COORDS: _COORDS.size,
            kn.I_O_HANN: n,
            kn.I_O_GAIN: n_bins,
            kn.I_O_SLOPE: w,
            kn.I_O_ZI_SLOW: rs * m,
            kn.I_O_ZI_FAST: rf * m,
            kn.I_O_MAT_SLOW: rs * (1 + m) ** 2,
            kn.I_O_MAT_FAST: rf * (k + m) ** 2,
            kn.I_O_Z_SLOW: rs * m,
            kn.I_O_Z_FAST: rf * m,
            kn.I_O_SB: rs * w,
            kn.I_O_FB: rf * n,
            kn.I_O_SUMS: p * 8,
            kn.I_O_TF_SLOW: rs * 5,
            kn.I_O_TF_FAST: rf * 5,
            kn.I_O_POWER: rf * n_bins,
            kn.I_O_BANDS: rf * n_b,
            kn.I_O_Y_SLOW: rs,
            kn.I_O_Y_FAST: rf * k,
        }
        factors, tw, tw_half = rfft_plan(n)
        iprm = np.zeros(kn.I_BANDS + 2 * n_b + factors.size, dtype=np.int64)
        offset = 0
        for index, size in segments.items():
            iprm[index] = offset
            offset += size
        buf = np.zeros(offset)

        def seg(index: int) -> Array:
            start = int(iprm[index])
            out: Array = buf[start : start + segments[index]]
            return out

        scalars = seg(kn.I_O_SCALARS)
        scalars[kn.F_THRESHOLD] = cfg.contact_threshold_n
        scalars[kn.F_BASELINE] = cfg.baseline_temperature_c
        scalars[kn.F_DT_SLOW] = 1.0 / cfg.tick_rate_hz
        scalars[kn.F_DT_FAST] = 1.0 / cfg.fast_rate_hz
        scalars[kn.F_RATE_UNIT] = cfg.rate_unit_s
        scalars[kn.F_INV_REF] = 1.0 / cfg.energy_ref_n2
        scalars[kn.F_VIB_FLOOR] = self._vib_floor
        scalars[kn.F_PER_LOAD_MIN] = cfg.per_load_min_n
        scalars[kn.F_DF_HZ] = self._df_hz
        scalars[kn.F_TAXEL_AREA] = TAXEL_AREA_M2
        seg(kn.I_O_COORDS)[:] = _COORDS
        seg(kn.I_O_HANN)[:] = self._hann
        seg(kn.I_O_GAIN)[:] = self._gain
        seg(kn.I_O_SLOPE)[:] = self._slope_w
        seg(kn.I_O_ZI_SLOW)[:] = np.broadcast_to(self._lp_slow._zi_steady, (rs, m // 2, 2)).ravel()
        seg(kn.I_O_ZI_FAST)[:] = np.broadcast_to(self._lp_fast._zi_steady, (rf, m // 2, 2)).ravel()
        seg(kn.I_O_MAT_SLOW)[:] = self._lp_slow._block_matrix(1).ravel()
        seg(kn.I_O_MAT_FAST)[:] = self._lp_fast._block_matrix(k).ravel()
        iprm[kn.I_P], iprm[kn.I_K], iprm[kn.I_W], iprm[kn.I_N] = p, k, w, n
        iprm[kn.I_M], iprm[kn.I_NB] = m, n_b
        iprm[kn.I_LO], iprm[kn.I_HI] = self._lo_bin, self._hi_bin
        for index, (mod, sl) in zip(
            (kn.I_OUT_P, kn.I_OUT_T, kn.I_OUT_TT),
            zip(MODALITIES, self._slices, strict=True),
            strict=True,
        ):
            iprm[index] = sl.start if dims[mod] else -1
        for b in range(n_b):
            bins = np.flatnonzero(self._bands[:, b])  # one contiguous run of bins per band
            iprm[kn.I_BANDS + 2 * b], iprm[kn.I_BANDS + 2 * b + 1] = bins[0], bins[-1]
        iprm[kn.I_N_FACTORS] = factors.size
        iprm[kn.I_FACTORS] = kn.I_BANDS + 2 * n_b
        iprm[kn.I_BANDS + 2 * n_b :] = factors
        size = tw.size
        cbuf = np.zeros(3 * size + 2 * n_bins, dtype=np.complex128)
        cbuf[:size] = tw
        cbuf[size : size + n_bins] = tw_half
        self._buf, self._cbuf, self._iprm = buf, cbuf, iprm
        # Filter states and windows, then the work space: all of it is zero in a new extractor,
        # and reset() makes it so again.
        self._state = buf[iprm[kn.I_O_Z_SLOW] :]
        self._tick = kn.extractor_tick

    @staticmethod
    def feature_names(
        config: FeatureConfig | None = None, n_pads: int = GRIPPER_PADS
    ) -> dict[str, list[str]]:
        """Name of every entry of each modality's vector (empty list where disabled)."""
        cfg = FeatureConfig() if config is None else config
        tf = TIME_FEATURE_NAMES
        bands = [
            f"band{int(lo)}_{int(hi)}hz"
            if lo == int(lo) and hi == int(hi)
            else f"band{lo:g}_{hi:g}hz"
            for lo, hi in cfg.bands_hz
        ]
        names: dict[str, list[str]] = {m: [] for m in MODALITIES}
        for i in range(n_pads):
            pre = f"pad{i}."
            names["pressure"] += [pre + n for n in _GEOMETRY_NAMES]
            names["pressure"] += [f"{pre}force.{n}" for n in tf]
            names["pressure"] += [f"{pre}film.{n}" for n in tf]
            names["pressure"] += [f"{pre}film.{b}" for b in bands]
            names["texture"] += [f"{pre}vib.{n}" for n in tf]
            names["texture"] += [f"{pre}vib.{b}" for b in bands]
            names["texture"] += [
                f"{pre}vib.freq_100hz",
                f"{pre}vib.tonality",
                f"{pre}vib.rms_tick",
                f"{pre}vib.broadband_per_load",
            ]
            names["temperature"] += [
                f"{pre}{n}" for n in ("temp_c", "temp_mean_c", "drop_k", "slope")
            ]
            names["temperature"] += [f"{pre}drop.{n}" for n in tf]
        names["texture"] += ["slip.latest"] + [f"slip.{n}" for n in tf] + ["slip.per_load"]
        for m in MODALITIES:
            if m not in cfg.modalities:
                names[m] = []
        return names

    @staticmethod
    def dims(config: FeatureConfig | None = None, n_pads: int = GRIPPER_PADS) -> dict[str, int]:
        """Vector length per modality (0 where disabled), without needing any data."""
        return {m: len(v) for m, v in TactileFeatureExtractor.feature_names(config, n_pads).items()}

    @property
    def n_updates(self) -> int:
        """Frames consumed since the last :meth:`reset`."""
        return self._n_updates

    def reset(self) -> None:
        """Clear filter states and windows (call at each episode start)."""
        self._lp_slow.reset()
        self._lp_fast.reset()
        self._slow.fill(0.0)
        self._fast.fill(0.0)
        self._state.fill(0.0)
        self._out.fill(0.0)
        self._n_updates = 0

    def update_vector(self, frame: TactileFrame) -> Vec32:
        """Consume one control tick's frame; that tick's ``F = [F_p, F_t, F_T]`` as one new
        float32 vector (what :meth:`ModalFeatures.as_vector` of :meth:`update` gives, without
        splitting and joining it again)."""
        p = self.n_pads
        k = self.config.samples_per_tick
        pressure, film, vib, temp = frame.pressure, frame.film, frame.vibration, frame.temperature
        if pressure.shape != (p, TAXELS_PER_SIDE, TAXELS_PER_SIDE):
            raise ValueError(
                f"frame.pressure must be ({p}, {TAXELS_PER_SIDE}, {TAXELS_PER_SIDE}), "
                f"got {pressure.shape}"
            )
        if film.shape != (p, k) or vib.shape != (p, k):
            raise ValueError(
                f"frame.film and frame.vibration must be ({p}, {k}) (n_pads, samples_per_tick), "
                f"got {film.shape} and {vib.shape}"
            )
        if temp.shape != (p,):
            raise ValueError(f"frame.temperature must be ({p},), got {temp.shape}")
        v: Vec32 = self._compute(frame).astype(np.float32)
        return v

    def update(self, frame: TactileFrame) -> ModalFeatures:
        """Consume one control tick's frame and return that tick's features."""
        v = self.update_vector(frame)
        s_p, s_t, s_tt = self._slices
        return ModalFeatures(pressure=v[s_p], texture=v[s_t], temperature=v[s_tt])

    def _compute(self, frame: TactileFrame) -> Array:
        """The tick's features ``[F_p, F_t, F_T]`` (enabled ones, float64; a buffer reused by
        the next call), advancing the filter states and windows."""
        f64 = np.float64
        self._tick(
            np.ascontiguousarray(frame.pressure, dtype=f64),
            np.ascontiguousarray(frame.film, dtype=f64),
            np.ascontiguousarray(frame.vibration, dtype=f64),
            np.ascontiguousarray(frame.temperature, dtype=f64),
            float(frame.slip),
            self._n_updates == 0,
            self._buf,
            self._cbuf,
            self._iprm,
            self._out,
        )
        self._n_updates += 1
        return self._out


class ReferenceFeatureExtractor(TactileFeatureExtractor):
    """The numpy reference of :class:`TactileFeatureExtractor`: the same features, computed with
    numpy calls step by step (``StreamingLowpass``, :func:`time_features`, ``numpy.fft.rfft``,
    …), far slower. The tests check that both agree (to rounding: float64 within 1e-9)."""

    def _compute(self, frame: TactileFrame) -> Array:
        cfg = self.config
        p = self.n_pads
        k = cfg.samples_per_tick
        stats = _contact_stats(frame.pressure, cfg.contact_threshold_n)  # P rows, SI
        slip_raw = float(frame.slip)
        slow_in = np.empty((2 * p + 1, 1))
        slow_in[:p, 0] = [row[0] for row in stats]
        slow_in[p : 2 * p, 0] = cfg.baseline_temperature_c - frame.temperature
        slow_in[2 * p, 0] = slip_raw
        slow_col = self._lp_slow(slow_in)  # (2P+1, 1): force, drop, δ (low-passed)
        fast = self._lp_fast(np.concatenate((frame.film, frame.vibration)))  # (2P, K)
        vib = fast[p:]
        temp = cfg.baseline_temperature_c - slow_col[p : 2 * p, 0]

        sb, fb = self._slow, self._fast
        if self._n_updates == 0:
            sb[:] = slow_col
            fb[:p] = fast[:p, :1]
            fb[p:] = 0.0
        else:
            sb[:, :-1] = sb[:, 1:]
            fb[:, :-k] = fb[:, k:]
        sb[:, -1:] = slow_col
        fb[:, -k:] = fast
        self._n_updates += 1

        tf_slow = time_features(sb, 1.0 / cfg.tick_rate_hz)
        tf_fast = time_features(fb, 1.0 / cfg.fast_rate_hz)
        tf_slow[:, 4] *= cfg.rate_unit_s
        tf_fast[:, 4] *= cfg.rate_unit_s

        enabled = self._enabled
        n_b = len(cfg.bands_hz)
        power = bands = _NO_SPECTRUM
        if "pressure" in enabled or "texture" in enabled:
            power = _power(fb, self._hann, self._gain)  # (2P, n_bins), N²
            bands = np.log1p((power @ self._bands) * (1.0 / cfg.energy_ref_n2))

        f_p = f_t = f_tt = _NO_FEATURES
        if "pressure" in enabled:
            per = 20 + n_b
            f_p = np.empty(p * per)
            blk = f_p.reshape(p, per)
            blk[:, :10] = _scaled_geometry(stats)
            blk[:, 10:15] = tf_slow[:p]
            blk[:, 15:20] = tf_fast[:p]
            blk[:, 20:] = bands[:p]
        if "texture" in enabled:
            from tdhl.features import _kernels

            f_t = np.empty(p * (9 + n_b) + 7)
            # One compiled pass: time/band features, dominant frequency and tonality, tick RMS,
            # broadband vibration per newton of load (μ·s(v) up to a gain), δ statistics, and δ
            # per newton of load (δ ≈ μ F s(v) while sliding).
            _kernels.assemble_texture(
                tf_fast,
                tf_slow,
                np.ascontiguousarray(bands),
                power,
                np.ascontiguousarray(vib),
                p,
                self._lo_bin,
                self._hi_bin,
                self._df_hz,
                self._vib_floor,
                cfg.per_load_min_n,
                slip_raw,
                f_t,
            )
        if "temperature" in enabled:
            drop = sb[p : 2 * p]
            f_tt = np.empty(9 * p)
            blk = f_tt.reshape(p, 9)
            blk[:, 0] = temp
            blk[:, 1] = cfg.baseline_temperature_c - tf_slow[p : 2 * p, 1]
            blk[:, 2] = drop[:, -1]
            blk[:, 3] = (drop @ self._slope_w) * -cfg.rate_unit_s
            blk[:, 4:] = tf_slow[p : 2 * p]
        return np.concatenate((f_p, f_t, f_tt))


def modality_slices(dims: dict[str, int]) -> dict[str, slice]:
    """Where each modality sits in :meth:`ModalFeatures.as_vector` given its ``dims``."""
    out: dict[str, slice] = {}
    start = 0
    for m in MODALITIES:
        n = int(dims.get(m, 0))
        out[m] = slice(start, start + n)
        start += n
    return out


@functools.lru_cache(maxsize=8)
def _feature_names(config: FeatureConfig | None) -> dict[str, list[str]]:
    return TactileFeatureExtractor.feature_names(config)


def feature_index(
    slices: Mapping[str, slice], name: str, config: FeatureConfig | None = None
) -> int | None:
    """Where the feature ``name`` sits in a vector laid out by ``slices`` (modality → slice, as
    an env's ``feature_slices``); None if its modality is not in the vector."""
    names = _feature_names(config)
    for modality, sl in slices.items():
        listed = names.get(modality, [])
        if name in listed:
            return int(sl.start) + listed.index(name)
    return None
