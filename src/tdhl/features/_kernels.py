# mypy: disable-error-code="no-any-return"
"""Compiled (numba) loops of the feature extractor's hot path (one control tick = one call).

Each mirrors a numpy function of :mod:`tdhl.features.signal` / :mod:`tdhl.features.modalities`
that stays the reference; the tests check both agree.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit


@njit(cache=True)
def time_features_2d(a: Any, dt_s: float, out: Any) -> None:
    """Rows of ``a`` (R, n) → ``out`` (R, 5): peak |x|, mean, std, RMS, mean |Δx| / dt."""
    rows, n = a.shape
    for r in range(rows):
        s = 0.0
        peak = 0.0
        for i in range(n):
            v = a[r, i]
            s += v
            if abs(v) > peak:
                peak = abs(v)
        mean = s / n
        var = 0.0
        rate = 0.0
        for i in range(n):
            d = a[r, i] - mean
            var += d * d
            if i > 0:
                rate += abs(a[r, i] - a[r, i - 1])
        var /= n
        out[r, 0] = peak
        out[r, 1] = mean
        out[r, 2] = math.sqrt(var)
        out[r, 3] = math.sqrt(var + mean * mean)
        out[r, 4] = rate / ((n - 1) * dt_s) if n > 1 else 0.0


@njit(cache=True)
def contact_moments(flat: Any, threshold: float, xs: Any, ys: Any, out: Any) -> None:
    """Per map (M, n², row-major with row ↔ y; n taxels per side): Σw, Σwx, Σwy, Σwx², Σwy²,
    Σwxy, n_on, peak."""
    m, n = flat.shape
    nx = xs.size
    for k in range(m):
        f = sx = sy = sxx = syy = sxy = peak = 0.0
        n_on = 0
        for idx in range(n):
            w = flat[k, idx]
            if w > threshold:
                x = xs[idx % nx]
                y = ys[idx // nx]
                f += w
                sx += w * x
                sy += w * y
                sxx += w * x * x
                syy += w * y * y
                sxy += w * x * y
                n_on += 1
                if w > peak:
                    peak = w
        out[k, 0], out[k, 1], out[k, 2] = f, sx, sy
        out[k, 3], out[k, 4], out[k, 5] = sxx, syy, sxy
        out[k, 6], out[k, 7] = n_on, peak


@njit(cache=True)
def contact_moments_grid(maps: Any, threshold: float, xs: Any, ys: Any, out: Any) -> None:
    """:func:`contact_moments` of maps ``(M, ny, nx)`` by row and column (same sums, same
    order; no index division per taxel)."""
    m, ny, nx = maps.shape
    for k in range(m):
        f = sx = sy = sxx = syy = sxy = peak = 0.0
        n_on = 0
        for i in range(ny):
            y = ys[i]
            for j in range(nx):
                w = maps[k, i, j]
                if w > threshold:
                    x = xs[j]
                    f += w
                    sx += w * x
                    sy += w * y
                    sxx += w * x * x
                    syy += w * y * y
                    sxy += w * x * y
                    n_on += 1
                    if w > peak:
                        peak = w
        out[k, 0], out[k, 1], out[k, 2] = f, sx, sy
        out[k, 3], out[k, 4], out[k, 5] = sxx, syy, sxy
        out[k, 6], out[k, 7] = n_on, peak


@njit(cache=True)
def peak_of_row(power: Any, r: int, lo_bin: int, hi_bin: int, df_hz: float) -> Any:
    """(dominant frequency Hz, tonality) of spectrum row ``r`` over bins ``lo_bin..hi_bin``:
    the peak bin refined by a parabola through the log power of its neighbours, and the share
    of the in-range power within ±1 bin of it; (0, 0) for an all-zero range."""
    j = lo_bin
    total = 0.0
    for q in range(lo_bin, hi_bin + 1):
        total += power[r, q]
        if power[r, q] > power[r, j]:
            j = q
    if not total > 0.0:
        return 0.0, 0.0
    mid = power[r, j]
    left = power[r, j - 1] if j > lo_bin else 0.0
    right = power[r, j + 1] if j < hi_bin else 0.0
    off = 0.0
    if left > 0.0 and right > 0.0:
        lm, l0, lp = math.log(left), math.log(mid), math.log(right)
        den = lm - 2.0 * l0 + lp
        if den < 0.0:
            off = min(max(0.5 * (lm - lp) / den, -0.5), 0.5)
    return (j + off) * df_hz, (left + mid + right) / total


@njit(cache=True)
def peaks_of_rows(power: Any, lo_bin: int, hi_bin: int, df_hz: float, f: Any, tonal: Any) -> None:
    """:func:`peak_of_row` for every row of ``power`` (R, n_bins)."""
    for r in range(power.shape[0]):
        f[r], tonal[r] = peak_of_row(power, r, lo_bin, hi_bin, df_hz)


@njit(cache=True)
def assemble_texture(
    tf_fast: Any,
    tf_slow: Any,
    bands: Any,
    power: Any,
    vib: Any,
    n_pads: int,
    lo_bin: int,
    hi_bin: int,
    df_hz: float,
    vib_floor: float,
    per_load_min_n: float,
    slip_raw: float,
    out: Any,
) -> None:
    """Fill F_t (layout of modalities.py) from the tick's statistics in one pass.

    Rows of ``tf_fast``/``bands``/``power``: film per pad, then vibration per pad; ``tf_slow``
    row ``2P`` is δ. The dominant frequency and tonality follow ``signal.peak_from_power``.
    """
    p = n_pads
    n_b = bands.shape[1]
    per = 9 + n_b
    k = vib.shape[1]
    for i in range(p):
        r = p + i
        base = i * per
        for c in range(5):
            out[base + c] = tf_fast[r, c]
        for b in range(n_b):
            out[base + 5 + b] = bands[r, b]
        f_dom, tonal = peak_of_row(power, r, lo_bin, hi_bin, df_hz)
        if tf_fast[r, 3] < vib_floor:
            f_dom = 0.0
            tonal = 0.0
        out[base + 5 + n_b] = f_dom * 0.01
        out[base + 6 + n_b] = tonal
        ss = 0.0
        for q in range(k):
            ss += vib[i, q] * vib[i, q]
        out[base + 7 + n_b] = math.sqrt(ss / k)
        pad_load = max(tf_fast[i, 1], per_load_min_n)
        out[base + 8 + n_b] = tf_fast[r, 3] * math.sqrt(min(max(1.0 - tonal, 0.0), 1.0)) / pad_load
    tail = p * per
    out[tail] = slip_raw
    for c in range(5):
        out[tail + 1 + c] = tf_slow[2 * p, c]
    load = 0.0
    for i in range(p):
        load += tf_fast[i, 1]
    out[tail + 6] = tf_slow[2 * p, 1] / max(load, per_load_min_n)


# -- FFT ---------------------------------------------------------------------------------------
_C3 = -0.5
_S3 = math.sin(2 * math.pi / 3)
_C5_1, _C5_2 = math.cos(2 * math.pi / 5), math.cos(4 * math.pi / 5)
_S5_1, _S5_2 = math.sin(2 * math.pi / 5), math.sin(4 * math.pi / 5)


@njit(cache=True, inline="always")
def _mul_neg_i(z: Any) -> Any:
    return complex(z.imag, -z.real)


@njit(cache=True)
def cfft(x: Any, y: Any, factors: Any, tw: Any) -> Any:
    """DFT of the complex ``x`` (length ``L``) by a mixed-radix Stockham (autosort) FFT.

    ``factors`` are the radices (product ``L``), ``tw[t] = exp(−2πi t/L)``; ``y`` is work space of
    the same length. Both ``x`` and ``y`` are overwritten; returns whichever holds the result.
    Stage with radix ``p`` over sub-transforms of length ``n`` (stride ``s``, ``m = n/p``):
    ``y[k + s(pq + j)] = W_n^{qj} Σ_r x[k + s(q + mr)] W_p^{rj}``; radices 2–5 have unrolled
    butterflies, others a plain inner DFT.
    """
    n_total = x.size
    n = n_total
    s = 1
    src, dst = x, y
    for f in range(factors.size):
        p = factors[f]
        m = n // p
        t_step = n_total // n  # W_n^t = tw[t·t_step]
        sm = s * m
        for q in range(m):
            i0 = s * q
            o0 = p * i0
            if p == 2:
                w1 = tw[q * t_step]
                for k in range(s):
                    a = src[i0 + k]
                    b = src[i0 + sm + k]
                    dst[o0 + k] = a + b
                    dst[o0 + s + k] = (a - b) * w1
            elif p == 3:
                w1, w2 = tw[q * t_step], tw[2 * q * t_step]
                for k in range(s):
                    x0, x1, x2 = src[i0 + k], src[i0 + sm + k], src[i0 + 2 * sm + k]
                    t1 = x1 + x2
                    a = x0 + _C3 * t1
                    b = _mul_neg_i(_S3 * (x1 - x2))
                    dst[o0 + k] = x0 + t1
                    dst[o0 + s + k] = (a + b) * w1
                    dst[o0 + 2 * s + k] = (a - b) * w2
            elif p == 4:
                w1, w2, w3 = tw[q * t_step], tw[2 * q * t_step], tw[3 * q * t_step]
                for k in range(s):
                    x0, x1 = src[i0 + k], src[i0 + sm + k]
                    x2, x3 = src[i0 + 2 * sm + k], src[i0 + 3 * sm + k]
                    a0, a1 = x0 + x2, x0 - x2
                    b0, b1 = x1 + x3, _mul_neg_i(x1 - x3)
                    dst[o0 + k] = a0 + b0
                    dst[o0 + s + k] = (a1 + b1) * w1
                    dst[o0 + 2 * s + k] = (a0 - b0) * w2
                    dst[o0 + 3 * s + k] = (a1 - b1) * w3
            elif p == 5:
                w1, w2 = tw[q * t_step], tw[2 * q * t_step]
                w3, w4 = tw[3 * q * t_step], tw[4 * q * t_step]
                for k in range(s):
                    x0, x1 = src[i0 + k], src[i0 + sm + k]
                    x2, x3 = src[i0 + 2 * sm + k], src[i0 + 3 * sm + k]
                    x4 = src[i0 + 4 * sm + k]
                    t1, t2, t3, t4 = x1 + x4, x2 + x3, x1 - x4, x2 - x3
                    a1 = x0 + _C5_1 * t1 + _C5_2 * t2
                    a2 = x0 + _C5_2 * t1 + _C5_1 * t2
                    b1 = _mul_neg_i(_S5_1 * t3 + _S5_2 * t4)
                    b2 = _mul_neg_i(_S5_2 * t3 - _S5_1 * t4)
                    dst[o0 + k] = x0 + t1 + t2
                    dst[o0 + s + k] = (a1 + b1) * w1
                    dst[o0 + 2 * s + k] = (a2 + b2) * w2
                    dst[o0 + 3 * s + k] = (a2 - b2) * w3
                    dst[o0 + 4 * s + k] = (a1 - b1) * w4
            else:
                p_step = n_total // p  # W_p^t = tw[t·p_step]
                for j in range(p):
                    w = tw[q * j * t_step]  # q·j < n
                    for k in range(s):
                        acc = src[i0 + k]
                        e = j  # r·j mod p, stepped without a division
                        for r in range(1, p):
                            acc += src[i0 + r * sm + k] * tw[e * p_step]
                            e += j
                            if e >= p:
                                e -= p
                        dst[o0 + s * j + k] = acc * w
        n = m
        s *= p
        src, dst = dst, src
    return src


@njit(cache=True)
def rfft_row(
    a: Any, w: Any, shift: float, factors: Any, tw: Any, tw_half: Any, za: Any, zb: Any, spec: Any
) -> None:
    """``spec[k]`` (k = 0…n//2) = DFT of ``(a − shift)·w`` (real, length n): for even ``n`` one
    complex FFT of length n/2 of the even/odd samples packed as re/im (``tw_half[k] =
    exp(−2πi k/n)``), for odd ``n`` a complex FFT of length n."""
    n = a.size
    if n % 2 == 0:
        h = n // 2
        for t in range(h):
            za[t] = complex((a[2 * t] - shift) * w[2 * t], (a[2 * t + 1] - shift) * w[2 * t + 1])
        z = cfft(za, zb, factors, tw)
        # X[k] = E[k] + W_n^k O[k], E/O the DFTs of the even/odd samples (Z = E + iO).
        z0 = z[0]
        spec[0] = z0.real + z0.imag
        spec[h] = z0.real - z0.imag
        for k in range(1, h):
            zk = z[k]
            zc = z[h - k].conjugate()
            even = 0.5 * (zk + zc)
            odd = 0.5 * (zk - zc)
            spec[k] = even + tw_half[k] * complex(odd.imag, -odd.real)
    else:
        for t in range(n):
            za[t] = (a[t] - shift) * w[t]
        z = cfft(za, zb, factors, tw)
        for k in range(n // 2 + 1):
            spec[k] = z[k]


# -- the feature extractor's whole tick ----------------------------------------------------------
# Integer header of extractor_tick's ``iprm`` (dimensions, switches, where each segment of the
# float buffer ``buf`` starts); band edges and FFT radices follow at I_BANDS / iprm[I_FACTORS].
(
    I_P,  # pads
    I_K,  # fast samples per tick
    I_W,  # window length in ticks
    I_N,  # fast window length W·K
    I_M,  # filter state per row (2 × sections)
    I_NB,  # bands
    I_LO,  # dominant-frequency search bins lo..hi
    I_HI,
    I_OUT_P,  # offsets of F_p, F_t, F_T in the output (−1: disabled)
    I_OUT_T,
    I_OUT_TT,
    I_N_FACTORS,
    I_FACTORS,  # where the radices start in iprm
    I_O_SCALARS,  # offsets in buf: scalars (see F_*), constants, state, work
    I_O_COORDS,
    I_O_HANN,
    I_O_GAIN,
    I_O_SLOPE,
    I_O_ZI_SLOW,
    I_O_ZI_FAST,
    I_O_MAT_SLOW,
    I_O_MAT_FAST,
    I_O_Z_SLOW,
    I_O_Z_FAST,
    I_O_SB,
    I_O_FB,
    I_O_SUMS,
    I_O_TF_SLOW,
    I_O_TF_FAST,
    I_O_POWER,
    I_O_BANDS,
    I_O_Y_SLOW,
    I_O_Y_FAST,
    I_BANDS,  # band b: bins iprm[I_BANDS + 2b] … iprm[I_BANDS + 2b + 1]
) = range(34)
# Scalars at buf[iprm[I_O_SCALARS] + F_*].
(
    F_THRESHOLD,
    F_BASELINE,
    F_DT_SLOW,
    F_DT_FAST,
    F_RATE_UNIT,
    F_INV_REF,
    F_VIB_FLOOR,
    F_PER_LOAD_MIN,
    F_DF_HZ,
    F_TAXEL_AREA,
) = range(10)
N_SCALARS = 10


@njit(cache=True)
def extractor_tick(
    pressure: Any,
    film: Any,
    vib: Any,
    temperature: Any,
    slip_raw: float,
    first: bool,
    buf: Any,
    cbuf: Any,
    iprm: Any,
    out: Any,
) -> None:
    """One tick of ``TactileFeatureExtractor``: contact geometry, both low-pass banks, the rolling
    windows, time and band features, dominant frequency, and the F_p/F_t/F_T layout, into ``out``
    (float64, enabled modalities only). Mirrors the numpy reference (``ReferenceFeatureExtractor``
    in modalities.py) step by step; ``buf`` holds constants, filter states and windows, ``cbuf``
    the FFT twiddles and work space (layouts set up by the extractor)."""
    p = iprm[I_P]
    kk = iprm[I_K]
    w_len = iprm[I_W]
    n = iprm[I_N]
    m = iprm[I_M]
    n_b = iprm[I_NB]
    n_bins = n // 2 + 1
    rs = 2 * p + 1
    rf = 2 * p
    sc = buf[iprm[I_O_SCALARS] : iprm[I_O_SCALARS] + N_SCALARS]
    coords = buf[iprm[I_O_COORDS] : iprm[I_O_COORDS] + pressure.shape[2]]
    hann = buf[iprm[I_O_HANN] : iprm[I_O_HANN] + n]
    gain = buf[iprm[I_O_GAIN] : iprm[I_O_GAIN] + n_bins]
    slope_w = buf[iprm[I_O_SLOPE] : iprm[I_O_SLOPE] + w_len]
    zi_slow = buf[iprm[I_O_ZI_SLOW] : iprm[I_O_ZI_SLOW] + rs * m].reshape((rs, m))
    zi_fast = buf[iprm[I_O_ZI_FAST] : iprm[I_O_ZI_FAST] + rf * m].reshape((rf, m))
    ms = 1 + m
    mf = kk + m
    mat_slow = buf[iprm[I_O_MAT_SLOW] : iprm[I_O_MAT_SLOW] + rs * ms * ms].reshape((rs, ms, ms))
    mat_fast = buf[iprm[I_O_MAT_FAST] : iprm[I_O_MAT_FAST] + rf * mf * mf].reshape((rf, mf, mf))
    z_slow = buf[iprm[I_O_Z_SLOW] : iprm[I_O_Z_SLOW] + rs * m].reshape((rs, m))
    z_fast = buf[iprm[I_O_Z_FAST] : iprm[I_O_Z_FAST] + rf * m].reshape((rf, m))
    sb = buf[iprm[I_O_SB] : iprm[I_O_SB] + rs * w_len].reshape((rs, w_len))
    fb = buf[iprm[I_O_FB] : iprm[I_O_FB] + rf * n].reshape((rf, n))
    sums = buf[iprm[I_O_SUMS] : iprm[I_O_SUMS] + p * 8].reshape((p, 8))
    tf_slow = buf[iprm[I_O_TF_SLOW] : iprm[I_O_TF_SLOW] + rs * 5].reshape((rs, 5))
    tf_fast = buf[iprm[I_O_TF_FAST] : iprm[I_O_TF_FAST] + rf * 5].reshape((rf, 5))
    power = buf[iprm[I_O_POWER] : iprm[I_O_POWER] + rf * n_bins].reshape((rf, n_bins))
    bands = buf[iprm[I_O_BANDS] : iprm[I_O_BANDS] + rf * n_b].reshape((rf, n_b))
    y_slow = buf[iprm[I_O_Y_SLOW] : iprm[I_O_Y_SLOW] + rs]
    y_fast = buf[iprm[I_O_Y_FAST] : iprm[I_O_Y_FAST] + rf * kk].reshape((rf, kk))
    baseline = sc[F_BASELINE]
    rate_unit = sc[F_RATE_UNIT]

    # Contact geometry sums of each pad's map.
    contact_moments_grid(pressure, sc[F_THRESHOLD], coords, coords, sums)
    # Slow bank (one sample per row): total force per pad, temperature drop per pad, δ.
    xz = np.empty(max(ms, mf))
    for r in range(rs):
        if r < p:
            x0 = sums[r, 0]
        elif r < 2 * p:
            x0 = baseline - temperature[r - p]
        else:
            x0 = slip_raw
        if first:
            for c in range(m):
                z_slow[r, c] = x0 * zi_slow[r, c]
        xz[0] = x0
        for c in range(m):
            xz[1 + c] = z_slow[r, c]
        for j in range(ms):
            acc = 0.0
            for i in range(ms):
                acc += xz[i] * mat_slow[r, i, j]
            if j == 0:
                y_slow[r] = acc
            else:
                z_slow[r, j - 1] = acc
    # Fast bank (K samples per row): film per pad, vibration per pad.
    for r in range(rf):
        for q in range(kk):
            xz[q] = film[r, q] if r < p else vib[r - p, q]
        if first:
            for c in range(m):
                z_fast[r, c] = xz[0] * zi_fast[r, c]
        for c in range(m):
            xz[kk + c] = z_fast[r, c]
        for j in range(mf):
            acc = 0.0
            for i in range(mf):
                acc += xz[i] * mat_fast[r, i, j]
            if j < kk:
                y_fast[r, j] = acc
            else:
                z_fast[r, j - kk] = acc
    # Rolling windows (padded with the steady first sample, vibration with zeros).
    for r in range(rs):
        if first:
            for t in range(w_len):
                sb[r, t] = y_slow[r]
        else:
            for t in range(w_len - 1):
                sb[r, t] = sb[r, t + 1]
        sb[r, w_len - 1] = y_slow[r]
    for r in range(rf):
        if first:
            fill = y_fast[r, 0] if r < p else 0.0
            for t in range(n):
                fb[r, t] = fill
        else:
            for t in range(n - kk):
                fb[r, t] = fb[r, t + kk]
        for q in range(kk):
            fb[r, n - kk + q] = y_fast[r, q]
    time_features_2d(sb, sc[F_DT_SLOW], tf_slow)
    time_features_2d(fb, sc[F_DT_FAST], tf_fast)
    for r in range(rs):
        tf_slow[r, 4] *= rate_unit
    for r in range(rf):
        tf_fast[r, 4] *= rate_unit

    o_p, o_t, o_tt = iprm[I_OUT_P], iprm[I_OUT_T], iprm[I_OUT_TT]
    if o_p >= 0 or o_t >= 0:
        # Power spectra of the mean-removed, Hann-windowed fast rows (see signal._power), N².
        nf = iprm[I_N_FACTORS]
        factors = iprm[iprm[I_FACTORS] : iprm[I_FACTORS] + nf]
        n_l = n // 2 if n % 2 == 0 else n
        tw = cbuf[0:n_l]
        tw_half = cbuf[n_l : n_l + n_bins]
        za = cbuf[n_l + n_bins : 2 * n_l + n_bins]
        zb = cbuf[2 * n_l + n_bins : 3 * n_l + n_bins]
        spec = cbuf[3 * n_l + n_bins : 3 * n_l + 2 * n_bins]
        inv_ref = sc[F_INV_REF]
        for r in range(rf):
            a = fb[r]
            mu = tf_fast[r, 1]  # the window mean
            if n < 4:
                rfft_row(a, hann, mu, factors, tw, tw_half, za, zb, spec)
            else:
                # rfft((a − μ)·w) = rfft(a·w) − μ·rfft(w); the periodic Hann's DFT is n/2 at
                # bin 0, −n/4 at bins ±1 and 0 elsewhere.
                rfft_row(a, hann, 0.0, factors, tw, tw_half, za, zb, spec)
                spec[0] -= mu * (n / 2)
                spec[1] += mu * (n / 4)
            for k in range(n_bins):
                v = spec[k]
                power[r, k] = (v.real * v.real + v.imag * v.imag) * gain[k]
            for b in range(n_b):
                e = 0.0
                for k in range(iprm[I_BANDS + 2 * b], iprm[I_BANDS + 2 * b + 1] + 1):
                    e += power[r, k]
                bands[r, b] = math.log1p(e * inv_ref)

    if o_p >= 0:
        per = 20 + n_b
        for i in range(p):
            base = o_p + i * per
            f, sx, sy, sxx, syy, sxy, n_on, peak = (
                sums[i, 0],
                sums[i, 1],
                sums[i, 2],
                sums[i, 3],
                sums[i, 4],
                sums[i, 5],
                sums[i, 6],
                sums[i, 7],
            )
            if f > 0:
                # As modalities._contact_stats and _scaled_geometry.
                cx, cy = sx / f, sy / f
                area = n_on * sc[F_TAXEL_AREA]
                vxx = max(sxx / f - cx * cx, 0.0)
                vyy = max(syy / f - cy * cy, 0.0)
                vxy = sxy / f - cx * cy
                mean_pa = f / area
                half_diff = 0.5 * (vxx - vyy)
                root = math.hypot(half_diff, vxy)
                mid = 0.5 * (vxx + vyy)
                trace = vxx + vyy
                oc, os_ = ((vxx - vyy) / trace, 2.0 * vxy / trace) if trace > 0 else (0.0, 0.0)
                out[base + 0] = f
                out[base + 1] = area * 1e4
                out[base + 2] = cx * 1e3
                out[base + 3] = cy * 1e3
                out[base + 4] = oc
                out[base + 5] = os_
                out[base + 6] = (mid + root) * 1e6
                out[base + 7] = max(mid - root, 0.0) * 1e6
                out[base + 8] = peak
                out[base + 9] = mean_pa * 1e-6
            else:
                for c in range(10):
                    out[base + c] = 0.0
            for c in range(5):
                out[base + 10 + c] = tf_slow[i, c]
                out[base + 15 + c] = tf_fast[i, c]
            for b in range(n_b):
                out[base + 20 + b] = bands[i, b]

    if o_t >= 0:
        # As assemble_texture.
        per = 9 + n_b
        for i in range(p):
            r = p + i
            base = o_t + i * per
            for c in range(5):
                out[base + c] = tf_fast[r, c]
            for b in range(n_b):
                out[base + 5 + b] = bands[r, b]
            f_dom, tonal = peak_of_row(power, r, iprm[I_LO], iprm[I_HI], sc[F_DF_HZ])
            if tf_fast[r, 3] < sc[F_VIB_FLOOR]:
                f_dom = 0.0
                tonal = 0.0
            out[base + 5 + n_b] = f_dom * 0.01
            out[base + 6 + n_b] = tonal
            ss = 0.0
            for q in range(kk):
                ss += y_fast[r, q] * y_fast[r, q]
            out[base + 7 + n_b] = math.sqrt(ss / kk)
            pad_load = max(tf_fast[i, 1], sc[F_PER_LOAD_MIN])
            out[base + 8 + n_b] = (
                tf_fast[r, 3] * math.sqrt(min(max(1.0 - tonal, 0.0), 1.0)) / pad_load
            )
        tail = o_t + p * per
        out[tail] = slip_raw
        for c in range(5):
            out[tail + 1 + c] = tf_slow[2 * p, c]
        load = 0.0
        for i in range(p):
            load += tf_fast[i, 1]
        out[tail + 6] = tf_slow[2 * p, 1] / max(load, sc[F_PER_LOAD_MIN])

    if o_tt >= 0:
        for i in range(p):
            r = p + i
            base = o_tt + i * 9
            out[base + 0] = baseline - y_slow[r]
            out[base + 1] = baseline - tf_slow[r, 1]
            out[base + 2] = sb[r, w_len - 1]
            acc = 0.0
            for t in range(w_len):
                acc += sb[r, t] * slope_w[t]
            out[base + 3] = acc * -rate_unit
            for c in range(5):
                out[base + 4 + c] = tf_slow[r, c]
