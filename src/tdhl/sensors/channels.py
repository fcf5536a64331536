"""The 1 kHz channels — thin film, vibration and the slip estimate — run block-wise.

The suite buffers the per-physics-step contact state (normal force and slip speed per pad) and
hands each block (one pressure period, 10 steps at the defaults) to :class:`FastChannels`, which
runs the models of film.py, texture.py and slip.py in one compiled loop
(:func:`tdhl.sensors._kernels.fast_channels`). Outputs are the same as stepping each model every
physics step; batching only removes per-step Python overhead.
"""

from __future__ import annotations

import math

import numpy as np

from tdhl.arrays import Array
from tdhl.sensors import _kernels as kn
from tdhl.sensors.film import FilmConfig
from tdhl.sensors.slip import SlipConfig
from tdhl.sensors.texture import TextureConfig


class FastChannels:
    """State and parameters of the film, vibration and slip channels of ``n_pads`` pads."""

    def __init__(
        self,
        film: FilmConfig,
        texture: TextureConfig,
        slip: SlipConfig,
        n_pads: int,
        dt_s: float,
        snr_db: float | None,
    ) -> None:
        self.film_config = film
        self.texture_config = texture
        self.slip_config = slip
        self.n_pads = n_pads
        self.dt_s = dt_s
        self.noise_on = snr_db is not None
        prm = np.zeros(kn.N_PARAMS)
        prm[kn.P_DT] = dt_s
        prm[kn.P_FILM_ALPHA] = dt_s / (film.response_time_s + dt_s)
        prm[kn.P_HYST] = film.hysteresis
        prm[kn.P_DRIFT] = film.drift_per_c
        prm[kn.P_CAL_T] = film.calibration_temperature_c
        # The on-board correction knows hysteresis and drift only up to a calibration error.
        prm[kn.P_H_MODEL] = film.hysteresis * (1 - film.correction_error)
        prm[kn.P_DRIFT_MODEL] = film.drift_per_c * (1 - film.correction_error)
        prm[kn.P_FILM_RES] = film.resolution_n
        prm[kn.P_FILM_FLOOR] = film.noise_floor_n
        prm[kn.P_FILM_TAU] = film.noise_tau_s
        prm[kn.P_TONE] = texture.tone_gain
        prm[kn.P_ROUGH_REF] = texture.roughness_ref_um
        prm[kn.P_STICK] = texture.stick_slip_gain
        prm[kn.P_V0] = texture.speed_ref_m_s
        prm[kn.P_VMIN] = texture.min_slip_speed_m_s
        rc = 1.0 / (2 * math.pi * texture.highpass_hz)
        prm[kn.P_HP_A] = rc / (rc + dt_s)
        prm[kn.P_COUPLING] = texture.normal_coupling
        prm[kn.P_JITTER] = texture.frequency_jitter
        prm[kn.P_VIB_RES] = texture.resolution_n
        prm[kn.P_VIB_FLOOR] = texture.noise_floor_n
        prm[kn.P_VIB_TAU] = texture.noise_tau_s
        rc_s = 1.0 / (2 * math.pi * slip.highpass_hz)
        prm[kn.P_SLIP_A] = rc_s / (rc_s + dt_s)
        prm[kn.P_SLIP_GAIN] = slip.stick_slip_gain
        prm[kn.P_NOISE_RATIO] = 0.0 if snr_db is None else 10.0 ** (-snr_db / 10.0)
        prm[kn.P_GATE_ALPHA] = dt_s / (slip.load_follow_s + dt_s)
        prm[kn.P_GATE_FAST_ALPHA] = dt_s / (slip.load_follow_fast_s + dt_s)
        prm[kn.P_FLOOR_UP] = dt_s / (slip.floor_rise_s + dt_s)
        prm[kn.P_FLOOR_DOWN] = dt_s / (slip.floor_fall_s + dt_s)
        prm[kn.P_FLOOR_K] = slip.floor_factor
        prm[kn.P_GATE_REL] = slip.load_transient_rel
        prm[kn.P_GATE_ABS] = slip.load_transient_n
        self._prm = prm
        self._window = max(1, round(slip.window_s / dt_s))
        self._normals: dict[int, tuple[Array, Array]] = {}  # per block length, reused
        self.reset()

    def reset(self) -> None:
        self._state = np.zeros((self.n_pads, kn.N_STATE))
        self._state[:, kn.S_DIR] = 1.0
        self._ring = np.zeros((self.n_pads, self._window))
        self._ring_pos = np.zeros(self.n_pads, dtype=np.int64)
        self.delta_n = 0.0
        self.last_raw_film = np.zeros((self.n_pads, 0))

    def process(
        self,
        force_n: Array,
        slip_speed_m_s: Array,
        friction: Array,
        roughness_um: Array,
        period_mm: Array,
        film_temperature_c: Array,
        measured_temperature_c: Array,
        rng: np.random.Generator,
        noise_rng: np.random.Generator,
    ) -> tuple[Array, Array, Array]:
        """Film (N), vibration (N), each ``(P, K)``, and δ (N) ``(K,)`` for a block of steps.

        ``force_n`` and ``slip_speed_m_s`` are ``(P, K)``; the material columns and the
        temperatures (the film's own and the pad thermometer's reading) are ``(P,)``.
        """
        n_steps = force_n.shape[1]
        shape = (2, self.n_pads, n_steps)
        # Random numbers come from numpy: handing a Generator to numba costs ~20 µs a call.
        synth = rng.standard_normal(shape)
        noise = noise_rng.standard_normal(shape) if self.noise_on else synth[:, :, :0]
        film = np.empty((self.n_pads, n_steps))
        raw = np.empty_like(film)
        vib = np.empty_like(film)
        delta = np.empty(n_steps)
        kn.fast_channels(
            np.ascontiguousarray(force_n, dtype=np.float64),
            np.ascontiguousarray(slip_speed_m_s, dtype=np.float64),
            friction,
            roughness_um,
            period_mm,
            film_temperature_c,
            measured_temperature_c,
            self._state,
            self._ring,
            self._ring_pos,
            self._prm,
            self.noise_on,
            synth,
            noise,
            film,
            raw,
            vib,
            delta,
        )
        if n_steps:
            self.delta_n = float(delta[-1])
        self.last_raw_film = raw
        return film, vib, delta

    def process_steps(
        self,
        steps: Array,
        friction: Array,
        roughness_um: Array,
        period_mm: Array,
        film_temperature_c: Array,
        measured_temperature_c: Array,
        rng: np.random.Generator,
        noise_rng: np.random.Generator,
    ) -> Array:
        """:meth:`process` on a block laid out as the suite buffers it, in one compiled call.

        ``steps`` is ``(K, 3P+1)``: per physics step the pads' loads (N), slip speeds (m/s) and
        contact forces (N), then the time (s). Returns ``(5P+2, K)``: film (N), raw film (N),
        vibration (N), contact force, slip speed (``P`` rows each), δ (N), time (s). The same
        values and random draws as :meth:`process`.
        """
        n_steps = steps.shape[0]
        p = self.n_pads
        normals = self._normals.get(n_steps)
        if normals is None:
            shape = (2, p, n_steps)
            normals = self._normals[n_steps] = (np.empty(shape), np.empty(shape))
        synth, noise = normals
        # Random numbers come from numpy: handing a Generator to numba costs ~20 µs a call.
        rng.standard_normal(out=synth)
        if self.noise_on:
            noise_rng.standard_normal(out=noise)
        out = np.empty((5 * p + 2, n_steps))
        kn.fast_block(
            steps,
            friction,
            roughness_um,
            period_mm,
            film_temperature_c,
            measured_temperature_c,
            self._state,
            self._ring,
            self._ring_pos,
            self._prm,
            self.noise_on,
            synth,
            noise,
            out,
        )
        if n_steps:
            self.delta_n = float(out[5 * p, -1])
        self.last_raw_film = out[p : 2 * p]
        return out

    @property
    def slipping(self) -> bool:
        """δ above the eq. 7 threshold τ."""
        return self.delta_n > self.slip_config.threshold_n
