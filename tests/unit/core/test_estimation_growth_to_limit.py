"""The fleet's growth to the limit by level (empirical Bayes over the fleet's crossings)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shimcast.core.estimation import (
    DEFAULT_PARAMS,
    FilterParams,
    Reading,
    fit_accel_model,
    forecast,
    history,
    replay,
)
from shimcast.core.estimation.prior import (
    GROWTH_TO_LIMIT_BUCKETS,
    growth_to_limit_table,
    growth_to_limit_update,
    level_bucket,
)
from shimcast.core.estimation.tuning import growth_to_limit_samples

LASER = "laser_interferometer"
LIMIT = 0.005


def test_level_bucket_is_the_tenth_of_the_limit_clipped_at_both_ends():
    assert level_bucket(0.0, LIMIT) == 0
    assert level_bucket(0.00049, LIMIT) == 0
    assert level_bucket(0.0005, LIMIT) == 1
    assert level_bucket(0.0047, LIMIT) == 9
    assert level_bucket(0.0061, LIMIT) == 9  # above the limit: the last bucket
    assert level_bucket(-0.001, LIMIT) == 0


def test_table_is_mean_and_sample_sd_per_bucket_and_empty_where_too_few():
    # Bucket 3 (fraction 0.3-0.4): growths 1, 2, 3 (x 1e-6): mean 2e-6, sd 1e-6.
    # Bucket 8: one sample only, below min_points: no prior there.
    samples = [(0.31, 1e-6), (0.35, 2e-6), (0.39, 3e-6), (0.85, 9e-6)]
    table = growth_to_limit_table(samples, min_points=3)
    # Every bucket up to the limit is kept once it has enough samples.
    assert growth_to_limit_table([(0.85, 1e-6), (0.86, 2e-6)] * 5, min_points=3)[8] == (
        pytest.approx(1.5e-6),
        pytest.approx(math.sqrt(0.25e-12 * 10 / 9)),
    )
    assert table[8] == (0.0, 0.0)
    assert len(table) == GROWTH_TO_LIMIT_BUCKETS
    assert table[3] == pytest.approx((2e-6, 1e-6))
    assert table[8] == (0.0, 0.0)
    assert all(table[i] == (0.0, 0.0) for i in range(10) if i != 3)
    # All equal: no spread, no prior (a zero variance would pin the growth).
    assert growth_to_limit_table([(0.5, 1e-6)] * 5, min_points=3)[5] == (0.0, 0.0)


def test_update_is_the_gaussian_conditioning_on_the_fleet_growth():
    # b = 0.002 (bucket 4 of a 0.005 limit), g = 1e-5 with var 4e-12 (sd 2e-6), cov(b, g) 1e-10;
    # the fleet says m = 4e-6, s = 2e-6 from that level: S = 8e-12, K_g = 1/2, K_b = 12.5,
    # g' = 1e-5 + (4e-6 - 1e-5)/2 = 7e-6, b' = 0.002 + 12.5 * (-6e-6) = 0.001925,
    # var g' = 4e-12 - 4e-12/2 = 2e-12, var b' = 1e-8 - 1e-20/8e-12 = 8.75e-9.
    x = np.array([[0.002], [1e-5], [0.0]])
    P = np.array([[1e-8, 1e-10, 0.0], [1e-10, 4e-12, 0.0], [0.0, 0.0, 1e-10]])
    table = [(0.0, 0.0)] * 10
    table[4] = (4e-6, 2e-6)
    params = DEFAULT_PARAMS.with_updates(growth_to_limit_deg_per_day=tuple(table))
    x2, P2 = growth_to_limit_update(x, P, params, LIMIT)
    assert x2[1, 0] == pytest.approx(7e-6, rel=1e-12)
    assert x2[0, 0] == pytest.approx(0.001925, rel=1e-12)
    assert x2[2, 0] == 0.0
    assert P2[1, 1] == pytest.approx(2e-12, rel=1e-12)
    assert P2[0, 0] == pytest.approx(8.75e-9, rel=1e-12)
    assert P2[2, 2] == pytest.approx(1e-10, rel=1e-12)
    # Another level's bucket has no prior: unchanged; no table: unchanged.
    x3, P3 = growth_to_limit_update(x, P, params, 0.01)  # fraction 0.2: bucket 2
    assert (x3 == x).all() and (P3 == P).all()
    x4, _ = growth_to_limit_update(x, P, DEFAULT_PARAMS, LIMIT)
    assert (x4 == x).all()


def test_samples_of_a_straight_line_are_its_slope():
    rng = np.random.default_rng(11)
    t = np.arange(0.0, 800.0, 10.0)
    readings = line(rng, t, 0.001, 1e-5, 2e-5, LASER)
    crossings, samples = growth_to_limit_samples(history(readings, [], DEFAULT_PARAMS), LIMIT)
    assert [c.t_day for c in crossings] == [pytest.approx(400.0, abs=5.0)]
    assert len(samples) == int((t < crossings[0].t_day).sum())  # the readings before it
    fractions, growths = zip(*samples, strict=True)
    assert fractions[0] == pytest.approx(0.2, abs=0.02)
    assert np.median(growths) == pytest.approx(1e-5, rel=0.05)


def test_params_round_trip_with_a_table():
    table = tuple((1e-6 * i, 1e-7 * i) for i in range(10))
    p = DEFAULT_PARAMS.with_updates(growth_to_limit_deg_per_day=table)
    assert FilterParams.from_dict(p.to_dict()) == p
    assert FilterParams.from_dict(DEFAULT_PARAMS.to_dict()).growth_to_limit_deg_per_day == ()
    # Parameters stored before the table existed read back without one.
    old = {k: v for k, v in p.to_dict().items() if k != "growth_to_limit_deg_per_day"}
    assert FilterParams.from_dict(old).growth_to_limit_deg_per_day == ()
    assert all(math.isfinite(v) for b in p.to_dict()["growth_to_limit_deg_per_day"] for v in b)


def line(rng, t, b0, growth, sigma, method):
    return [
        Reading(float(ti), float(b0 + growth * ti + sigma * rng.standard_normal()), method)
        for ti in t
    ]


def alone_and_with_fleet(readings, as_of, fleet_growth):
    """(state, forecast alone, forecast with a table of ``fleet_growth`` = (mean, sd) in every
    bucket), the steady model only."""
    off = DEFAULT_PARAMS.with_updates(accel_enter_probability=0.0)
    state = replay(readings, [], off)
    fleet = off.with_updates(growth_to_limit_deg_per_day=(fleet_growth,) * 10)
    return state, fleet, forecast(state, off, LIMIT, as_of), forecast(state, fleet, LIMIT, as_of)


def test_forecast_of_an_axis_running_in_takes_the_fleet_growth_to_the_limit():
    # Five loose readings of an axis running in at 3e-5 deg/day: alone it is forecast to cross
    # 0.005 deg about 100 days out. The fleet's axes needed 1e-5 +- 2e-6 deg/day from every
    # level: with the table the steady member's growth is conditioned on that (its own growth
    # is uncertain, sigma_g >> 2e-6), so the P50 comes where the fleet's rate takes the level.
    rng = np.random.default_rng(12)
    readings = line(rng, np.arange(0.0, 50.0, 10.0), 0.0018, 3e-5, 5e-4, "reversal_probe")
    state, fleet, alone, with_fleet = alone_and_with_fleet(readings, 40.0, (1e-5, 2e-6))
    assert alone.growth_sigma_deg_per_day > 5e-6
    lead_alone = alone.due_p50_day - 40.0
    lead_fleet = with_fleet.due_p50_day - 40.0
    assert lead_alone < 150.0
    # The line of the conditioned state (its level moves with its growth: cov(b, g) > 0).
    x, _ = growth_to_limit_update(state.x, state.P, fleet, LIMIT)
    assert x[1, 0] == pytest.approx(1e-5, rel=0.1)
    assert lead_fleet == pytest.approx((LIMIT - x[0, 0]) / x[1, 0], rel=0.1)
    assert lead_fleet > 1.5 * lead_alone
    # What the filter reports about the axis is its own.
    assert with_fleet.growth_deg_per_day == alone.growth_deg_per_day
    assert with_fleet.backlash_deg == alone.backlash_deg


def test_a_growth_the_readings_pin_down_keeps_its_forecast():
    # Two years of laser readings at 4e-6 deg/day: sigma_g (< 1e-6) far below the fleet's 5e-6
    # spread (weight sigma_g^2 / (sigma_g^2 + s^2) < 4 %), so the fleet's 1e-5 moves the due
    # date by a few percent only.
    rng = np.random.default_rng(13)
    readings = line(rng, np.arange(0.0, 730.0, 10.0), 0.001, 4e-6, 5e-5, LASER)
    _, _, alone, with_fleet = alone_and_with_fleet(readings, 730.0, (1e-5, 5e-6))
    assert alone.growth_sigma_deg_per_day < 1e-6
    lead_alone, lead_fleet = alone.due_p50_day - 730.0, with_fleet.due_p50_day - 730.0
    assert lead_fleet < lead_alone
    assert lead_fleet == pytest.approx(lead_alone, rel=0.1)


def test_a_fleet_with_similar_lives_keeps_the_table():
    # Eight axes run in by 0.0015 deg, wear at 2e-6 deg/day, then speed up from day 350
    # (a = 1.8-2.2e-7 deg/day^2), read by dial indicator (sigma 4e-4) every 10 days: they cross
    # ~100 days after the speed-up, 90 days before it their level is ~0.75 of the limit, and
    # from there the fleet's growth to the limit forecasts them better than each axis's noisy
    # growth (leave one axis out, >= 90 % of the bootstrap resamples).
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 600.0, 10.0)
    fleet = []
    for _ in range(8):
        a = rng.uniform(1.8e-7, 2.2e-7)
        speed_up = np.where(t > 350.0, 0.5 * a * (t - 350.0) ** 2, 0.0)
        level = 0.003 - 0.0015 * np.exp(-t / 30.0) + 2e-6 * t + speed_up
        readings = [
            Reading(float(ti), float(b + 4e-4 * rng.standard_normal()), "dial_indicator")
            for ti, b in zip(t, level, strict=True)
        ]
        fleet.append((readings, []))
    fitted = fit_accel_model(fleet, DEFAULT_PARAMS, [LIMIT] * 8)
    assert fitted.n_fit_crossings == 8
    table = fitted.growth_to_limit_deg_per_day
    assert len(table) == 10
    assert any(s > 0 for _, s in table[5:8])
    # Up to the limit: the fleet's end-of-life speed-up is in the top buckets' growth.
    assert table[9][0] > table[5][0] > 0.0
    assert all(0.25 <= s <= 3.0 for s in fitted.band_scale_by_lead)
    assert FilterParams.from_dict(fitted.to_dict()) == fitted
    without = fit_accel_model(fleet, DEFAULT_PARAMS, [LIMIT] * 8, growth_to_limit=False)
    assert without.growth_to_limit_deg_per_day == ()
