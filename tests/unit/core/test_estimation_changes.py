"""Issue cases: a fast new axis, agreeing readings on an established axis, a change of wear rate;
suspect readings, the growth-change hypothesis, the accelerating-wear model and the fleet prior."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shimcast.core.estimation import (
    DEFAULT_PARAMS,
    AxisFilterState,
    Reading,
    axis_status,
    fleet_growth_prior,
    forecast,
    history,
    replay,
    update,
)

LASER = "laser_interferometer"
LIMIT = 0.005


def run(readings, params=DEFAULT_PARAMS, state=None):
    results = []
    for r in readings:
        res = update(state, r, params)
        state = res.state
        results.append(res)
    return state, results


def test_case1_new_fast_axis_gets_a_due_date_and_is_not_ok():
    readings = [
        Reading(0.0, 0.0, LASER),
        Reading(15.0, 0.0016, LASER),
        Reading(30.0, 0.0029, LASER),
    ]
    state, results = run(readings)
    assert not any(r.outlier for r in results)
    f = forecast(state, DEFAULT_PARAMS, LIMIT, 30.0)
    assert f.backlash_deg == pytest.approx(0.0029, abs=3e-4)
    # Straight line through the readings: 0.0029 / 30 deg/day, crossing 21.7 days later.
    truth = (LIMIT - 0.0029) / (0.0029 / 30.0)
    assert f.due_reason is None
    assert 0.5 * truth <= f.due_p50_day - 30.0 <= 2.0 * truth
    assert axis_status(f, state.n_readings, 30.0) in ("plan", "due", "review")


def test_forecast_from_the_second_reading_and_never_zero():
    one, _ = run([Reading(0.0, 0.0, LASER)])
    assert forecast(one, DEFAULT_PARAMS, LIMIT, 0.0).due_reason == "insufficient_data"
    two, results = run([Reading(0.0, 0.0, LASER), Reading(15.0, 0.0016, LASER)])
    f = forecast(two, DEFAULT_PARAMS, LIMIT, 15.0)
    assert not results[1].outlier
    assert f.backlash_deg > 0.001
    assert f.due_p50_day is not None and f.due_reason is None
    assert axis_status(f, two.n_readings, 15.0) != "unknown"


def established(n=30, g=5e-6, b0=0.0029, seed=5):
    rng = np.random.default_rng(seed)
    return [
        Reading(10.0 * i, b0 + g * 10.0 * i + 5e-5 * rng.standard_normal(), LASER) for i in range(n)
    ]


def test_case2_two_agreeing_readings_move_the_estimate():
    base = established()  # estimate about 0.0044 at t = 290
    state, _ = run(base)
    assert state.backlash_deg == pytest.approx(0.0044, abs=1.5e-4)
    s1, (r1,) = run([Reading(297.0, 0.0058, LASER)], state=state)
    assert r1.outlier and s1.suspect_t_day == [297.0]
    f1 = forecast(s1, DEFAULT_PARAMS, LIMIT, 297.0)
    assert axis_status(f1, s1.n_readings, 297.0) == "review"
    s2, (r2,) = run([Reading(304.0, 0.0061, LASER)], state=s1)
    assert r2.step_detected and s2.suspect_t_day == []
    assert s2.backlash_deg > 0.0055
    assert s2.n_outliers == 0
    f2 = forecast(s2, DEFAULT_PARAMS, LIMIT, 304.0)
    assert axis_status(f2, s2.n_readings, 304.0) == "overdue"


def test_single_gross_error_then_normal_readings_stays_an_outlier():
    base = established()
    state, _ = run(base)
    gross = Reading(297.0, 0.0075, LASER)
    normal = [Reading(300.0 + 7 * i, 0.0029 + 5e-6 * (300 + 7 * i), LASER) for i in range(4)]
    s, results = run([gross, *normal], state=state)
    assert results[0].outlier and not any(r.outlier for r in results[1:])
    assert not any(r.step_detected for r in results)
    assert results[1].refuted_t_day == [297.0]
    assert s.suspect_t_day == [] and s.n_outliers == 1
    assert s.backlash_deg == pytest.approx(0.0029 + 5e-6 * 321, abs=1.5e-4)
    h = history([*base, gross, *normal], [], DEFAULT_PARAMS)
    assert h.outlier.tolist().count(True) == 1 and not h.suspect.any()


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_case3_wear_rate_eight_times_faster(seed):
    rng = np.random.default_rng(seed)
    slow, fast = 5e-6, 4e-5
    t = [7.0 * i for i in range(53)]  # a year of weekly readings
    truth = [0.001 + slow * ti for ti in t]
    t_fast = [t[-1] + 7.0 * k for k in (1, 2, 3)]
    truth += [truth[-1] + fast * (tf - t[-1]) for tf in t_fast]
    t += t_fast
    readings = [
        Reading(ti, b + 8e-5 * rng.standard_normal(), LASER) for ti, b in zip(t, truth, strict=True)
    ]
    state, results = run(readings)
    as_of = t[-1]
    f = forecast(state, DEFAULT_PARAMS, LIMIT, as_of)
    truth_days = (LIMIT - truth[-1]) / fast
    assert f.due_p50_day is not None
    assert 0.5 * truth_days <= f.due_p50_day - as_of <= 2.0 * truth_days, f.due_p50_day - as_of
    assert axis_status(f, state.n_readings, as_of) != "ok"


def test_suspects_round_trip_and_json_is_finite():
    state, _ = run([*established(), Reading(297.0, 0.0058, LASER)])
    back = AxisFilterState.from_dict(state.to_dict())
    assert back.suspect_t_day == state.suspect_t_day == [297.0]
    assert back.step_candidate is not None and back.step_candidate.kind == "step"
    assert np.array_equal(back.accel_P, state.accel_P)
    f = forecast(back, DEFAULT_PARAMS, LIMIT, 297.0)
    nums = [f.accel_probability, f.backlash_deg, *f.fan_p10_deg, *f.fan_p90_deg]
    assert all(math.isfinite(v) for v in nums)


def test_all_suspect_batch_keeps_them_suspect():
    state, _ = run(established())
    s, results = run([Reading(297.0, 0.0075, LASER)], state=state)
    assert results[0].outlier and s.suspect_t_day == [297.0]


def test_fleet_growth_prior_is_wide_when_young_and_narrows():
    p = DEFAULT_PARAMS
    assert fleet_growth_prior([1e-5, 2e-5], p) is p
    young = fleet_growth_prior([1e-5, 2e-5, 1.5e-5], p)
    grown = fleet_growth_prior(list(np.linspace(1e-5, 2e-5, 60)), p)
    assert young.growth_prior_sigma_deg_per_day > grown.growth_prior_sigma_deg_per_day
    assert grown.growth_prior_deg_per_day == pytest.approx(1.5e-5 * 60 / 63, rel=1e-9)
    s2 = np.var(np.linspace(1e-5, 2e-5, 60), ddof=1) * (1 + 1 / 60) + 1e-8 * 3 / 63
    assert grown.growth_prior_sigma_deg_per_day == pytest.approx(math.sqrt(s2), rel=1e-9)


def test_accelerating_wear_probability_rises_when_wear_accelerates():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 600.0, 10.0)
    b = 0.001 + 4e-6 * t + np.where(t > 400, 1.5e-7 * (t - 400) ** 2, 0.0)
    state, probs = None, []
    for ti, bi in zip(t, b, strict=True):
        state = update(state, Reading(ti, bi + 5e-5 * rng.standard_normal(), LASER), DEFAULT_PARAMS)
        state = state.state
        probs.append(forecast(state, DEFAULT_PARAMS, 0.05, ti).accel_probability)
    # Steady wear (after the first readings): below one half; end-of-life wear: above 0.9.
    assert max(probs[12:40]) < 0.5 and max(probs[42:]) > 0.9
    assert np.mean(probs[45:]) > 2 * np.mean(probs[12:40])


def test_replay_equals_incremental_with_changes():
    rs = [*established(), Reading(297.0, 0.0058, LASER), Reading(304.0, 0.0061, LASER)]
    full = replay(rs, [], DEFAULT_PARAMS)
    part = replay(rs[:-1], [], DEFAULT_PARAMS)
    inc = update(AxisFilterState.from_dict(part.to_dict()), rs[-1], DEFAULT_PARAMS).state
    assert inc.to_dict() == full.to_dict()
