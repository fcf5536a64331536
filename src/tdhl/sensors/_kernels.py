# mypy: disable-error-code="no-any-return"
"""Compiled (numba) inner loops of the tactile suite.

These run every physics step or every pressure frame, where numpy's per-call overhead (~1 µs a
call, dozens of calls per frame) would cost more than the physics itself. Each kernel mirrors a
documented model in its module (pressure.py, film.py, texture.py, slip.py); the modules own the
physics, this file only the loops. ``cache=True`` keeps the compiled code next to this file, so
only the first process on a machine pays the compile (~seconds).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

# Shape kinds, as PyBullet numbers them.
GEOM_SPHERE = 2
GEOM_BOX = 3
GEOM_CYLINDER = 4
GEOM_MESH = 5
GEOM_PLANE = 6
GEOM_CAPSULE = 7


@njit(cache=True, inline="always")
def _quat_matrix(q: Any) -> Any:
    x, y, z, w = q[0], q[1], q[2], q[3]
    r = np.empty((3, 3))
    r[0, 0] = 1 - 2 * (y * y + z * z)
    r[0, 1] = 2 * (x * y - z * w)
    r[0, 2] = 2 * (x * z + y * w)
    r[1, 0] = 2 * (x * y + z * w)
    r[1, 1] = 1 - 2 * (x * x + z * z)
    r[1, 2] = 2 * (y * z - x * w)
    r[2, 0] = 2 * (x * z - y * w)
    r[2, 1] = 2 * (y * z + x * w)
    r[2, 2] = 1 - 2 * (x * x + y * y)
    return r


@njit(cache=True, inline="always")
def _sdf(
    kind: int, prm: Any, s: int, planes: Any, lo: int, hi: int, x: float, y: float, z: float
) -> float:
    if kind == GEOM_SPHERE:
        return math.sqrt(x * x + y * y + z * z) - prm[s, 0]
    if kind == GEOM_BOX:
        qx = abs(x) - prm[s, 0] / 2
        qy = abs(y) - prm[s, 1] / 2
        qz = abs(z) - prm[s, 2] / 2
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)
    if kind == GEOM_CYLINDER:  # params: height, radius
        dr = math.sqrt(x * x + y * y) - prm[s, 1]
        dz = abs(z) - prm[s, 0] / 2
        odr, odz = max(dr, 0.0), max(dz, 0.0)
        return math.sqrt(odr * odr + odz * odz) + min(max(dr, dz), 0.0)
    if kind == GEOM_CAPSULE:  # params: length of the cylindrical part, radius
        h = prm[s, 0] / 2
        zc = z - min(max(z, -h), h)
        return math.sqrt(x * x + y * y + zc * zc) - prm[s, 1]
    if kind == GEOM_PLANE:
        return z
    # Convex mesh: exact inside, a tight-near-faces lower bound outside.
    d = -1e30
    for f in range(lo, hi):
        v = planes[f, 0] * x + planes[f, 1] * y + planes[f, 2] * z + planes[f, 3]
        if v > d:
            d = v
    return d


@njit(cache=True, fastmath=True)
def pad_field(
    pad_pos: Any,
    pad_quat: Any,
    face_z: float,
    obj_pos: Any,
    obj_quat: Any,
    kinds: Any,
    params: Any,
    shape_rot: Any,
    shape_pos: Any,
    planes: Any,
    plane_lo: Any,
    plane_hi: Any,
    gx: Any,
    gy: Any,
    force_n: float,
    k_area: float,
    tex_depth: float,
    tex_wavenumber: float,
    tex_dir: Any,
    out: Any,
) -> None:
    """Add one touching link's taxel forces (N) to ``out`` (ny × nx); see pressure.py."""
    if force_n <= 0.0:
        return
    rp = _quat_matrix(pad_quat)
    ro = _quat_matrix(obj_quat)
    ny, nx = gy.size, gx.size
    n = nx * ny
    gap = np.empty(n)
    fx = pad_pos[0] + rp[0, 2] * face_z - obj_pos[0]
    fy = pad_pos[1] + rp[1, 2] * face_z - obj_pos[1]
    fz = pad_pos[2] + rp[2, 2] * face_z - obj_pos[2]
    # Taxel (x, y) on the face → link frame: l = Roᵀ (face + Rp[:, 0] x + Rp[:, 1] y − pos).
    ax = np.empty(3)
    ay = np.empty(3)
    a0 = np.empty(3)
    for r in range(3):
        ax[r] = ro[0, r] * rp[0, 0] + ro[1, r] * rp[1, 0] + ro[2, r] * rp[2, 0]
        ay[r] = ro[0, r] * rp[0, 1] + ro[1, r] * rp[1, 1] + ro[2, r] * rp[2, 1]
        a0[r] = ro[0, r] * fx + ro[1, r] * fy + ro[2, r] * fz
    n_shapes = kinds.size
    # Per shape, the affine map taxel (x, y) → shape frame.
    sa = np.empty((n_shapes, 3, 3))
    for s in range(n_shapes):
        for c in range(3):
            sa[s, c, 0] = (
                shape_rot[s, 0, c] * ax[0] + shape_rot[s, 1, c] * ax[1] + shape_rot[s, 2, c] * ax[2]
            )
            sa[s, c, 1] = (
                shape_rot[s, 0, c] * ay[0] + shape_rot[s, 1, c] * ay[1] + shape_rot[s, 2, c] * ay[2]
            )
            sa[s, c, 2] = (
                shape_rot[s, 0, c] * (a0[0] - shape_pos[s, 0])
                + shape_rot[s, 1, c] * (a0[1] - shape_pos[s, 1])
                + shape_rot[s, 2, c] * (a0[2] - shape_pos[s, 2])
            )
    g_min = 1e30
    for i in range(ny):
        y = gy[i]
        for j in range(nx):
            x = gx[j]
            best = 1e30
            for s in range(n_shapes):
                sx = sa[s, 0, 0] * x + sa[s, 0, 1] * y + sa[s, 0, 2]
                sy = sa[s, 1, 0] * x + sa[s, 1, 1] * y + sa[s, 1, 2]
                sz = sa[s, 2, 0] * x + sa[s, 2, 1] * y + sa[s, 2, 2]
                d = _sdf(kinds[s], params, s, planes, plane_lo[s], plane_hi[s], sx, sy, sz)
                if d < best:
                    best = d
            gap[i * nx + j] = best
            if best < g_min:
                g_min = best
    if g_min >= 1e29:
        return
    # Winkler bed: Σ kA (δ − g)⁺ = F. Start from the upper bound δ0 = g_min + F/kA (everything on
    # the closest taxel) and iterate δ ← (F/kA + Σ_{g<δ} g) / #{g<δ}: a monotone decrease that
    # stops exactly when the active set no longer changes.
    f_over_k = force_n / k_area
    delta = g_min + f_over_k
    cand = np.empty(n)
    n_c = 0
    for k in range(n):
        if gap[k] < delta:
            cand[n_c] = gap[k]
            n_c += 1
    for _ in range(n + 1):
        # One Newton step on the convex, piecewise-linear Σ (δ − g)⁺; candidates that fell out of
        # the active set are dropped, so the passes shrink.
        acc = 0.0
        m = 0
        for c in range(n_c):
            g = cand[c]
            if g < delta:
                acc += g
                cand[m] = g
                m += 1
        n_c = m
        new = (f_over_k + acc) / m
        if new >= delta:
            break
        delta = new
    total = 0.0
    for k in range(n):
        u = delta - gap[k]
        gap[k] = k_area * u if u > 0.0 else 0.0
    if tex_depth > 0.0:
        # The texture phase is affine in (i, j): rotate a unit phasor instead of calling cos.
        wx = tex_wavenumber * (tex_dir[0] * ax[0] + tex_dir[1] * ax[1] + tex_dir[2] * ax[2])
        wy = tex_wavenumber * (tex_dir[0] * ay[0] + tex_dir[1] * ay[1] + tex_dir[2] * ay[2])
        w0 = tex_wavenumber * (tex_dir[0] * a0[0] + tex_dir[1] * a0[1] + tex_dir[2] * a0[2])
        pitch_x = gx[1] - gx[0] if nx > 1 else 0.0
        step_c, step_s = math.cos(wx * pitch_x), math.sin(wx * pitch_x)
        for i in range(ny):
            ph = w0 + wx * gx[0] + wy * gy[i]
            cr, sr = math.cos(ph), math.sin(ph)
            for j in range(nx):
                k = i * nx + j
                if gap[k] > 0.0:
                    gap[k] *= 1.0 + tex_depth * cr
                cr, sr = cr * step_c - sr * step_s, sr * step_c + cr * step_s
    for k in range(n):
        total += gap[k]
    if total <= 0.0:
        return
    scale = force_n / total
    for i in range(ny):
        for j in range(nx):
            out[i, j] += gap[i * nx + j] * scale


def inverse_table(adc_bits: int) -> Any:
    """−ln(1 − n/2^bits) for every ADC code n (the last code clipped just below saturation)."""
    codes = np.arange(2**adc_bits + 1, dtype=np.float64) / 2.0**adc_bits
    codes = np.minimum(codes, 1.0 - 0.5 / 2.0**adc_bits)
    return -np.log1p(-codes)


@njit(cache=True)
def pressure_chain(
    clean: Any,
    crosstalk: float,
    alive: Any,
    noise_on: bool,
    noise_ratio: float,
    noise_floor: float,
    noise_w: float,
    power: Any,
    normals: Any,
    k_true: Any,
    k_cal: Any,
    f0: float,
    v_sat: float,
    adc_bits: int,
    table: Any,
    out_clean: Any,
    out_force: Any,
    out_volt: Any,
) -> None:
    """Crosstalk → dead taxels → noise → eq. 8 voltage → ADC → calibrated force, per pad.

    V = V_sat (1 − exp(−|f| / (k_ij F0))) is quantised to an ADC code n; the reading is
    f̂ = k̂_ij F0 · (−ln(1 − n / 2^bits)) from ``table`` (odd-extended for negative noisy f).
    """
    n_pads, ny, nx = clean.shape
    levels = 2.0**adc_bits
    step = v_sat / levels
    top = int(levels)
    for p in range(n_pads):
        ms = 0.0
        # Only the loaded region (plus the one-taxel crosstalk border) needs the stencil.
        i0, i1, j0, j1 = ny, -1, nx, -1
        for i in range(ny):
            for j in range(nx):
                if clean[p, i, j] != 0.0:
                    i0, i1 = min(i0, i), max(i1, i)
                    j0, j1 = min(j0, j), max(j1, j)
        out_clean[p, :, :] = 0.0
        i0, i1 = max(i0 - 1, 0), min(i1 + 1, ny - 1)
        j0, j1 = max(j0 - 1, 0), min(j1 + 1, nx - 1)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                f = clean[p, i, j] * (1.0 - 4.0 * crosstalk)
                if i > 0:
                    f += crosstalk * clean[p, i - 1, j]
                if i < ny - 1:
                    f += crosstalk * clean[p, i + 1, j]
                if j > 0:
                    f += crosstalk * clean[p, i, j - 1]
                if j < nx - 1:
                    f += crosstalk * clean[p, i, j + 1]
                f *= alive[p, i, j]
                out_clean[p, i, j] = f
                ms += f * f
        sigma = 0.0
        if noise_on:
            # power[p] = (running mean square, its bias-correcting weight sum).
            power[p, 0] += noise_w * (ms / (ny * nx) - power[p, 0])
            power[p, 1] += noise_w * (1.0 - power[p, 1])
            mean_sq = power[p, 0] / power[p, 1]
            sigma = math.sqrt(noise_ratio * mean_sq + noise_floor * noise_floor)
        for i in range(ny):
            for j in range(nx):
                f = out_clean[p, i, j]
                if noise_on:
                    f += sigma * normals[p, i, j]
                if f == 0.0:
                    out_volt[p, i, j] = 0.0
                    out_force[p, i, j] = 0.0
                    continue
                x = abs(f) / (k_true[p, i, j] * f0)
                if out_clean[p, i, j] == 0.0 and x < 1e-3:
                    # Noise on an untouched taxel: V is linear in f to 0.05 % here, and so is the
                    # table, so skip the transcendental functions (most of the array).
                    code = round(x * levels)
                    v = code * step
                    fr = k_cal[p, i, j] * f0 * code / levels
                    if f < 0.0:
                        v, fr = -v, -fr
                    out_volt[p, i, j] = v
                    out_force[p, i, j] = fr
                    continue
                if x < 0.05:
                    # 1 − e^(−x) by its Taylor series: exact to < 0.02 ADC codes here, and
                    # several times cheaper than expm1 over a full contact patch.
                    code = round(x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0))) * levels)
                else:
                    code = round(-math.expm1(-x) * levels)
                if code > top:
                    code = top
                v = code * step
                fr = k_cal[p, i, j] * f0 * table[code]
                if f < 0.0:
                    v, fr = -v, -fr
                out_volt[p, i, j] = v
                out_force[p, i, j] = fr


# Column indices of the per-pad state array of fast_channels.
S_LAG, S_PLAY, S_DIR, S_FILM_POW = 0, 1, 2, 3
S_PHASE, S_HP_IN, S_HP_OUT, S_VIB_POW = 4, 5, 6, 7
S_SLIP_IN, S_SLIP_OUT, S_SLIP_SUM = 8, 9, 10
S_FILM_WSUM, S_VIB_WSUM = 11, 12  # bias corrections of the power averages (as in Adam)
S_FILM_SLOW, S_GATE, S_FILM_FAST = 13, 14, 15  # film followers; load-transient gate countdown
S_NOISE_FLOOR = 16  # the slip estimator's running estimate of its own noise floor (mean square)
N_STATE = 17

# Indices of the parameter vector of fast_channels.
(
    P_DT,
    P_FILM_ALPHA,
    P_HYST,
    P_DRIFT,
    P_CAL_T,
    P_H_MODEL,
    P_DRIFT_MODEL,
    P_FILM_RES,
    P_FILM_FLOOR,
    P_FILM_TAU,
    P_TONE,
    P_ROUGH_REF,
    P_STICK,
    P_V0,
    P_VMIN,
    P_HP_A,
    P_COUPLING,
    P_JITTER,
    P_VIB_RES,
    P_VIB_FLOOR,
    P_VIB_TAU,
    P_SLIP_A,
    P_SLIP_GAIN,
    P_NOISE_RATIO,
    P_GATE_ALPHA,
    P_GATE_REL,
    P_GATE_ABS,
    P_GATE_FAST_ALPHA,
    P_FLOOR_UP,
    P_FLOOR_DOWN,
    P_FLOOR_K,
) = range(31)
N_PARAMS = 31


@njit(cache=True)
def _quantise(x: float, step: float) -> float:
    if step <= 0.0:
        return x
    return round(x / step) * step


@njit(cache=True)
def fast_channels(
    force: Any,
    slip: Any,
    friction: Any,
    roughness_um: Any,
    period_mm: Any,
    film_temp_c: Any,
    meas_temp_c: Any,
    state: Any,
    ring: Any,
    ring_pos: Any,
    prm: Any,
    noise_on: bool,
    synth_normals: Any,
    noise_normals: Any,
    out_film: Any,
    out_raw: Any,
    out_vib: Any,
    out_delta: Any,
) -> None:
    """Film, vibration and slip estimate over a block of physics steps (film/texture/slip.py)."""
    n_pads, n_steps = force.shape
    window = ring.shape[1]
    dt = prm[P_DT]
    ratio = prm[P_NOISE_RATIO]
    for k in range(n_steps):
        out_delta[k] = 0.0
    for p in range(n_pads):
        st = state[p]
        gain = 1.0 + prm[P_DRIFT] * (film_temp_c[p] - prm[P_CAL_T])
        gain_model = 1.0 + prm[P_DRIFT_MODEL] * (meas_temp_c[p] - prm[P_CAL_T])
        rough = roughness_um[p] / (roughness_um[p] + prm[P_ROUGH_REF])
        period_m = max(period_mm[p], 1e-6) * 1e-3
        # Block-level noise levels from the running signal powers (updated below).
        film_pow = st[S_FILM_POW] / st[S_FILM_WSUM] if st[S_FILM_WSUM] > 0 else 0.0
        vib_pow = st[S_VIB_POW] / st[S_VIB_WSUM] if st[S_VIB_WSUM] > 0 else 0.0
        film_sigma = math.sqrt(ratio * film_pow + prm[P_FILM_FLOOR] ** 2)
        vib_sigma = math.sqrt(ratio * vib_pow + prm[P_VIB_FLOOR] ** 2)
        film_ms = 0.0
        vib_ms = 0.0
        for k in range(n_steps):
            f_true = force[p, k]
            # --- film: first-order lag, play-operator hysteresis, drift, noise, correction.
            st[S_LAG] += prm[P_FILM_ALPHA] * (f_true - st[S_LAG])
            x = st[S_LAG]
            band = prm[P_HYST] * abs(x)
            if st[S_PLAY] < x - band:
                st[S_PLAY] = x - band
                st[S_DIR] = 1.0
            elif st[S_PLAY] > x + band:
                st[S_PLAY] = x + band
                st[S_DIR] = -1.0
            sig = st[S_PLAY] * gain
            film_ms += sig * sig
            raw = sig
            if noise_on:
                raw += film_sigma * noise_normals[0, p, k]
            out_raw[p, k] = raw
            corrected = raw / gain_model / (1.0 - st[S_DIR] * prm[P_H_MODEL])
            film_out = _quantise(corrected, prm[P_FILM_RES])
            out_film[p, k] = film_out
            # Load transients (grasp closing, impacts) shake the skin without slip: while the
            # film departs from its slow follower the estimator ignores this pad.
            # Two followers (fast and slow) so the film's own noise does not trip the gate.
            st[S_FILM_FAST] += prm[P_GATE_FAST_ALPHA] * (film_out - st[S_FILM_FAST])
            st[S_FILM_SLOW] += prm[P_GATE_ALPHA] * (st[S_FILM_FAST] - st[S_FILM_SLOW])
            departure = abs(st[S_FILM_FAST] - st[S_FILM_SLOW])
            if departure > prm[P_GATE_REL] * abs(st[S_FILM_SLOW]) + prm[P_GATE_ABS]:
                st[S_GATE] = window
            elif st[S_GATE] > 0:
                st[S_GATE] -= 1
            # --- vibration: normal-force high-pass + texture tone + stick-slip broadband.
            hp = prm[P_HP_A] * (st[S_HP_OUT] + f_true - st[S_HP_IN])
            st[S_HP_IN] = f_true
            st[S_HP_OUT] = hp
            v = slip[p, k]
            jitter = 1.0 + prm[P_JITTER] * synth_normals[0, p, k]
            st[S_PHASE] = (st[S_PHASE] + 2.0 * math.pi * dt * v / period_m * jitter) % (
                2.0 * math.pi
            )
            broad = synth_normals[1, p, k]
            clean = prm[P_COUPLING] * hp
            if v > prm[P_VMIN]:
                amp = friction[p] * f_true * v / (v + prm[P_V0])
                clean += amp * (prm[P_TONE] * rough * math.sin(st[S_PHASE]) + prm[P_STICK] * broad)
            vib_ms += clean * clean
            vib = clean
            if noise_on:
                vib += vib_sigma * noise_normals[1, p, k]
            vib = _quantise(vib, prm[P_VIB_RES])
            out_vib[p, k] = vib
            # --- slip estimate: high-pass, windowed RMS, calibrated gain.
            y = prm[P_SLIP_A] * (st[S_SLIP_OUT] + vib - st[S_SLIP_IN])
            st[S_SLIP_IN] = vib
            st[S_SLIP_OUT] = y
            pos = ring_pos[p]
            st[S_SLIP_SUM] += y * y - ring[p, pos]
            ring[p, pos] = y * y
            ring_pos[p] = (pos + 1) % window
            ms = max(st[S_SLIP_SUM], 0.0) / window
            # CFAR-style: subtract k × the tracked noise floor (which rises slowly and falls
            # fast), so noise never reads as slip while a genuine onset stands out at once.
            floor = st[S_NOISE_FLOOR]
            excess = math.sqrt(ms) - prm[P_FLOOR_K] * math.sqrt(floor)
            if ms > floor:
                st[S_NOISE_FLOOR] += prm[P_FLOOR_UP] * (ms - floor)
            else:
                st[S_NOISE_FLOOR] += prm[P_FLOOR_DOWN] * (ms - floor)
            if st[S_GATE] <= 0 and excess > 0.0:
                out_delta[k] += excess / prm[P_SLIP_GAIN]
        if noise_on and n_steps > 0:
            w_film = min(1.0, n_steps * dt / prm[P_FILM_TAU])
            w_vib = min(1.0, n_steps * dt / prm[P_VIB_TAU])
            st[S_FILM_POW] += w_film * (film_ms / n_steps - st[S_FILM_POW])
            st[S_VIB_POW] += w_vib * (vib_ms / n_steps - st[S_VIB_POW])
            st[S_FILM_WSUM] += w_film * (1.0 - st[S_FILM_WSUM])
            st[S_VIB_WSUM] += w_vib * (1.0 - st[S_VIB_WSUM])


@njit(cache=True)
def fast_block(
    steps: Any,
    friction: Any,
    roughness_um: Any,
    period_mm: Any,
    film_temp_c: Any,
    meas_temp_c: Any,
    state: Any,
    ring: Any,
    ring_pos: Any,
    prm: Any,
    noise_on: bool,
    synth_normals: Any,
    noise_normals: Any,
    out: Any,
) -> None:
    """:func:`fast_channels` over a block as the suite buffers it, plus the block's other rows.

    ``steps`` is ``(K, 3P+1)``: per physics step the pads' loads (N), slip speeds (m/s), contact
    forces (N), then the time (s). ``out`` is ``(5P+2, K)``: rows film, raw film, vibration,
    contact force, slip speed (``P`` rows each), δ, time.
    """
    n_steps = steps.shape[0]
    p = (steps.shape[1] - 1) // 3
    for i in range(p):
        for k in range(n_steps):
            out[3 * p + i, k] = steps[k, 2 * p + i]
            out[4 * p + i, k] = steps[k, p + i]
    for k in range(n_steps):
        out[5 * p + 1, k] = steps[k, 3 * p]
    fast_channels(
        steps[:, :p].T,
        out[4 * p : 5 * p],
        friction,
        roughness_um,
        period_mm,
        film_temp_c,
        meas_temp_c,
        state,
        ring,
        ring_pos,
        prm,
        noise_on,
        synth_normals,
        noise_normals,
        out[:p],
        out[p : 2 * p],
        out[2 * p : 3 * p],
        out[5 * p],
    )
