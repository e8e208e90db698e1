"""Backlash from reversals: the detector against the physical simulator's truth."""

import numpy as np
import pytest

from shimcast.core import reversals as rv
from shimcast.sim.encoders import drive_response, simulate_drive

RATIO = 60.0
STIFFNESS = 2.0e5  # N·m/deg, the simulator's default
FRICTION = 100.0  # N·m
TORQUE_PER_AMP = 45.0  # N·m per A
WINDUP = 2 * FRICTION / STIFFNESS  # 0.001°: friction wind-up flips at every reversal
CORRECTION = {"stiffness_nm_per_deg": STIFFNESS, "torque_per_amp_nm": TORQUE_PER_AMP}


def _columns(sim):
    return (
        sim["t_s"],
        sim["commanded_deg"],
        sim["actual_deg"],
        sim["motor_deg"],
        RATIO,
        sim["current_a"],
    )


@pytest.fixture(scope="module")
def worn_day():
    # 24 h at 10 Hz of mixed motion, backlash 0.004° (the spec's default limit is 0.005°)
    return simulate_drive(seed=11, duration_s=86_400, sample_rate_hz=10, backlash_deg=0.004)


@pytest.fixture(scope="module")
def tight_day():
    return simulate_drive(seed=12, duration_s=86_400, sample_rate_hz=10, backlash_deg=0.0)


def test_day_of_mixed_motion_recovers_backlash_within_10_percent(worn_day):
    readings = rv.reversal_readings(*_columns(worn_day), window_s=3600, **CORRECTION)
    assert len(readings) >= 12
    values = np.array([r.backlash_deg for r in readings])
    assert np.all(np.abs(values - 0.004) < 0.1 * 0.004)
    assert np.median(values) == pytest.approx(0.004, rel=0.03)
    assert all(r.n_reversals >= 5 and r.spread_deg < 0.0005 for r in readings)
    hours = [int(r.t_s // 3600) for r in readings]
    assert hours == sorted(set(hours))


def test_without_current_correction_it_measures_lost_motion_not_backlash(worn_day):
    found = rv.detect_reversals(*_columns(worn_day))
    lost = np.median(found.jump_deg[found.accepted])
    # lost motion = b + 2 T_f / k = 0.004 + 0.001; ISO 230-2's reversal value sees the same
    assert lost == pytest.approx(float(worn_day["lost_motion_deg"]), rel=0.03)
    assert lost == pytest.approx(0.004 + WINDUP, rel=0.03)
    np.testing.assert_array_equal(found.backlash_deg, found.jump_deg)
    corrected = rv.detect_reversals(*_columns(worn_day), **CORRECTION)
    assert np.median(corrected.windup_deg[corrected.accepted]) == pytest.approx(WINDUP, rel=0.05)


def test_zero_backlash_is_not_invented(tight_day):
    readings = rv.reversal_readings(*_columns(tight_day), **CORRECTION)
    assert len(readings) >= 12
    assert max(r.backlash_deg for r in readings) < 0.0002
    found = rv.detect_reversals(*_columns(tight_day), **CORRECTION)
    assert abs(np.median(found.backlash_deg[found.accepted])) < 0.0001


def test_zero_backlash_on_a_stiff_drive_without_current():
    # 2 T_f / k = 0.0001° on a 2e6 N·m/deg drive: no current needed to read ~0
    sim = simulate_drive(
        seed=5, duration_s=6 * 3600, sample_rate_hz=10, backlash_deg=0.0, stiffness_nm_per_deg=2e6
    )
    t, c, a, m, ratio, _ = _columns(sim)
    readings = rv.reversal_readings(t, c, a, m, ratio)
    assert readings
    assert max(r.backlash_deg for r in readings) < 0.0005


def _programme(sample_rate_hz, legs, dither_amplitude_deg, speed_deg_s=0.5, travel_deg=5.0):
    """Triangle moves ±travel with a dwell and a 0.5 Hz dither at every end point."""
    dt = 1.0 / sample_rate_hz
    pieces, dither_mask = [], []
    x = 0.0
    for leg in range(legs):
        target = travel_deg if leg % 2 == 0 else 0.0
        steps = int(round(abs(target - x) / speed_deg_s * sample_rate_hz))
        pieces.append(np.linspace(x, target, steps + 1)[1:])
        dither_mask.append(np.zeros(steps, dtype=bool))
        x = target
        pieces.append(np.full(int(5 * sample_rate_hz), x))
        dither_mask.append(np.zeros(int(5 * sample_rate_hz), dtype=bool))
        tau = np.arange(int(20 * sample_rate_hz)) * dt
        pieces.append(x + dither_amplitude_deg * np.sin(2 * np.pi * 0.5 * tau))
        dither_mask.append(np.ones(tau.size, dtype=bool))
    commanded = np.concatenate(pieces)
    t = 1.77e9 + np.arange(commanded.size) * dt
    return t, commanded, np.concatenate(dither_mask)


@pytest.mark.parametrize("hysteresis_deg", [0.001, 0.01])
def test_dithers_smaller_than_the_backlash_are_ignored(hysteresis_deg):
    # dither peak-to-peak 0.003° < backlash 0.004°, above the 0.001° hysteresis
    t, commanded, in_dither = _programme(10, legs=16, dither_amplitude_deg=0.0015)
    sim = drive_response(t, commanded, np.zeros_like(t), seed=1, backlash_deg=0.004)
    found = rv.detect_reversals(*_columns(sim), hysteresis_deg=hysteresis_deg, **CORRECTION)
    dither_turns = in_dither[found.index]
    if hysteresis_deg < 0.003:
        # the dithers are seen as reversals but none is accepted: their travel is too short
        assert np.count_nonzero(dither_turns) > 100
        assert np.all(found.reason[dither_turns] & rv.REJECT_SHORT_TRAVEL)
        assert not np.any(found.accepted[dither_turns])
    else:
        # a hysteresis above the dither merges it into the leg; each end point is one reversal
        # whose approach window lies before the dither
        assert np.count_nonzero(found.accepted) == 15
        assert np.median(found.backlash_deg[found.accepted]) == pytest.approx(0.004, rel=0.05)


@pytest.mark.parametrize(
    ("backlash_deg", "quantum_deg", "tolerance"),
    [(0.00237, 0.0001, 0.05), (0.0047, 0.001, 0.10)],
)
def test_quantisation(backlash_deg, quantum_deg, tolerance):
    # no encoder noise at all: the load encoder only quantises; motion through the window
    # dithers the quantisation error so the medians are not stuck on one step
    sim = simulate_drive(
        seed=21,
        duration_s=12 * 3600,
        sample_rate_hz=10,
        backlash_deg=backlash_deg,
        encoder_quantum_deg=quantum_deg,
        noise_deg=0.0,
        motor_noise_deg=0.0,
    )
    steps = sim["actual_deg"] / quantum_deg
    assert np.all(np.abs(steps - np.round(steps)) < 1e-6)
    found = rv.detect_reversals(*_columns(sim), **CORRECTION)
    estimate = np.median(found.backlash_deg[found.accepted])
    assert estimate == pytest.approx(backlash_deg, rel=tolerance)


def test_reversals_under_load_transients_are_skipped():
    # cutting-torque steps of 40..80 N·m on a soft drive (k = 5e4 N·m/deg): a step between the
    # windows shifts d by up to 80/5e4 = 0.0016°, 20 % of the lost motion 0.004 + 0.004
    sim = simulate_drive(
        seed=3,
        duration_s=6 * 3600,
        sample_rate_hz=10,
        backlash_deg=0.004,
        stiffness_nm_per_deg=5e4,
        transient_rate_per_h=60,
        transient_torque_nm=80,
    )
    truth = float(sim["lost_motion_deg"])
    assert truth == pytest.approx(0.008)
    checked = rv.detect_reversals(*_columns(sim))
    assert np.any(checked.reason & rv.REJECT_CURRENT)
    error = np.abs(checked.jump_deg - truth)
    assert np.count_nonzero(checked.accepted) >= 20
    assert np.max(error[checked.accepted]) < 0.1 * truth
    unchecked = rv.detect_reversals(
        *_columns(sim), max_current_std_a=np.inf, max_current_step_a=np.inf
    )
    assert np.max(error[unchecked.accepted]) > 0.15 * truth


def test_unbalance_holding_one_flank_is_rejected_not_read_as_backlash():
    # a 300 N·m unbalance beats 100 N·m friction beyond |sin θ| > 1/3: there the load stays on
    # one flank through the reversal, the jump is elastic only, and the current does not reverse
    sim = simulate_drive(
        seed=8,
        duration_s=12 * 3600,
        sample_rate_hz=10,
        backlash_deg=0.004,
        unbalance_torque_nm=300.0,
    )
    found = rv.detect_reversals(*_columns(sim), **CORRECTION)
    held = (found.reason & rv.REJECT_NO_FLANK_CHANGE) > 0
    assert np.count_nonzero(held) >= 10
    assert np.all(np.abs(np.sin(np.radians(sim["commanded_deg"][found.index[held]]))) > 0.25)
    assert np.median(found.jump_deg[held]) < 0.002  # no dead band crossed
    assert np.median(found.backlash_deg[found.accepted]) == pytest.approx(0.004, rel=0.05)


def test_acceleration_in_a_window_rejects_the_reversal():
    # a sinusoid keeps accelerating through its reversals (A ω² = 2·(2π·0.05)² ≈ 0.2 °/s²), a
    # triangle wave moves at constant speed through the settled windows
    rate = 10
    t = np.arange(0, 400, 1 / rate)
    sine = 2.0 * np.sin(2 * np.pi * 0.05 * t)
    triangle = 2.0 * (2 * np.abs(((t * 0.05) % 1.0) - 0.5) * 2 - 1)
    for commanded, expect_flag in ((sine, True), (triangle, False)):
        sim = drive_response(t, commanded, np.zeros_like(t), seed=2, backlash_deg=0.004)
        # settle 0.1° keeps the triangle's sampled corner (±2 samples, 0.08°) out of the windows
        found = rv.detect_reversals(*_columns(sim), settle_travel_deg=0.1, max_accel_deg_s2=0.05)
        assert len(found) >= 30
        flagged = (found.reason & rv.REJECT_ACCELERATION) > 0
        assert np.all(flagged) if expect_flag else not np.any(flagged)
        unflagged = rv.detect_reversals(*_columns(sim), settle_travel_deg=0.1)
        assert not np.any(unflagged.reason & rv.REJECT_ACCELERATION)


def test_hysteresis_turns_on_a_noisy_zigzag():
    rng = np.random.default_rng(0)
    corners = np.array([0.0, 1.0, 0.2, 0.9, -0.5])
    legs = zip(corners[:-1], corners[1:], strict=True)
    path = np.concatenate([np.linspace(a, b, 200, endpoint=False) for a, b in legs])
    noisy = path + rng.uniform(-0.004, 0.004, path.size)
    turns, directions = rv.hysteresis_turns(noisy, 0.02)
    np.testing.assert_array_equal(directions, [-1, 1, -1])
    np.testing.assert_allclose(turns, [200, 400, 600], atol=3)
    # noise alone never reverses the direction
    assert rv.hysteresis_turns(rng.uniform(-0.004, 0.004, 5000), 0.01)[0].size == 0


def test_readings_median_spread_and_windows():
    hour = 3600.0
    values = np.array([1.0, 2.0, 3.0, 4.0, 100.0, 5.0, 5.0, 5.0, 5.0, 5.0, 7.0]) * 1e-3
    times = np.array(
        [10, 20, 30, 40, 50, hour + 1, hour + 2, hour + 3, hour + 4, hour + 5, 3 * hour]
    )
    size = values.size
    accepted = np.ones(size, dtype=bool)
    found = rv.ReversalSet(
        index=np.arange(size),
        t_s=times.astype(float),
        direction=np.ones(size, dtype=np.int8),
        jump_deg=values,
        windup_deg=np.zeros(size),
        backlash_deg=values,
        travel_before_deg=np.ones(size),
        travel_after_deg=np.ones(size),
        samples_before=np.full(size, 5),
        samples_after=np.full(size, 5),
        reason=np.zeros(size, dtype=np.uint8),
        accepted=accepted,
    )
    readings = rv.readings_from_reversals(found, window_s=hour, min_reversals=5)
    # hour 0: median(1,2,3,4,100) = 3; |x − 3| = 2,1,0,1,97 → MAD 1 → spread 1.4826
    # hour 1: all 5 → spread 0; hour 3 holds a single reversal → no reading
    assert [r.n_reversals for r in readings] == [5, 5]
    assert readings[0].backlash_deg == pytest.approx(3e-3)
    assert readings[0].spread_deg == pytest.approx(1.4826e-3)
    assert readings[0].t_s == 50.0
    assert readings[1].backlash_deg == pytest.approx(5e-3) and readings[1].spread_deg == 0.0
    by_count = rv.readings_from_reversals(found, per_reversals=4, min_reversals=3)
    assert [r.n_reversals for r in by_count] == [4, 4, 3]
    assert by_count[0].backlash_deg == pytest.approx(2.5e-3)
    rejected = rv.ReversalSet(**{**found.__dict__, "accepted": np.zeros(size, dtype=bool)})
    assert rv.readings_from_reversals(rejected) == []


def test_negative_median_reads_as_zero():
    values = np.array([-2e-5, -1e-5, -1e-5, 0.0, 1e-5])
    size = values.size
    found = rv.ReversalSet(
        index=np.arange(size),
        t_s=np.arange(size, dtype=float),
        direction=np.ones(size, dtype=np.int8),
        jump_deg=values,
        windup_deg=np.zeros(size),
        backlash_deg=values,
        travel_before_deg=np.ones(size),
        travel_after_deg=np.ones(size),
        samples_before=np.full(size, 5),
        samples_after=np.full(size, 5),
        reason=np.zeros(size, dtype=np.uint8),
        accepted=np.ones(size, dtype=bool),
    )
    assert rv.readings_from_reversals(found)[0].backlash_deg == 0.0


def test_input_validation(worn_day):
    t, c, a, m, ratio, current = _columns(worn_day)
    with pytest.raises(ValueError, match="actual_deg"):
        rv.detect_reversals(t, c, a[:-1], m, ratio)
    with pytest.raises(ValueError, match="needs current_a"):
        rv.detect_reversals(t, c, a, m, ratio, **CORRECTION)
    with pytest.raises(ValueError, match="both"):
        rv.detect_reversals(t, c, a, m, ratio, current, stiffness_nm_per_deg=STIFFNESS)
    with pytest.raises(ValueError, match="hysteresis_deg"):
        rv.detect_reversals(t, c, a, m, ratio, hysteresis_deg=0.05, settle_travel_deg=0.03)
    with pytest.raises(ValueError, match="ratio"):
        rv.detect_reversals(t, c, a, m, 0.0)
    bad = a.copy()
    bad[5] = np.nan
    with pytest.raises(ValueError, match="finite"):
        rv.detect_reversals(t, c, bad, m, ratio)
    with pytest.raises(ValueError, match="increasing"):
        rv.detect_reversals(t[::-1], c, a, m, ratio)


def test_no_motion_gives_no_reversals():
    t = np.arange(1000.0)
    still = np.zeros_like(t)
    found = rv.detect_reversals(t, still, still, still, RATIO)
    assert len(found) == 0
    assert rv.readings_from_reversals(found) == []
