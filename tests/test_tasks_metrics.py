"""Episode metrics (docs/design.md §5.6) and the multi-level reward (eq. 6, §7.1)."""

from __future__ import annotations

import numpy as np
import pytest

from tdhl.tasks.metrics import SENSOR_POWER_W, MetricsRecorder, quality_score
from tdhl.tasks.reward import ASSEMBLY_WEIGHTS, GRASP_WEIGHTS, RewardWeights, multi_level_reward


def test_energy_integrates_mechanical_power_plus_sensor_power() -> None:
    rec = MetricsRecorder(dt_s=0.01)
    tau = np.array([10.0, -20.0, 5.0, 0.0, 1.0, 0.0])
    qd = np.array([0.5, 0.5, -2.0, 3.0, 0.0, 0.0])
    for _ in range(200):  # 2 s
        rec.tick(tau, qd, grip_force_n=0.0, contact_force_n=0.0, transporting=False,
                 slipping=False)  # fmt: skip
    m = rec.finish(success=True, reason="ok", error_m=0.0, tolerance_m=0.02)
    mech_w = 10 * 0.5 + 20 * 0.5 + 5 * 2.0  # |τω| summed: braking joints cost energy too
    assert m.time_s == pytest.approx(2.0)
    assert m.energy_j == pytest.approx(mech_w * 2.0 + SENSOR_POWER_W * 2.0)


def test_grip_std_only_during_transport_slip_events_and_peak() -> None:
    rec = MetricsRecorder(dt_s=0.01)
    zeros = np.zeros(6)
    rng = np.random.default_rng(0)
    slips = [False, True, True, False, False, True, False]
    for i in range(300):
        transporting = 100 <= i < 200
        grip = 40.0 + (rng.normal(0, 0.3) if transporting else rng.normal(0, 10))
        slipping = slips[i] if i < len(slips) else False
        rec.tick(zeros, zeros, grip_force_n=grip, contact_force_n=float(i % 50),
                 transporting=transporting, slipping=slipping)  # fmt: skip
    m = rec.finish(success=True, reason="ok", error_m=0.005, tolerance_m=0.02)
    assert m.grip_force_std_n == pytest.approx(0.3, rel=0.2)
    assert m.slip_events == 2
    assert m.peak_force_n == 49.0
    assert 0.0 <= m.quality <= 10.0


def test_quality_score_is_bounded_and_orders_outcomes() -> None:
    kw = {"grip_force_std_n": 0.2, "slip_events": 0, "tolerance_m": 0.02, "accel_rms_rad_s2": 1}
    perfect = quality_score(success=True, grip_force_std_n=0.0, slip_events=0, error_m=0.0,
                            tolerance_m=0.02, accel_rms_rad_s2=0.0)  # fmt: skip
    assert perfect == pytest.approx(10.0)
    good = quality_score(success=True, error_m=0.002, **kw)  # type: ignore[arg-type]
    sloppy = quality_score(success=True, error_m=0.015, **kw)  # type: ignore[arg-type]
    failed = quality_score(success=False, error_m=0.002, **kw)  # type: ignore[arg-type]
    assert 10.0 > good > sloppy > failed >= 0.0
    slippy = quality_score(success=True, error_m=0.002, grip_force_std_n=0.2, slip_events=3,
                           tolerance_m=0.02, accel_rms_rad_s2=1.0)  # fmt: skip
    assert slippy < good
    with pytest.raises(ValueError, match="tolerance"):
        quality_score(success=True, error_m=0.0, grip_force_std_n=0.0, slip_events=0,
                      tolerance_m=0.0, accel_rms_rad_s2=0.0)  # fmt: skip


@pytest.mark.parametrize(
    ("tau", "qd"),
    [
        (np.full(6, np.nan), np.zeros(6)),
        (np.array([np.inf, 0, 0, 0, 0, 0]), np.zeros(6)),  # inf * 0: NaN power
        (np.zeros(6), np.array([0, 0, -np.inf, 0, 0, 0])),
        (np.ones(6), np.array([0, 0, 0, np.nan, 0, 0])),
        (np.zeros(6), np.zeros(5)),  # shapes differ
    ],
)
def test_recorder_rejects_non_finite_input(tau: np.ndarray, qd: np.ndarray) -> None:
    rec = MetricsRecorder(dt_s=0.01)
    with pytest.raises(ValueError, match="finite"):
        rec.tick(tau, qd, grip_force_n=0.0, contact_force_n=0.0,
                 transporting=False, slipping=False)  # fmt: skip
    assert rec.time_s == 0.0  # nothing was recorded
    with pytest.raises(ValueError, match="dt_s"):
        MetricsRecorder(dt_s=0.0)


def test_eq6_weights_and_slip_penalty() -> None:
    assert (GRASP_WEIGHTS.high, GRASP_WEIGHTS.low, GRASP_WEIGHTS.state) == (0.5, 0.3, 0.2)
    assert (ASSEMBLY_WEIGHTS.high, ASSEMBLY_WEIGHTS.low, ASSEMBLY_WEIGHTS.state) == (0.4, 0.4, 0.2)
    assert GRASP_WEIGHTS.slip_excess_n(0.1) == 0.0
    assert GRASP_WEIGHTS.slip_excess_n(1.2) == pytest.approx(1.2 - 0.2)
    r = multi_level_reward(1.0, -0.5, 2.0, GRASP_WEIGHTS.slip_excess_n(0.1), GRASP_WEIGHTS)
    assert r.total == pytest.approx(0.5 * 1.0 + 0.3 * -0.5 + 0.2 * 2.0) and r.slip == 0.0
    # the excess is taken as given: tau is subtracted once, by slip_excess_n, not again here
    slipping = multi_level_reward(1.0, -0.5, 2.0, slip_excess_n=1.0, weights=GRASP_WEIGHTS)
    assert slipping.slip == pytest.approx(1.0)
    assert slipping.total == pytest.approx(r.total - 1.0)
    with pytest.raises(ValueError, match="slip_excess_n"):
        multi_level_reward(1.0, 0.0, 0.0, -0.1, GRASP_WEIGHTS)
    with pytest.raises(ValueError, match="sum to 1"):
        RewardWeights(0.5, 0.5, 0.5)
    with pytest.raises(ValueError, match="slip_penalty"):
        RewardWeights(slip_penalty=-1.0)
    with pytest.raises(ValueError, match="finite"):
        multi_level_reward(float("nan"), 0.0, 0.0, 0.0, GRASP_WEIGHTS)
