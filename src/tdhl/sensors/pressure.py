"""32×32 pressure arrays (FESTO-SMC-like): contact geometry → taxel forces → voltages (eq. 8).

Physics of the field. The pad's face carries a thin elastic layer; a touching surface whose gap
to the face at taxel ij is g_ij indents the layer by (δ − g_ij)⁺, where δ is the body's approach.
A Winkler (bed-of-springs) layer turns that into taxel forces f_ij = k_A·A·(δ − g_ij)⁺, with k_A
the per-area stiffness of the layer in series with the object's own. δ is solved so the taxel
forces sum to the PyBullet contact normal force on that pad from that body — the field's *shape*
comes from geometry and stiffness, its *total* from the physics engine. This makes a sphere a
round patch whose area grows like √F, a box edge a line, a face a uniform square.

The numpy functions here are the model's reference implementation; the suite runs the same model
in compiled loops (``_kernels.py``) and the tests check one against the other.

The material's micro-texture modulates the field with its spatial period, averaged over the
taxel's width (a 0.3 mm texture is invisible to 0.625 mm taxels; it is felt by vibration). Then
the corruption chain: crosstalk → dead taxels → noise (SNR) →
voltage V = V_sat(1 − e^(−f/(k_ij F0))) → ADC quantisation → back to newtons with the shipped
calibration table k̂_ij (eq. 8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdhl.arrays import Array
from tdhl.sensors.grid import TAXEL_AREA_M2, TAXEL_PITCH_M


@dataclass(frozen=True)
class PressureConfig:
    """Settings of the pressure arrays."""

    rate_hz: float = 100.0
    """Array sample rate (Hz); must divide the physics rate."""
    layer_modulus_pa: float = 1.0e6
    """Young's modulus of the pad's silicone skin (Pa)."""
    layer_thickness_m: float = 0.002
    """Thickness of the elastic layer (m); with the modulus it sets the Winkler stiffness E/h."""
    object_stiffness_area_m2: float = 1.0e-4
    """Area over which a catalog ``stiffness`` (N/m) acts, to make it a per-area stiffness."""
    saturation_force_n: float = 5.0
    """F0 of eq. 8: taxel force at which the output reaches 63 % of V_sat (before k_ij)."""
    v_sat: float = 3.3
    """Saturation voltage of a taxel (V)."""
    adc_bits: int = 16
    """ADC resolution; with F0 the force step is 0.08 mN at zero load and reaches the FESTO
    spec's 0.1 N at ~36 N per taxel (see :meth:`rated_taxel_force_n`)."""
    crosstalk: float = 0.01
    """Fraction of a taxel's force that leaks to each of its 4 neighbours."""
    dead_taxel_fraction: float = 0.0
    """Fraction of taxels that read zero (drawn once per suite from its seed)."""
    texture_depth: float = 0.5
    """Maximal relative pressure modulation by a material's micro-texture."""
    texture_roughness_ref_um: float = 10.0
    """Ra at which the texture modulation reaches half of ``texture_depth``."""
    noise_tau_s: float = 0.5
    """Time constant of the running signal power that sets the noise level."""
    noise_floor_n: float = 0.0001
    """Absolute noise floor per taxel (N)."""

    def __post_init__(self) -> None:
        for name in (
            "rate_hz",
            "layer_modulus_pa",
            "layer_thickness_m",
            "object_stiffness_area_m2",
            "saturation_force_n",
            "v_sat",
            "noise_tau_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"PressureConfig.{name} must be positive, got {value}")
        if not 4 <= self.adc_bits <= 24:
            raise ValueError(f"PressureConfig.adc_bits must be in [4, 24], got {self.adc_bits}")
        if not 0 <= self.crosstalk < 0.2:
            raise ValueError(f"PressureConfig.crosstalk must be in [0, 0.2), got {self.crosstalk}")
        if not 0 <= self.dead_taxel_fraction < 1:
            raise ValueError(
                "PressureConfig.dead_taxel_fraction must be in [0, 1), "
                f"got {self.dead_taxel_fraction}"
            )
        if not 0 <= self.texture_depth < 1:
            raise ValueError(
                f"PressureConfig.texture_depth must be in [0, 1), got {self.texture_depth}"
            )

    @property
    def layer_stiffness_pa_per_m(self) -> float:
        """Winkler stiffness of the pad layer, E/h (N/m³)."""
        return self.layer_modulus_pa / self.layer_thickness_m

    @property
    def finest_resolution_n(self) -> float:
        """Force step (N) of one ADC count at zero force (the finest resolution)."""
        return float(self.saturation_force_n / 2**self.adc_bits)

    def rated_taxel_force_n(self, resolution_n: float = 0.1) -> float:
        """Largest taxel force (N) at which one ADC count is still ≤ ``resolution_n``."""
        return self.saturation_force_n * math.log(
            resolution_n * 2**self.adc_bits / self.saturation_force_n
        )


# A fixed direction in the object's frame along which the texture's ridges advance.
TEXTURE_DIR = np.array([1.0, 0.61803, 0.38197]) / np.linalg.norm([1.0, 0.61803, 0.38197])


def contact_stiffness_pa_per_m(config: PressureConfig, object_stiffness_n_m: float | None) -> float:
    """Per-area stiffness of pad layer and object in series (N/m³)."""
    k_pad = config.layer_stiffness_pa_per_m
    if object_stiffness_n_m is None or object_stiffness_n_m <= 0:
        return k_pad
    k_obj = object_stiffness_n_m / config.object_stiffness_area_m2
    return 1.0 / (1.0 / k_pad + 1.0 / k_obj)


def winkler_field(gap_m: Array, force_n: float, stiffness_pa_per_m: float) -> Array:
    """Taxel forces (N) of an elastic bed pressed by a surface with taxel gaps ``gap_m``.

    Solves Σ k·A·(δ − g)⁺ = F for δ (piecewise linear and increasing in δ) and returns the field;
    it sums to ``force_n`` exactly. Non-finite gaps (no surface) never carry force.
    """
    if force_n <= 0:
        return np.zeros_like(gap_m)
    kA = stiffness_pa_per_m * TAXEL_AREA_M2
    g_min = float(np.min(gap_m))
    if not math.isfinite(g_min):
        return np.zeros_like(gap_m)
    # δ can be no larger than if the single closest taxel carried everything.
    cand = gap_m[gap_m < g_min + force_n / kA]
    g = np.sort(cand, axis=None)
    m = np.arange(1, g.size + 1)
    delta_m = (force_n / kA + np.cumsum(g)) / m
    nxt = np.empty_like(g)
    nxt[:-1] = g[1:]
    nxt[-1] = np.inf
    # The active set is the smallest m whose δ does not reach the next taxel's gap.
    delta = float(delta_m[int(np.argmax(delta_m <= nxt))])
    return np.maximum(delta - gap_m, 0.0) * kA


def texture_depth(period_mm: float, roughness_um: float, config: PressureConfig) -> float:
    """Relative modulation depth a taxel sees of a material's micro-texture."""
    if period_mm <= 0 or config.texture_depth == 0:
        return 0.0
    depth = config.texture_depth * roughness_um / (roughness_um + config.texture_roughness_ref_um)
    # A taxel of width w integrates the texture: the cosine's amplitude shrinks by sinc(w / λ).
    return depth * abs(float(np.sinc(TAXEL_PITCH_M / (period_mm * 1e-3))))


def apply_crosstalk(field: Array, c: float) -> Array:
    """Leak fraction ``c`` of each taxel to each of its 4 neighbours (edges lose theirs)."""
    if c == 0:
        return field
    out = field * (1 - 4 * c)
    out[..., 1:, :] += c * field[..., :-1, :]
    out[..., :-1, :] += c * field[..., 1:, :]
    out[..., :, 1:] += c * field[..., :, :-1]
    out[..., :, :-1] += c * field[..., :, 1:]
    return out


def force_to_voltage(force_n: Array, k: Array, config: PressureConfig) -> Array:
    """Eq. 8, V_ij = V_sat (1 − exp(−f_ij / (k_ij F0))); odd-extended for (noisy) negative f."""
    f0 = k * config.saturation_force_n
    return config.v_sat * np.sign(force_n) * -np.expm1(-np.abs(force_n) / f0)


def voltage_to_force(volt: Array, k: Array, config: PressureConfig) -> Array:
    """Inverse of :func:`force_to_voltage` with a calibration table ``k`` (N)."""
    f0 = k * config.saturation_force_n
    frac = np.clip(np.abs(volt) / config.v_sat, 0.0, 1.0 - 0.5 / 2**config.adc_bits)
    return np.sign(volt) * -f0 * np.log1p(-frac)


def adc(volt: Array, config: PressureConfig) -> Array:
    """Quantise voltages to the ADC's counts (clipped to ±V_sat)."""
    step = config.v_sat / 2**config.adc_bits
    return np.asarray(np.clip(np.round(volt / step) * step, -config.v_sat, config.v_sat))
