"""Unit tests of the estimation core (hand-worked filter and smoother cases, forecast, gating,
steps, adjustments, incremental replay, thermal state, tuning, shim sensitivity, friction)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from shimcast.core.estimation import (
    DEFAULT_PARAMS,
    Adjustment,
    AxisFilterState,
    FilterParams,
    Reading,
    apply_adjustment,
    axis_status,
    daily_friction_features,
    fit_params,
    fit_shim_sensitivity,
    forecast,
    friction_rise_after,
    history,
    replay,
    smooth_segment,
    track_friction,
    update,
)
from shimcast.core.estimation.forecast import Forecast

LASER = "laser_interferometer"


def tight_params(**changes) -> FilterParams:
    sigma = dict.fromkeys(DEFAULT_PARAMS.method_sigma_deg, 1e-6)
    return DEFAULT_PARAMS.with_updates(method_sigma_deg=sigma, q_deg2_per_day3=1e-22, **changes)


def linear_readings(n, dt, b0, g, sigma=0.0, seed=0, method=LASER, t0=0.0):
    rng = np.random.default_rng(seed)
    return [
        Reading(t0 + i * dt, b0 + g * (t0 + i * dt) + sigma * rng.standard_normal(), method)
        for i in range(n)
    ]


# --- filter step by hand -------------------------------------------------------------------


def test_constant_velocity_step_by_hand():
    p = DEFAULT_PARAMS.with_updates(q_deg2_per_day3=1e-12)
    r = p.measurement_variance(LASER)
    sg2 = p.growth_prior_sigma_deg_per_day**2
    sk2 = p.thermal_prior_sigma_deg_per_k**2
    q, dt, z0, z1 = 1e-12, 4.0, 0.0020, 0.0023
    s0 = update(None, Reading(0.0, z0, LASER), p).state
    assert s0.x[:, 0].tolist() == [z0, 0.0, 0.0]
    assert np.allclose(s0.P, np.diag([r, sg2, sk2]), rtol=0, atol=1e-30)

    res = update(s0, Reading(dt, z1, LASER), p)
    # Predicted covariance of (b, g): F P F' + Q, written out.
    p00 = r + dt * dt * sg2 + q * dt**3 / 3.0
    p01 = dt * sg2 + q * dt**2 / 2.0
    p11 = sg2 + q * dt
    s = p00 + r
    y = z1 - z0
    k0, k1 = p00 / s, p01 / s
    assert res.nis == pytest.approx(y * y / s, rel=1e-12)
    assert not res.outlier
    x = res.state.x[:, 0]
    assert x[0] == pytest.approx(z0 + k0 * y, rel=1e-12)
    assert x[1] == pytest.approx(k1 * y, rel=1e-12)
    assert x[2] == 0.0
    P = res.state.P
    assert P[0, 0] == pytest.approx(p00 - k0 * k0 * s, rel=1e-9)
    assert P[0, 1] == pytest.approx(p01 - k0 * k1 * s, rel=1e-9)
    assert P[1, 1] == pytest.approx(p11 - k1 * k1 * s, rel=1e-9)
    assert P[2, 2] == pytest.approx(sk2, rel=1e-12)
    assert res.log_likelihood == pytest.approx(
        -0.5 * (math.log(2 * math.pi * s) + y * y / s), rel=1e-12
    )


# --- RTS smoother ----------------------------------------------------------------------------


def test_rts_smoother_matches_closed_form_conditioning_with_varying_dt():
    """Smoothed x_0 of a 3-step chain (dt = 2, then 7 days) equals E[x_0 | z_0, z_1, z_2] from
    Gaussian conditioning of the joint distribution written out by hand."""
    p = DEFAULT_PARAMS.with_updates(q_deg2_per_day3=1e-11)
    readings = [
        Reading(0.0, 0.0020, LASER, 25.0),
        Reading(2.0, 0.0021, LASER, 15.0),
        Reading(9.0, 0.00216, LASER),
    ]
    h = history(readings, [], p)
    assert h.segment.tolist() == [0, 0, 0]
    assert not h.outlier.any()

    s0 = update(None, readings[0], p).state
    m0, P0 = s0.x[:, 0], s0.P
    q = p.q_deg2_per_day3

    def F(dt):
        return np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])

    def Q(dt):
        return q * np.array([[dt**3 / 3, dt**2 / 2, 0], [dt**2 / 2, dt, 0], [0, 0, 0]])

    H1 = np.array([1.0, 0.0, -5.0])
    H2 = np.array([1.0, 0.0, 0.0])
    F1, F2 = F(2.0), F(7.0)
    r = p.measurement_variance(LASER)
    # z1 = H1 F1 x0 + H1 w1 + v1 ; z2 = H2 F2 F1 x0 + H2 (F2 w1 + w2) + v2
    A = np.vstack([H1 @ F1, H2 @ F2 @ F1])
    C_noise = np.array(
        [
            [H1 @ Q(2.0) @ H1 + r, H1 @ Q(2.0) @ F2.T @ H2],
            [H2 @ F2 @ Q(2.0) @ H1, H2 @ (F2 @ Q(2.0) @ F2.T + Q(7.0)) @ H2 + r],
        ]
    )
    Szz = A @ P0 @ A.T + C_noise
    Sxz = P0 @ A.T
    z = np.array([readings[1].backlash_deg, readings[2].backlash_deg])
    mean0 = m0 + Sxz @ np.linalg.solve(Szz, z - A @ m0)
    cov0 = P0 - Sxz @ np.linalg.solve(Szz, Sxz.T)

    assert h.smoothed_deg[0] == pytest.approx(mean0[0], rel=1e-7)
    assert h.smoothed_growth_deg_per_day[0] == pytest.approx(mean0[1], rel=1e-6)
    assert h.smoothed_sigma_deg[0] == pytest.approx(math.sqrt(cov0[0, 0]), rel=1e-6)
    # The last smoothed estimate is the filtered one; the first differs from it.
    assert h.smoothed_deg[-1] == pytest.approx(h.filtered_deg[-1], rel=1e-12)
    assert abs(h.smoothed_deg[0] - h.filtered_deg[0]) > 1e-6


def test_smooth_segment_single_point_is_identity():
    xs = np.array([[[1.0], [2.0], [3.0]]])
    Ps = np.eye(3)[None]
    x, P = smooth_segment([0.0], xs, Ps, DEFAULT_PARAMS)
    assert np.array_equal(x, xs) and np.array_equal(P, Ps)


# --- forecast --------------------------------------------------------------------------------


def test_forecast_of_linear_trend_crosses_when_expected():
    p = tight_params()
    readings = linear_readings(31, 10.0, 0.001, 1e-5)  # 0.001 + 1e-5 t reaches 0.005 at t=400
    state = replay(readings, [], p)
    f = forecast(state, p, limit_deg=0.005, as_of_day=300.0)
    assert f.due_reason is None
    assert f.due_p50_day == pytest.approx(400.0, abs=1.0)
    assert 398.0 < f.due_p10_day <= f.due_p50_day <= f.due_p90_day < 402.0
    assert f.backlash_deg == pytest.approx(0.004, rel=1e-4)
    assert f.growth_deg_per_day == pytest.approx(1e-5, rel=1e-4)
    assert len(f.fan_t_day) <= 60 and f.fan_t_day[0] == 300.0 and f.fan_t_day[-1] > 402.0
    assert f.fan_p50_deg[-1] > 0.005
    assert all(
        a <= b <= c for a, b, c in zip(f.fan_p10_deg, f.fan_p50_deg, f.fan_p90_deg, strict=True)
    )
    assert axis_status(f, state.n_readings, 300.0) == "ok"
    again = forecast(state, p, limit_deg=0.005, as_of_day=300.0)
    assert again.due_p50_day == f.due_p50_day  # deterministic (closed form; the MC is seeded)


def test_forecast_uncertainty_widens_with_noise():
    p = DEFAULT_PARAMS
    readings = linear_readings(40, 10.0, 0.001, 8e-6, sigma=1e-4, seed=3)
    state = replay(readings, [], p)
    f = forecast(state, p, limit_deg=0.005, as_of_day=390.0)
    assert f.due_reason is None
    assert f.due_p10_day < 500.0 < f.due_p90_day  # true crossing at 500
    assert f.due_p90_day - f.due_p10_day > 20.0
    # Its speed is measured in bench/core_speed.py, not asserted on a shared machine's clock.


def test_status_rules():
    def fc(b, p10, p50, n_suspects=0):
        return Forecast(
            100.0, b, 1e-5, 1e-5, 1e-6, 0.005, p10, p50, None, None, None, n_suspects=n_suspects
        )

    assert axis_status(None, 10, 100.0) == "unknown"
    assert axis_status(fc(0.001, 500.0, 600.0), 1, 100.0) == "unknown"
    assert axis_status(fc(0.001, 500.0, 600.0), 2, 100.0) == "ok"
    assert axis_status(fc(0.001, 500.0, 600.0), 3, 100.0) == "ok"
    # A suspect reading awaiting confirmation: never ok; review ranks between plan and due.
    assert axis_status(fc(0.001, 500.0, 600.0, 1), 3, 100.0) == "review"
    assert axis_status(fc(0.004, 125.0, 160.0, 1), 3, 100.0) == "review"
    assert axis_status(fc(0.0049, 101.0, 106.0, 2), 3, 100.0) == "due"
    assert axis_status(fc(0.0051, 100.0, 100.0, 1), 3, 100.0) == "overdue"
    assert axis_status(fc(0.004, 125.0, 160.0), 3, 100.0) == "plan"
    assert axis_status(fc(0.0049, 101.0, 106.0), 3, 100.0) == "due"
    assert axis_status(fc(0.0051, 100.0, 100.0), 3, 100.0) == "overdue"


def test_forecast_overdue_no_growth_and_insufficient_data():
    p = tight_params()
    over = replay(linear_readings(5, 10.0, 0.006, 0.0), [], p)
    f = forecast(over, p, 0.005, 50.0)
    assert f.due_p10_day == f.due_p50_day == f.due_p90_day == 50.0
    assert axis_status(f, over.n_readings, 50.0) == "overdue"

    flat = replay(linear_readings(10, 10.0, 0.002, 0.0), [], p)
    f = forecast(flat, p, 0.005, 100.0)
    assert f.due_p50_day is None and f.due_reason == "no_growth"
    assert axis_status(f, flat.n_readings, 100.0) == "ok"

    slow = replay(linear_readings(10, 10.0, 0.001, 1e-7), [], p)
    f = forecast(slow, p, 0.005, 100.0)
    assert f.due_p50_day is None and f.due_reason == "beyond_horizon"

    one = update(None, Reading(0.0, 0.002, "dial_indicator"), DEFAULT_PARAMS).state
    f = forecast(one, DEFAULT_PARAMS, 0.005, 10.0)
    assert f.due_reason == "insufficient_data"
    assert axis_status(f, one.n_readings, 10.0) == "unknown"
    numbers = [f.backlash_deg, f.backlash_sigma_deg, f.growth_deg_per_day]
    numbers += f.fan_p10_deg + f.fan_p50_deg + f.fan_p90_deg + f.fan_t_day
    assert all(math.isfinite(v) for v in numbers)
    assert forecast(None, DEFAULT_PARAMS, 0.005, 10.0) is None


def test_forecast_just_over_the_limit_keeps_a_later_p90():
    # Loose readings put the 20 °C level just above the limit with σ comparable to the margin:
    # due now at P50, but the paths that start below the limit cross later, so P90 is later.
    p = DEFAULT_PARAMS
    readings = linear_readings(12, 7.0, 0.0046, 1e-5, sigma=2e-4, seed=4, method="dial_indicator")
    state = replay(readings, [], p)
    as_of = readings[-1].t_day
    sigma = math.sqrt(state.P[0, 0])
    limit = state.backlash_deg - 0.3 * sigma  # over the limit by a third of a sigma
    f = forecast(state, p, limit, as_of)
    assert f.backlash_deg >= f.limit_deg
    assert f.due_p10_day == f.due_p50_day == as_of
    assert f.due_p90_day is not None and f.due_p90_day > as_of + 1.0
    assert axis_status(f, state.n_readings, as_of) == "overdue"


# --- gating, steps, adjustments --------------------------------------------------------------


def test_outlier_is_gated_and_does_not_move_the_estimate():
    p = DEFAULT_PARAMS
    clean = linear_readings(12, 10.0, 0.001, 5e-6, sigma=5e-5, seed=1)
    gross = Reading(55.0, 0.004, LASER)
    res_states = []
    state = None
    for r in sorted([*clean, gross], key=lambda r: r.t_day):
        res = update(state, r, p)
        state = res.state
        res_states.append((r, res))
    flagged = [r for r, res in res_states if res.outlier]
    assert flagged == [gross]
    assert state.n_outliers == 1 and state.n_steps == 0
    without = replay(clean, [], p)
    assert np.allclose(state.x, without.x, rtol=1e-9, atol=1e-15)
    h = history([*clean, gross], [], p)
    assert h.outlier.tolist().count(True) == 1
    assert h.measured_deg[h.outlier][0] == 0.004


def test_two_consistent_jumps_are_a_step():
    p = DEFAULT_PARAMS
    before = linear_readings(10, 10.0, 0.001, 5e-6, sigma=3e-5, seed=2)
    jump = [Reading(100.0 + 10 * i, 0.0025 + 5e-6 * (100 + 10 * i), LASER) for i in range(3)]
    state = replay(before, [], p)
    results = []
    for r in jump:
        res = update(state, r, p)
        state = res.state
        results.append(res)
    assert [r.outlier for r in results] == [True, False, False]
    assert [r.step_detected for r in results] == [False, True, False]
    assert results[0].state.step_candidate is not None
    assert state.n_steps == 1 and state.last_step_day == 100.0 and state.n_outliers == 0
    assert state.n_used == 13
    assert state.backlash_deg == pytest.approx(0.0025 + 5e-6 * 120, abs=5e-5)
    h = history(before + jump, [], p)
    assert h.step_t_day == [100.0]
    assert not h.outlier.any()
    assert h.segment.tolist() == [0] * 10 + [1] * 3
    assert h.smoothed_deg[-1] == pytest.approx(state.backlash_deg, rel=1e-12)
    # The step's first reading carries the candidate's level (re-initialised from it).
    assert h.filtered_deg[10] == pytest.approx(jump[0].backlash_deg, rel=1e-12)


def test_single_gross_outlier_followed_by_normal_readings_never_confirms():
    p = DEFAULT_PARAMS
    base = linear_readings(10, 10.0, 0.001, 5e-6, sigma=3e-5, seed=2)
    after = linear_readings(8, 10.0, 0.001, 5e-6, sigma=3e-5, seed=3, t0=110.0)
    for method in (LASER, "ballbar", "dial_indicator", "reversal_probe"):
        for jump in (0.0015, -0.0015, 0.004):
            gross = Reading(100.0, 0.001 + 5e-6 * 100 + jump, LASER)
            normal = [Reading(r.t_day, r.backlash_deg, method) for r in after]
            h = history([*base, gross, *normal], [], p)
            assert h.step_t_day == [], (method, jump)
            assert h.outlier.tolist() == [False] * 10 + [True] + [False] * 8
            assert h.state.step_candidate is None


def test_outlier_then_two_loose_in_gate_readings_is_no_step():
    p = DEFAULT_PARAMS
    base = linear_readings(10, 10.0, 0.001, 5e-6, sigma=3e-5, seed=2)
    level = 0.001 + 5e-6 * 100
    tail = [
        Reading(100.0, level + 0.0015, "ballbar"),
        Reading(110.0, level + 0.0006, "reversal_probe"),
        Reading(120.0, level + 0.0007, "dial_indicator"),
        Reading(130.0, level + 0.00015, LASER),
    ]
    results, state = [], replay(base, [], p)
    for r in tail:
        res = update(state, r, p)
        state = res.state
        results.append(res)
    assert [r.outlier for r in results] == [True, False, False, False]
    assert not any(r.step_detected for r in results)
    assert results[0].state.step_candidate is not None  # opened, then refuted
    assert state.n_steps == 0 and state.step_candidate is None


def test_step_seen_only_through_loose_methods_confirms_within_four_readings():
    """+0.0022 deg at t=100 read by dial indicators and reversal probes only; some of them fall
    inside their wide gate (and are used by the no-step filter) but the step still confirms."""
    p = DEFAULT_PARAMS
    base = linear_readings(10, 10.0, 0.001, 5e-6, sigma=3e-5, seed=2)
    level = 0.001 + 5e-6 * 100 + 0.0022
    offsets = (-0.0008, 0.0001, -0.0009, 0.0002, -0.0003)
    methods = ("reversal_probe", "dial_indicator", "reversal_probe", "dial_indicator")
    tail = [
        Reading(100.0 + 8 * i, level + 5e-6 * 8 * i + off, methods[i % 4])
        for i, off in enumerate(offsets)
    ]
    state, results = replay(base, [], p), []
    for r in tail:
        res = update(state, r, p)
        state = res.state
        results.append(res)
        if res.step_detected:
            break
    # The first post-step reading and one inside the candidate's run are inside their gate.
    assert [r.outlier for r in results[:3]] == [False, True, False]
    assert results[-1].step_detected and len(results) <= 4
    assert state.last_step_day == tail[1].t_day
    assert state.backlash_deg == pytest.approx(level + 5e-6 * 8 * (len(results) - 1), abs=4e-4)


def test_opposite_jumps_are_no_step():
    p = DEFAULT_PARAMS
    base = linear_readings(10, 10.0, 0.001, 5e-6, sigma=3e-5, seed=2)
    tail = [
        Reading(100.0, 0.0030, LASER),
        Reading(110.0, 0.0001, LASER),
        Reading(120.0, 0.0030, LASER),
        Reading(130.0, 0.0001, LASER),
        Reading(140.0, 0.0016, LASER),
    ]
    h = history(base + tail, [], p)
    assert h.step_t_day == []
    assert h.outlier.tolist()[10:] == [True, True, True, True, False]


def test_disagreeing_out_of_gate_readings_are_no_step():
    p = DEFAULT_PARAMS
    base = linear_readings(10, 10.0, 0.001, 5e-6, sigma=3e-5, seed=2)
    tail = [
        Reading(100.0, 0.0030, LASER),
        Reading(110.0, 0.0045, LASER),
        Reading(120.0, 0.0030, LASER),
    ]
    state = replay(base + tail, [], p)
    assert state.n_steps == 0 and state.n_outliers == 3


def test_adjustment_resets_level_and_keeps_growth():
    p = DEFAULT_PARAMS
    readings = linear_readings(20, 10.0, 0.001, 6e-6, sigma=5e-5, seed=4)
    state = replay(readings, [], p)
    g, Pgg = state.growth_deg_per_day, state.P[1, 1]
    after = apply_adjustment(
        state, Adjustment(200.0, removed_deg=0.002, backlash_after_deg=0.0008), p
    )
    assert after.backlash_deg == 0.0008
    assert after.P[0, 0] == pytest.approx(p.adjust_after_sigma_deg**2)
    assert after.P[0, 1] == 0.0 and after.P[0, 2] == 0.0
    assert after.growth_deg_per_day == g
    assert after.n_adjustments == 1 and after.t_day == 200.0

    removed = apply_adjustment(state, Adjustment(200.0, removed_deg=0.002), p)
    predicted_b = state.backlash_deg + g * (200.0 - state.t_day)
    assert removed.backlash_deg == pytest.approx(predicted_b - 0.002, rel=1e-12)
    pred = apply_adjustment(state, Adjustment(200.0, removed_deg=0.0), p)
    assert removed.P[0, 0] == pytest.approx(pred.P[0, 0] + (0.3 * 0.002) ** 2, rel=1e-12)
    assert removed.growth_deg_per_day == g and removed.P[1, 1] >= Pgg

    assert apply_adjustment(None, Adjustment(0.0, 0.001), p) is None
    fresh = apply_adjustment(None, Adjustment(0.0, 0.001, backlash_after_deg=0.0005), p)
    assert fresh.backlash_deg == 0.0005 and fresh.n_readings == 0

    # Replay: readings after the adjustment continue from the reset level; history segments.
    post = [Reading(210.0 + 10 * i, 0.0008 + 6e-6 * (10 + 10 * i), LASER) for i in range(3)]
    adj = [Adjustment(200.0, 0.002, 0.0008)]
    h = history(readings + post, adj, p)
    assert h.segment.tolist() == [0] * 20 + [1] * 3
    assert h.adjustment_t_day == [200.0]
    assert not h.outlier.any()
    assert h.smoothed_deg[-1] == pytest.approx(0.0008 + 6e-6 * 30, abs=6e-5)


def test_adjustment_at_same_time_as_reading_applies_first():
    p = DEFAULT_PARAMS
    readings = linear_readings(10, 10.0, 0.002, 5e-6, sigma=3e-5, seed=5)
    readings.append(Reading(100.0, 0.0006, LASER))
    state = replay(readings, [Adjustment(100.0, 0.002, 0.0005)], p)
    assert state.n_outliers == 0
    assert state.backlash_deg == pytest.approx(0.0006, abs=3e-5)


# --- incremental, serialisation --------------------------------------------------------------


def mixed_history(seed=7):
    rng = np.random.default_rng(seed)
    methods = list(DEFAULT_PARAMS.method_sigma_deg)
    readings, t = [], 0.0
    for _ in range(60):
        t += float(rng.exponential(10.0)) + 0.5
        m = methods[int(rng.integers(len(methods)))]
        temp = None if rng.random() < 0.3 else float(20 + 5 * rng.standard_normal())
        b = 0.001 + 6e-6 * t + (0.001 if t > 400 else 0.0) - (0.0015 if t > 300 else 0.0)
        z = b + 2e-5 * ((temp or 20.0) - 20.0) + DEFAULT_PARAMS.method_sigma_deg[m] * rng.normal()
        if rng.random() < 0.05:
            z += 0.003
        readings.append(Reading(t, z, m, temp))
    return readings, [Adjustment(300.0, 0.0015)]


def test_incremental_with_stored_json_state_equals_replay():
    p = DEFAULT_PARAMS
    readings, adjustments = mixed_history()
    full = replay(readings, adjustments, p)
    stored: str | None = None
    adj_done = False
    for r in readings:
        state = None if stored is None else AxisFilterState.from_dict(json.loads(stored))
        if not adj_done and r.t_day >= adjustments[0].t_day:
            state = apply_adjustment(state, adjustments[0], p)
            adj_done = True
        state = update(state, r, p).state
        stored = json.dumps(state.to_dict())
    final = AxisFilterState.from_dict(json.loads(stored))
    assert np.array_equal(final.x, full.x) and np.array_equal(final.P, full.P)
    assert final.to_dict() == full.to_dict()
    assert full.n_steps >= 1 and full.n_adjustments == 1 and full.n_readings == 60


def test_incremental_with_candidate_pending_equals_replay():
    p = DEFAULT_PARAMS
    readings, adjustments = mixed_history()
    last = readings[-1]
    tail = [Reading(last.t_day + 10.0, last.backlash_deg + 0.003, LASER, 22.0)]
    replayed = replay(readings + tail, adjustments, p)
    assert replayed.step_candidate is not None
    stored = json.dumps(replay(readings, adjustments, p).to_dict())
    state = update(AxisFilterState.from_dict(json.loads(stored)), tail[0], p).state
    state = AxisFilterState.from_dict(json.loads(json.dumps(state.to_dict())))
    assert state.to_dict() == replayed.to_dict()
    # And it goes on to confirm the same way from the stored state as in a replay.
    more = [Reading(tail[0].t_day + 8.0 * (i + 1), tail[0].backlash_deg, LASER) for i in range(2)]
    for r in more:
        state = update(AxisFilterState.from_dict(json.loads(json.dumps(state.to_dict()))), r, p)
        state = state.state
    full = replay(readings + tail + more, adjustments, p)
    assert state.to_dict() == full.to_dict()
    assert full.n_steps == replayed.n_steps + 1 and full.last_step_day == tail[0].t_day


def test_demo_crash_step_confirmed_through_an_in_gate_loose_reading():
    """Demo fleet (seed 7), DSH-0005 axis C: +0.0022 deg crash; the next readings are a reversal
    probe inside its wide gate, a ballbar and a dial indicator (both out of gate)."""
    from datetime import UTC, datetime

    from shimcast.core.mechanics import WormDrive, backlash_removed_deg
    from shimcast.sim.wear import simulate_fleet

    fleet = simulate_fleet(seed=7, as_of=datetime(2026, 12, 13, 12, 0, tzinfo=UTC), n_heads=5)
    axis = fleet[4].axes["C"]
    assert fleet[4].serial == "DSH-0005" and "crash_step" in axis.scenarios
    drive = WormDrive(**axis.drive)
    crash_day = next(e for e in axis.events if e.kind == "crash_step").at.timestamp() / 86400.0
    readings = [
        Reading(r.measured_at.timestamp() / 86400.0, r.backlash_deg, r.method, r.temperature_c)
        for r in axis.readings
    ]
    adjustments = [
        Adjustment(
            a.performed_at.timestamp() / 86400.0,
            backlash_removed_deg(
                -a.shim_change_mm,
                drive.effective_wheel_pitch_radius_mm,
                drive.lead_angle_deg,
                drive.shim_model,
            ),
            a.backlash_after_deg,
        )
        for a in axis.adjustments
    ]
    after = [r for r in readings if r.t_day > crash_day]
    assert [r.method for r in after] == ["reversal_probe", "ballbar", "dial_indicator"]
    state = replay(readings, adjustments, DEFAULT_PARAMS)
    assert state.last_step_day is not None and state.last_step_day > crash_day
    assert state.backlash_deg >= 0.0045
    h = history(readings, adjustments, DEFAULT_PARAMS)
    assert h.step_t_day[-1] == state.last_step_day
    assert h.smoothed_deg[-1] == pytest.approx(state.backlash_deg, rel=1e-12)
    f = forecast(state, DEFAULT_PARAMS, axis.limit_deg, readings[-1].t_day)
    assert axis_status(f, state.n_readings, readings[-1].t_day) in ("due", "overdue")


def test_state_and_params_round_trip():
    readings, adjustments = mixed_history(seed=11)
    state = replay(readings[:20], adjustments, DEFAULT_PARAMS)
    gross = Reading(state.t_day + 5.0, state.backlash_deg + 0.003, LASER, 23.5)
    state = update(state, gross, DEFAULT_PARAMS).state
    assert state.step_candidate is not None
    back = AxisFilterState.from_dict(json.loads(json.dumps(state.to_dict())))
    assert back.to_dict() == state.to_dict()
    assert back.x.shape == (3, 1) and back.P.shape == (3, 3)
    assert back.step_candidate.xs[0].shape == (3, 1) and back.step_candidate.Ps[0].shape == (3, 3)
    assert np.array_equal(back.step_candidate.Ps[0], state.step_candidate.Ps[0])
    # The next reading continues identically from the stored candidate.
    nxt = Reading(gross.t_day + 7.0, gross.backlash_deg, LASER, 19.0)
    assert (
        update(back, nxt, DEFAULT_PARAMS).state.to_dict()
        == update(state, nxt, DEFAULT_PARAMS).state.to_dict()
    )
    old = state.to_dict() | {"pending": [{"t_day": 1.0, "z": 0.002, "r": 1e-8, "sign": 1.0}]}
    del old["step_candidate"]
    assert AxisFilterState.from_dict(old).step_candidate is None
    params = DEFAULT_PARAMS.with_updates(q_deg2_per_day3=3e-14, fitted=True, n_fit_readings=9)
    assert FilterParams.from_dict(json.loads(json.dumps(params.to_dict()))) == params


def test_unknown_method_and_out_of_order_are_rejected():
    state = update(None, Reading(10.0, 0.001, LASER), DEFAULT_PARAMS).state
    with pytest.raises(ValueError):
        update(state, Reading(20.0, 0.001, "tape_measure"), DEFAULT_PARAMS)
    with pytest.raises(ValueError):
        update(state, Reading(5.0, 0.001, LASER), DEFAULT_PARAMS)


# --- thermal ---------------------------------------------------------------------------------


def test_thermal_sensitivity_estimated_and_growth_not_bent():
    k_true, g_true = 4e-5, 5e-6
    rng = np.random.default_rng(8)
    readings = []
    for i in range(80):
        t = 9.0 * i
        temp = 20.0 + 8.0 * math.sin(2 * math.pi * t / 365.0) + rng.normal(0, 1.0)
        z = 0.001 + g_true * t + k_true * (temp - 20.0) + 5e-5 * rng.standard_normal()
        readings.append(Reading(t, z, LASER, temp))
    p = DEFAULT_PARAMS.with_updates(thermal_prior_sigma_deg_per_k=1e-4)
    h = history(readings, [], p)
    f = forecast(h.state, p, 0.005, readings[-1].t_day)
    assert f.thermal_deg_per_k == pytest.approx(k_true, rel=0.15)
    assert f.backlash_deg == pytest.approx(0.001 + g_true * readings[-1].t_day, abs=5e-5)
    bend_thermal = np.max(np.abs(h.smoothed_growth_deg_per_day[20:] - g_true))

    no_temp = [Reading(r.t_day, r.backlash_deg, r.method) for r in readings]
    h0 = history(no_temp, [], p)
    bend_plain = np.max(np.abs(h0.smoothed_growth_deg_per_day[20:] - g_true))
    assert bend_thermal < 0.2 * g_true
    assert bend_plain > 2.0 * bend_thermal
    assert forecast(h0.state, p, 0.005, readings[-1].t_day).thermal_deg_per_k is None


# --- tuning ----------------------------------------------------------------------------------


def simulate_wna(q, n_axes, n_readings, sigma, seed):
    rng = np.random.default_rng(seed)
    fleet = []
    for _ in range(n_axes):
        b, g, t, readings = 0.001, 5e-6, 0.0, []
        for _ in range(n_readings):
            dt = float(rng.uniform(5.0, 15.0))
            cov = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
            wb, wg = rng.multivariate_normal([0.0, 0.0], cov)
            b, g, t = b + g * dt + wb, g + wg, t + dt
            readings.append(Reading(t, b + sigma * rng.standard_normal(), LASER))
        fleet.append((readings, []))
    return fleet


def test_fit_params_recovers_q_within_factor_two():
    q_true = 2e-13
    fleet = simulate_wna(q_true, n_axes=12, n_readings=40, sigma=5e-5, seed=9)
    base = DEFAULT_PARAMS.with_updates(q_deg2_per_day3=1e-15)
    fitted = fit_params(fleet, base=base)
    assert fitted.fitted and fitted.n_fit_readings == 480
    assert q_true / 2 < fitted.q_deg2_per_day3 < q_true * 2
    assert math.sqrt(fitted.measurement_variance(LASER)) == pytest.approx(5e-5, rel=0.25)


def test_fit_params_young_fleet_returns_defaults():
    fleet = simulate_wna(1e-13, n_axes=2, n_readings=8, sigma=5e-5, seed=1)
    assert fit_params(fleet) is DEFAULT_PARAMS


# --- shim sensitivity ------------------------------------------------------------------------


def test_shim_sensitivity_least_squares_through_origin():
    rng = np.random.default_rng(10)
    rows = []
    for removed in (0.002, 0.003, 0.0015, 0.004, 0.0025):
        before = 0.0045 + removed * 0.1
        rows.append((0.3 * removed * (1 + 0.02 * rng.standard_normal()), before, before - removed))
    rows.append((0.01, None, 0.001))  # skipped: no before value
    s = fit_shim_sensitivity(rows)
    x = np.array([r[1] - r[2] for r in rows[:5]])
    y = np.array([r[0] for r in rows[:5]])
    slope = float(x @ y / (x @ x))
    se = math.sqrt(float(np.sum((y - slope * x) ** 2)) / 4 / float(x @ x))
    assert (
        s.n == 5
        and s.mm_per_deg == pytest.approx(slope)
        and s.sigma_mm_per_deg == pytest.approx(se)
    )
    assert s.mm_per_deg == pytest.approx(0.3, rel=0.03) and s.well_determined

    two = fit_shim_sensitivity(rows[:2])
    assert two.n == 2 and not two.well_determined
    noisy = [(0.3 * r * f, 0.005, 0.005 - r) for r, f in ((0.002, 0.2), (0.003, 2.5), (0.001, 1.0))]
    assert not fit_shim_sensitivity(noisy).well_determined
    assert fit_shim_sensitivity(rows[:1]) is None


# --- motor current ---------------------------------------------------------------------------


def synthetic_current(n_days, friction_a, rise_from_day=None, rise_share=0.0, seed=12):
    rng = np.random.default_rng(seed)
    t, cur, vel = [], [], []
    for d in range(n_days):
        base = friction_a * (
            1 + rise_share if rise_from_day is not None and d >= rise_from_day else 1
        )
        ts = d * 86400.0 + 3600.0 + np.arange(600) * 1.0
        v = np.where(np.arange(600) % 200 < 20, np.arange(600) % 200 * 0.5, 10.0)  # ramps, cruise
        accel = np.gradient(v, ts)
        i = base + 0.5 * np.abs(accel) + 0.02 * rng.standard_normal(600)
        t.append(ts), cur.append(i), vel.append(v)
    return np.concatenate(t), np.concatenate(cur), np.concatenate(vel)


def test_daily_friction_features_exclude_acceleration():
    t, i, v = synthetic_current(3, 1.0)
    feats = daily_friction_features(t, i, velocity_deg_s=v)
    assert [f.t_day for f in feats] == [0.0, 1.0, 2.0]
    for f in feats:
        assert f.friction_current_a == pytest.approx(1.0, abs=0.01)
        assert f.n_samples == 600 and 0 < f.n_steady < 600
    # Duty = sum |I| |dpos| on a hand case.
    d = daily_friction_features([0.0, 1.0, 2.0], [2.0, -3.0, 1.0], position_deg=[0.0, 1.0, -1.0])
    assert d[0].duty_a_deg == pytest.approx(3.0 * 1.0 + 1.0 * 2.0)
    assert d[0].friction_current_a is None  # too few steady samples


def test_friction_rise_detected_after_adjustment():
    t, i, v = synthetic_current(40, 1.0, rise_from_day=20, rise_share=0.3)
    track = track_friction(daily_friction_features(t, i, velocity_deg_s=v))
    assert track.level_a[19] == pytest.approx(1.0, abs=0.02)
    assert track.level_a[-1] > 1.2
    rise = friction_rise_after(track, 19.5)
    assert rise.share == pytest.approx(0.3, abs=0.03)
    assert rise.n_before == 20 and rise.n_after == 20
    assert rise.share > 5 * rise.sigma_share
    flat = friction_rise_after(track, 10.5, window_days=9.0)
    assert abs(flat.share) < 0.02
    assert friction_rise_after(track, 0.0) is None
