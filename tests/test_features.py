"""Tests of ``tdhl.features``: signal primitives, pressure geometry, the streaming extractor and
the eq. 2 attention fusion. All synthetic (numpy-built frames, no physics); the file runs in a few
seconds."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest
import torch
from numpy.typing import NDArray
from scipy import signal as sps

from tdhl.features import (
    MODALITIES,
    AttentionFusion,
    FeatureConfig,
    ModalFeatures,
    StreamingLowpass,
    TactileEncoder,
    TactileFeatureExtractor,
    TemporalEncoder,
    band_energies,
    dominant_frequency_hz,
    modality_slices,
    pressure_features,
    split_modalities,
    time_features,
)
from tdhl.sensors.frame import ContactTruth, TactileFrame
from tdhl.sensors.grid import TAXEL_AREA_M2, TAXEL_PITCH_M, taxel_coords_1d

Array = NDArray[np.float64]
FS = 1000.0

# ---------------------------------------------------------------------------------------------
# signal.py


def _sine(freq_hz: float, n: int, amp: float = 1.0, phase: float = 0.0) -> Array:
    t = np.arange(n) / FS
    out: Array = amp * np.sin(2 * np.pi * freq_hz * t + phase)
    return out


def test_time_features_of_a_sine() -> None:
    a, f = 2.0, 10.0
    x = _sine(f, 1000, a)  # 10 whole periods, samples hit ±A exactly
    peak, mean, std, rms, rate = time_features(x, 1 / FS)
    assert peak == pytest.approx(a, rel=1e-12)
    assert mean == pytest.approx(0.0, abs=1e-12)
    assert rms == pytest.approx(a / math.sqrt(2), rel=1e-9)
    assert std == pytest.approx(a / math.sqrt(2), rel=1e-9)
    assert rate == pytest.approx(4 * a * f, rel=0.01)  # mean |dx/dt| of a sine = 4·A·f


def test_time_features_leading_shape_constant_and_ramp() -> None:
    n = 50
    x = np.stack([np.full(n, -3.0), np.arange(n) * 0.5, _sine(50.0, n)])[None]  # (1, 3, 50)
    tf = time_features(x, 0.01)
    assert tf.shape == (1, 3, 5)
    const, ramp = tf[0, 0], tf[0, 1]
    np.testing.assert_allclose(const, [3.0, -3.0, 0.0, 3.0, 0.0], atol=1e-12)
    assert ramp[4] == pytest.approx(0.5 / 0.01)  # slope 0.5 per sample at dt = 10 ms
    assert ramp[2] == pytest.approx(np.std(x[0, 1]))
    with pytest.raises(ValueError, match="dt_s"):
        time_features(x, 0.0)


def test_band_energies_place_a_tone_and_sum_to_its_power() -> None:
    bands = ((0.0, 20.0), (20.0, 50.0), (50.0, 100.0), (100.0, 200.0), (200.0, 500.0))
    x = 1.5 + _sine(100.0, 200)  # 0.2 s; the DC offset must not leak (mean removed)
    e = band_energies(x, FS, bands)
    assert e.shape == (5,)
    assert e.sum() == pytest.approx(0.5, rel=1e-6)  # A²/2 with A = 1
    assert int(np.argmax(e)) == 2  # (50, 100] holds 100 Hz
    assert e[2] > 0.75 * e.sum()
    assert e[0] < 1e-3 * e.sum() and e[4] < 1e-3 * e.sum()
    two = np.stack([_sine(150.0, 200, 0.3), _sine(300.0, 200, 2.0)])
    e2 = band_energies(two, FS, bands)
    assert e2.shape == (2, 5)
    assert int(np.argmax(e2[0])) == 3 and int(np.argmax(e2[1])) == 4
    np.testing.assert_allclose(e2.sum(axis=1), [0.3**2 / 2, 2.0**2 / 2], rtol=1e-6)


def test_dominant_frequency_sub_bin_accuracy() -> None:
    rng = np.random.default_rng(3)
    x = _sine(73.0, 200, 1.0, 0.4) + 0.05 * rng.normal(size=200)  # 5 Hz bins: 73 Hz is between
    f = float(dominant_frequency_hz(x, FS))
    assert f == pytest.approx(73.0, rel=0.02)
    assert abs(f - 73.0) < 1.0  # parabolic interpolation beats the 2.5 Hz half-bin
    both = np.stack([_sine(73.0, 200), _sine(181.0, 200, 0.1)])
    np.testing.assert_allclose(dominant_frequency_hz(both, FS), [73.0, 181.0], rtol=0.02)
    assert float(dominant_frequency_hz(np.zeros(200), FS)) == 0.0


def _steady_rms(y: Array) -> float:
    return float(np.sqrt(np.mean(y[..., y.shape[-1] // 2 :] ** 2)))


def test_lowpass_attenuates_stopband_and_passes_passband() -> None:
    lp = StreamingLowpass(50.0, FS, order=2, steady_start=False)
    hi = _sine(300.0, 2000)
    att_db = 20 * math.log10(_steady_rms(lp(hi)) / _steady_rms(hi))
    assert att_db < -20.0
    lp.reset()
    lo = _sine(5.0, 2000)
    gain_db = 20 * math.log10(_steady_rms(lp(lo)) / _steady_rms(lo))
    assert abs(gain_db) < 1.0


def test_lowpass_streaming_equals_one_shot() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2, 3, 700)) + 4.0
    blocks = [1, 10, 10, 7, 300, 2, 370]  # 300 > matrix-block limit: exercises the sosfilt path
    assert sum(blocks) == x.shape[-1]
    for steady in (True, False):
        lp = StreamingLowpass(80.0, FS, order=3, shape=(2, 3), steady_start=steady)
        out, i = [], 0
        for b in blocks:
            out.append(lp(x[..., i : i + b]))
            i += b
        streamed = np.concatenate(out, axis=-1)
        x0 = x[..., 0] if steady else np.zeros(x.shape[:-1])
        zi = sps.sosfilt_zi(lp.sos)[:, None, None, :] * x0[None, ..., None]
        ref, _ = sps.sosfilt(lp.sos, x, axis=-1, zi=zi)
        np.testing.assert_allclose(streamed, ref, rtol=0, atol=1e-9)
        assert lp.zi.shape == (lp.n_sections, 2, 3, 2)
    # steady start: a constant passes unchanged from the first sample (no ramp up from zero)
    lp = StreamingLowpass(10.0, 100.0, shape=(2,))
    np.testing.assert_allclose(lp(np.full((2, 5), 33.0)), 33.0, rtol=1e-12)


def test_lowpass_bank_equals_separate_filters() -> None:
    rng = np.random.default_rng(5)
    x = rng.normal(size=(3, 400)) + np.array([[1.0], [-2.0], [5.0]])
    bank = StreamingLowpass([20.0, 80.0, 150.0], FS, shape=(3,), steady_start=[True, False, True])
    singles = [
        StreamingLowpass(c, FS, steady_start=st)
        for c, st in ((20.0, True), (80.0, False), (150.0, True))
    ]
    for lo, hi in ((0, 1), (1, 11), (11, 21), (21, 400)):  # the last block uses sosfilt
        y = bank(x[:, lo:hi])
        for r, lp in enumerate(singles):
            np.testing.assert_allclose(y[r], lp(x[r, lo:hi]), rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match="cutoff_hz"):
        StreamingLowpass([20.0, 80.0], FS, shape=(3,))
    with pytest.raises(ValueError, match="steady_start"):
        StreamingLowpass(20.0, FS, shape=(3,), steady_start=[True, False])


def test_lowpass_validation() -> None:
    with pytest.raises(ValueError, match="cutoff_hz"):
        StreamingLowpass(500.0, FS)
    with pytest.raises(ValueError, match="cutoff_hz"):
        StreamingLowpass(0.0, FS)
    with pytest.raises(ValueError, match="order"):
        StreamingLowpass(10.0, FS, order=0)
    with pytest.raises(ValueError, match="x_block"):
        StreamingLowpass(10.0, FS, shape=(2,))(np.zeros((3, 4)))


# ---------------------------------------------------------------------------------------------
# pressure_features

C = taxel_coords_1d()
YY, XX = np.meshgrid(C, C, indexing="ij")  # row i ↔ y, column j ↔ x


def _hertz_patch(cx: float, cy: float, radius: float, peak: float = 1.0) -> Array:
    """Hertzian pressure p ∝ sqrt(1 − r²/a²) per taxel: smooth to zero at the rim."""
    r2 = ((XX - cx) ** 2 + (YY - cy) ** 2) / radius**2
    out: Array = peak * np.sqrt(np.clip(1.0 - r2, 0.0, None))
    return out


def test_pressure_features_round_patch_centroid_and_area() -> None:
    cx, cy, a = 2.0e-3, -3.5e-3, 3.0e-3
    p = _hertz_patch(cx, cy, a, peak=0.8)
    thr = 1e-3
    f = pressure_features(p[None], thr)
    assert f.shape == (1, 9)
    force, area, x, y, _angle, major, minor, peak, mean_pa = f[0]
    assert abs(x - cx) < 1e-4 and abs(y - cy) < 1e-4  # within 0.1 mm
    assert area == pytest.approx(math.pi * a**2, rel=0.05)
    assert area == pytest.approx(np.count_nonzero(p > thr) * TAXEL_AREA_M2)
    assert force == pytest.approx(p[p > thr].sum())
    assert peak == pytest.approx(p.max())
    assert mean_pa == pytest.approx(force / area)
    assert major / minor == pytest.approx(1.0, abs=0.05)  # round: isotropic
    assert major == pytest.approx(a**2 / 5, rel=0.05)  # Hertz profile: ⟨x²⟩ = a²/5


def test_pressure_features_line_patches_orientation() -> None:
    along_x = np.zeros((32, 32))
    along_x[16:18, 4:28] = 0.5
    along_y = along_x.T.copy()
    diag = np.zeros((32, 32))
    idx = np.arange(4, 28)
    diag[idx, idx] = 0.5
    f = pressure_features(np.stack([along_x, along_y, diag]), 0.1)
    ax, ay, ad = f[:, 4]
    assert ax == pytest.approx(0.0, abs=1e-9)
    assert ay == pytest.approx(-math.pi / 2, abs=1e-9)  # angles live in [-π/2, π/2)
    assert ad == pytest.approx(math.pi / 4, abs=1e-9)
    assert np.all((f[:, 4] >= -math.pi / 2) & (f[:, 4] < math.pi / 2))
    assert f[0, 5] / f[0, 6] > 20  # long thin line: major ≫ minor
    assert f[0, 6] == pytest.approx(TAXEL_PITCH_M**2 / 4)  # two rows, ±pitch/2
    assert f[0, 3] == pytest.approx((C[16] + C[17]) / 2)


def test_pressure_features_no_contact_is_finite_zero() -> None:
    rng = np.random.default_rng(1)
    maps = np.zeros((3, 2, 32, 32))
    maps[1] = rng.uniform(-0.05, 0.05, size=(2, 32, 32))  # noise below the threshold
    f = pressure_features(maps, 0.1)
    assert f.shape == (3, 2, 9)
    assert np.all(np.isfinite(f)) and np.all(f == 0.0)
    with pytest.raises(ValueError, match="32, 32"):
        pressure_features(np.zeros((2, 16, 16)), 0.1)


# ---------------------------------------------------------------------------------------------
# TactileFeatureExtractor


@dataclass
class Scenario:
    """A synthetic grasp: both pads touch a metal part that slides at speed v over a texture."""

    tone_hz: float = 120.0  # v/λ, e.g. 0.06 m/s over a 0.5 mm period
    contact_from_tick: int = 10
    temp_contact_c: float = 23.0  # metal
    noise: float = 1.0  # scales every channel's noise


def _frames(
    n: int, sc: Scenario, n_pads: int = 2, k: int = 10, seed: int = 0
) -> list[TactileFrame]:
    rng = np.random.default_rng(seed)
    frames = []
    temp = np.full(n_pads, 33.0)
    for tick in range(n):
        t = (tick + 1) * 0.01
        t_fast = np.asarray(t - 1e-3 * np.arange(k)[::-1], dtype=np.float64)
        touching = tick >= sc.contact_from_tick
        pr = np.zeros((n_pads, 32, 32))
        film = np.zeros((n_pads, k))
        vib = np.zeros((n_pads, k))
        if touching:
            pr[:] = _hertz_patch(1.0e-3, -0.5e-3, 3.0e-3, peak=0.6)
            film[:] = 6.0
            vib[:] = 0.2 * np.sin(2 * np.pi * sc.tone_hz * t_fast)
            temp += (sc.temp_contact_c - temp) * (1 - math.exp(-0.01 / 0.05))
        pr += sc.noise * rng.normal(0.0, 0.02, pr.shape)
        film += sc.noise * rng.normal(0.0, 0.1, film.shape)
        vib += sc.noise * rng.normal(0.0, 0.03, vib.shape)
        temp_meas = temp + sc.noise * rng.normal(0.0, 0.2, n_pads)
        slip = 0.3 if touching else 0.0
        on = np.full(n_pads, touching)
        force = np.where(on, 6.0, 0.0)
        frames.append(
            TactileFrame(
                t_s=t,
                pressure=pr,
                voltage=0.01 * pr,
                t_pressure_s=t,
                film=film,
                vibration=vib,
                t_film_s=t_fast,
                temperature=temp_meas,
                t_temperature_s=t,
                slip=slip,
                slip_trace=np.full(k, slip),
                truth=ContactTruth(
                    normal_force_trace_n=np.repeat(force[:, None], k, axis=1),
                    slip_speed_trace_m_s=np.repeat(np.where(on, 0.06, 0.0)[:, None], k, axis=1),
                ),
            )
        )
    return frames


def _run(ex: TactileFeatureExtractor, frames: list[TactileFrame]) -> list[ModalFeatures]:
    return [ex.update(f) for f in frames]


def test_extractor_dims_documented_and_stable() -> None:
    dims = TactileFeatureExtractor.dims(FeatureConfig(), n_pads=2)
    assert dims == {"pressure": 50, "texture": 35, "temperature": 18}
    names = TactileFeatureExtractor.feature_names(FeatureConfig(), 2)
    assert {m: len(v) for m, v in names.items()} == dims
    assert all(len(set(v)) == len(v) for v in names.values())
    assert TactileFeatureExtractor.dims(FeatureConfig(), 1) == {
        "pressure": 25,
        "texture": 21,
        "temperature": 9,
    }
    ex = TactileFeatureExtractor(FeatureConfig(), n_pads=2)
    feats = _run(ex, _frames(50, Scenario()))
    for mf in feats:
        assert mf.dims == dims
        vec = mf.as_vector()
        assert vec.dtype == np.float32 and vec.shape == (sum(dims.values()),)
        assert np.all(np.isfinite(vec))
    sl = modality_slices(dims)
    np.testing.assert_array_equal(feats[-1].as_vector()[sl["texture"]], feats[-1].texture)


def test_extractor_values_track_the_scenario() -> None:
    sc = Scenario()
    frames = _frames(50, sc)
    # The synthetic taxel noise (0.02 N) needs a contact threshold above it.
    cfg = FeatureConfig(contact_threshold_n=0.1)
    ex = TactileFeatureExtractor(cfg)
    feats = _run(ex, frames)
    names = TactileFeatureExtractor.feature_names()
    get = {m: dict(zip(names[m], getattr(feats[-1], m).tolist(), strict=True)) for m in MODALITIES}
    p_ref = pressure_features(frames[-1].pressure, cfg.contact_threshold_n)
    for i in range(2):
        assert get["pressure"][f"pad{i}.force_n"] == pytest.approx(p_ref[i, 0], rel=1e-6)
        assert get["pressure"][f"pad{i}.cx_mm"] == pytest.approx(1.0, abs=0.1)
        assert get["pressure"][f"pad{i}.cy_mm"] == pytest.approx(-0.5, abs=0.1)
        assert get["pressure"][f"pad{i}.area_cm2"] == pytest.approx(math.pi * 0.3**2, rel=0.15)
        assert get["pressure"][f"pad{i}.film.mean"] == pytest.approx(6.0, abs=0.1)
        assert get["texture"][f"pad{i}.vib.freq_100hz"] == pytest.approx(1.2, rel=0.02)
        assert get["texture"][f"pad{i}.vib.tonality"] > 0.5
        assert get["texture"][f"pad{i}.vib.band100_200hz"] == max(
            get["texture"][f"pad{i}.vib.band{b}"]
            for b in ("0_20hz", "20_50hz", "50_100hz", "100_200hz", "200_500hz")
        )
        assert get["temperature"][f"pad{i}.temp_c"] == pytest.approx(23.0, abs=0.5)
        assert get["temperature"][f"pad{i}.drop_k"] == pytest.approx(10.0, abs=0.5)
    assert get["texture"]["slip.latest"] == pytest.approx(0.3)
    # Before contact: no geometry, no tone; the pad at its 33 °C baseline.
    early = feats[5]
    pre = dict(zip(names["pressure"], early.pressure.tolist(), strict=True))
    tex = dict(zip(names["texture"], early.texture.tolist(), strict=True))
    tem = dict(zip(names["temperature"], early.temperature.tolist(), strict=True))
    assert pre["pad0.force_n"] == 0.0 and pre["pad0.area_cm2"] == 0.0
    assert tex["pad0.vib.rms"] < 0.05
    assert tem["pad0.drop_k"] == pytest.approx(0.0, abs=0.5)
    # While cooling, the temperature slope is negative.
    cooling = dict(zip(names["temperature"], feats[14].temperature.tolist(), strict=True))
    assert cooling["pad0.slope"] < -1.0


def test_extractor_reset_reproduces_and_first_frame_is_padded() -> None:
    frames = _frames(30, Scenario(contact_from_tick=0))
    ex = TactileFeatureExtractor()
    a = [f.as_vector() for f in _run(ex, frames)]
    ex.reset()
    assert ex.n_updates == 0
    b = [f.as_vector() for f in _run(ex, frames)]
    np.testing.assert_array_equal(np.stack(a), np.stack(b))
    assert np.all(np.isfinite(a[0]))


def test_extractor_modality_subsets() -> None:
    frames = _frames(25, Scenario())
    for mods in (("pressure",), ("texture", "temperature"), ("temperature",)):
        cfg = FeatureConfig(modalities=mods)
        dims = TactileFeatureExtractor.dims(cfg, 2)
        full = TactileFeatureExtractor.dims(FeatureConfig(), 2)
        assert dims == {m: (full[m] if m in mods else 0) for m in MODALITIES}
        out = _run(TactileFeatureExtractor(cfg, 2), frames)[-1]
        assert out.dims == dims
        assert out.as_vector().shape == (sum(dims.values()),)
    # Enabled modalities do not depend on which others are enabled.
    full_out = _run(TactileFeatureExtractor(), frames)[-1]
    sub_out = _run(TactileFeatureExtractor(FeatureConfig(modalities=("texture",))), frames)[-1]
    np.testing.assert_array_equal(full_out.texture, sub_out.texture)


def test_extractor_rejects_mismatched_frames() -> None:
    ex = TactileFeatureExtractor(n_pads=2)
    with pytest.raises(ValueError, match="pressure"):
        ex.update(_frames(1, Scenario(), n_pads=1)[0])
    with pytest.raises(ValueError, match="film"):
        ex.update(_frames(1, Scenario(), k=5)[0])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("window_ticks", 1),
        ("samples_per_tick", 0),
        ("filter_order", 0),
        ("tick_rate_hz", -100.0),
        ("force_cutoff_hz", 50.0),  # Nyquist of 100 Hz
        ("temperature_cutoff_hz", 0.0),
        ("vibration_cutoff_hz", 600.0),
        ("film_cutoff_hz", float("nan")),
        ("bands_hz", ((0.0, 20.0), (200.0, 600.0))),
        ("bands_hz", ((50.0, 20.0),)),
        ("bands_hz", ((50.0, 52.0),)),  # no 5 Hz bin inside
        ("bands_hz", ()),
        ("contact_threshold_n", -0.1),
        ("energy_ref_n2", 0.0),
        ("rate_unit_s", 0.0),
        ("baseline_temperature_c", float("inf")),
        ("min_frequency_hz", 600.0),
        ("modalities", ()),
        ("modalities", ("pressure", "smell")),
        ("modalities", ("pressure", "pressure")),
    ],
)
def test_feature_config_rejects_bad_values(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        FeatureConfig(**{field: value})  # type: ignore[arg-type]


def test_feature_config_accepts_lists() -> None:
    cfg = FeatureConfig(bands_hz=[[0, 50], [50, 500]], modalities=["texture"])  # type: ignore[arg-type]
    assert cfg.bands_hz == ((0, 50), (50, 500)) and cfg.modalities == ("texture",)
    assert TactileFeatureExtractor.dims(cfg)["texture"] == 2 * (9 + 2) + 7


def test_features_do_not_import_the_simulator() -> None:
    code = (
        "import sys, tdhl.features\n"
        "bad = [m for m in sys.modules if m == 'pybullet' or m.startswith('pybullet_')]\n"
        "sim = sorted(m for m in sys.modules if m.startswith('tdhl.sim'))\n"
        "print(bad, sim)\n"
        "assert not bad, bad\n"
        # tdhl.sensors.grid takes the pad size from the numpy-only constants module tdhl.sim.ur5e
        "assert set(sim) <= {'tdhl.sim', 'tdhl.sim.ur5e'}, sim\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr


# ---------------------------------------------------------------------------------------------
# fusion.py

DIMS = {"pressure": 7, "texture": 5, "temperature": 3}


def _inputs(batch: int, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {m: torch.randn(batch, n, generator=g) for m, n in DIMS.items()}


def test_attention_fusion_alpha_and_eq2() -> None:
    torch.manual_seed(0)
    fus = AttentionFusion(DIMS, d_model=8)
    x = _inputs(4)
    out = fus(x)
    assert out.shape == (4, 8)
    alpha = fus.last_alpha
    assert alpha is not None and alpha.shape == (4, 3)
    assert not alpha.requires_grad
    torch.testing.assert_close(alpha.sum(dim=1), torch.ones(4))
    assert bool((alpha > 0).all())
    # eq. 2 by hand: F_i = W_i x_i + b_i; α = softmax(w_iᵀ F_i); F̃ = Σ α_i F_i
    f = [fus.proj[m](x[m]) for m in MODALITIES]
    s = torch.stack([(fi * fus.w[m][0]).sum(-1) for fi, m in zip(f, MODALITIES, strict=True)], 1)
    a = torch.softmax(s, dim=1)
    torch.testing.assert_close(alpha, a.detach())
    torch.testing.assert_close(out, sum(a[:, i : i + 1] * f[i] for i in range(3)))


def test_attention_fusion_single_modal() -> None:
    torch.manual_seed(0)
    fus = AttentionFusion(DIMS, d_model=8, single_modal=True)
    assert fus.modalities == ("pressure",)
    x = _inputs(5)
    out = fus(x)
    assert fus.last_alpha is not None
    assert torch.equal(fus.last_alpha, torch.ones(5, 1))
    torch.testing.assert_close(out, fus.proj["pressure"](x["pressure"]))
    only = AttentionFusion({"pressure": 7, "texture": 0}, d_model=4)  # size-0 modality: unused
    only({"pressure": x["pressure"]})
    assert only.last_alpha is not None and torch.equal(only.last_alpha, torch.ones(5, 1))
    sub = AttentionFusion({"texture": 5, "temperature": 3}, d_model=4)
    sub({"texture": x["texture"], "temperature": x["temperature"]})
    assert sub.last_alpha is not None and sub.last_alpha.shape == (5, 2)
    with pytest.raises(ValueError, match="pressure"):
        AttentionFusion({"texture": 5}, d_model=4, single_modal=True)


def test_xavier_initialisation() -> None:
    torch.manual_seed(1)
    fus = AttentionFusion(DIMS, d_model=16)
    for m, n in DIMS.items():
        lin = fus.proj[m]
        assert isinstance(lin, torch.nn.Linear)
        assert torch.equal(lin.bias, torch.zeros(16))
        bound = math.sqrt(6.0 / (n + 16))
        weight = lin.weight.detach()
        assert float(weight.abs().max()) <= bound
        assert float(weight.std()) > 0.2 * bound  # not all equal, not the tiny default
        w = fus.w[m].detach()
        assert w.shape == (1, 16) and float(w.std()) > 0
        assert float(w.abs().max()) <= math.sqrt(6.0 / 17)
    enc = TemporalEncoder(7, 8, hidden_size=12)
    assert torch.equal(enc.proj.bias, torch.zeros(8))
    lstm = dict(enc.lstm.named_parameters())
    assert all(torch.equal(b, torch.zeros_like(b)) for n, b in lstm.items() if "bias" in n)
    assert float(lstm["weight_ih_l0"].detach().std()) > 0


def test_gradients_reach_the_attention_vectors() -> None:
    torch.manual_seed(2)
    fus = AttentionFusion(DIMS, d_model=8)
    x = _inputs(6)
    target = torch.randn(6, 8)
    ((fus(x) - target) ** 2).mean().backward()
    for m in MODALITIES:
        g = fus.w[m].grad
        assert g is not None and bool(torch.isfinite(g).all()) and float(g.abs().sum()) > 0
        assert fus.proj[m].weight.grad is not None


def test_tactile_encoder_shapes_determinism_and_inputs() -> None:
    dims = TactileFeatureExtractor.dims()
    seqs = {m: torch.randn(3, 20, n) for m, n in dims.items()}
    flat = torch.cat([seqs[m] for m in MODALITIES], dim=-1)
    torch.manual_seed(7)
    enc = TactileEncoder(dims, d_model=16, hidden_size=24)
    out = enc(seqs)
    assert out.shape == (3, 16)
    assert enc.last_alpha is not None and enc.last_alpha.shape == (3, 3)
    torch.testing.assert_close(enc.last_alpha.sum(1), torch.ones(3))
    torch.testing.assert_close(enc(flat), out)  # concatenated as_vector layout ≡ dict
    torch.manual_seed(7)
    again = TactileEncoder(dims, d_model=16, hidden_size=24)
    assert torch.equal(again(seqs), out)
    torch.manual_seed(8)
    other = TactileEncoder(dims, d_model=16, hidden_size=24)
    assert not torch.equal(other(seqs), out)
    single = TactileEncoder(dims, d_model=16, single_modal=True)
    assert single(flat).shape == (3, 16)
    assert single.last_alpha is not None and torch.equal(single.last_alpha, torch.ones(3, 1))
    parts = split_modalities(flat, dims)
    assert all(torch.equal(parts[m], seqs[m]) for m in MODALITIES)
    with pytest.raises(ValueError, match="last dim"):
        enc(flat[..., :-1])


def test_temporal_encoder_uses_the_sequence() -> None:
    torch.manual_seed(3)
    enc = TemporalEncoder(4, 6)
    x = torch.randn(2, 10, 4)
    y = enc(x)
    assert y.shape == (2, 6)
    x2 = x.clone()
    x2[:, 0] += 1.0  # an early tick changes the final state
    assert not torch.allclose(enc(x2), y)
    assert enc(x[:, 0]).shape == (2, 6)  # a single tick (batch, in_dim)


def test_compiled_time_features_match_the_numpy_reference() -> None:
    from tdhl.features.signal import time_features, time_features_reference

    rng = np.random.default_rng(3)
    for shape in [(7,), (3, 50), (2, 4, 200), (5, 1)]:
        x = rng.normal(1.0, 2.0, shape)
        np.testing.assert_allclose(
            time_features(x, 0.001), time_features_reference(x, 0.001), rtol=1e-12, atol=1e-12
        )


def test_compiled_rfft_matches_numpy() -> None:
    from tdhl.features.signal import compiled_rfft, rfft_plan

    rng = np.random.default_rng(4)
    # Even and odd lengths, every unrolled radix (2, 3, 4, 5), a prime (generic radix), n < 4.
    for n in (1, 2, 3, 4, 6, 8, 15, 35, 49, 97, 120, 194, 200, 256):
        x = rng.normal(3.0, 1.0, (3, n))
        ref = np.fft.rfft(x, axis=-1)
        np.testing.assert_allclose(compiled_rfft(x), ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    assert rfft_plan(200)[0].tolist() == [4, 5, 5]  # 200 real samples = 100 complex


def test_compiled_extractor_matches_the_numpy_reference() -> None:
    """The compiled tick (one kernel call) against the step-by-step numpy reference, frame by
    frame over seeded synthetic grasps: float64 vectors within 1e-9 relative (1e-12 absolute
    for entries that are rounding noise, e.g. the band energy of a constant signal), through a
    reset, for several configurations (odd window, one and three pads, modality subsets)."""
    from tdhl.features.modalities import ReferenceFeatureExtractor

    odd = FeatureConfig(
        window_ticks=7,
        samples_per_tick=5,  # a 35-sample window: the odd-length FFT path
        filter_order=3,
        film_cutoff_hz=150.0,
        vibration_cutoff_hz=200.0,
        bands_hz=((0.0, 60.0), (60.0, 250.0)),
        min_frequency_hz=20.0,
    )
    cases = [
        (FeatureConfig(), 2, Scenario(), 10),
        (FeatureConfig(contact_threshold_n=0.1), 2, Scenario(noise=0.3, contact_from_tick=0), 10),
        (odd, 1, Scenario(tone_hz=90.0), 5),
        (FeatureConfig(modalities=("texture", "temperature")), 2, Scenario(noise=2.0), 10),
        (FeatureConfig(modalities=("temperature",)), 3, Scenario(), 10),
    ]
    for cfg, n_pads, sc, k in cases:
        frames = _frames(60, sc, n_pads=n_pads, k=k, seed=5)
        fast = TactileFeatureExtractor(cfg, n_pads)
        ref = ReferenceFeatureExtractor(cfg, n_pads)
        for _ in range(2):
            for tick, frame in enumerate(frames):
                got = fast._compute(frame).copy()
                want = ref._compute(frame)
                np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12, err_msg=f"{tick}")
            fast.reset()
            ref.reset()
        # The public path: same layout, float32.
        a, b = _run(fast, frames)[-1], _run(ref, frames)[-1]
        assert a.dims == b.dims == TactileFeatureExtractor.dims(cfg, n_pads)
        for m in MODALITIES:
            assert getattr(a, m).dtype == np.float32
            np.testing.assert_allclose(getattr(a, m), getattr(b, m), rtol=1e-6, atol=1e-9)
