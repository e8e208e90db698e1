"""Real wear curves (PHM 2010 milling flank wear, bench/data/phm2010/): a fast-wearing axis must
never look healthy.

Each of the nine flutes of cutters c1, c4, c6 is read as an axis the way
``bench/forecast_accuracy.py --data phm`` reads it: backlash_deg = wear_um / 30000 (150 um = the
0.005 deg limit), one cut = 2 days, a reading every 5th cut by a method drawn from the bench's
method mix with the filter's default sigma for it, no temperature.  A cutter's flutes get the
parameters fitted as the service fits a fleet (``fit_params``, ``fleet_growth_prior``,
``fit_accel_model``) on the other two cutters' flutes (one seeded noise draw each); each flute is
then replayed with N_DRAWS other seeded draws (45 replays).  The true crossing is the wear
curve's own, interpolated between cuts.

What it guards: a filter that hides or lags a trend shows "ok" (or no due date) on an axis that
crosses the limit within weeks.  Measured when the test was written (2026-12-15): the filter
before issue 9 (commit 62123df, with its own ``fit_params``) fails the first three tests (no P50
30 days before on 10 of 45 replays, P10 in time on 49 %; 17 of 90 forecasts "ok" within 20
days of the crossing; no due date on 197 of 535 forecasts at >= 0.8 of the limit), and so does
this filter with DEFAULT_PARAMS instead of fitted ones (P10 in time 49 %, worst 93 days late;
8 "ok" within 20 days; no due date on 20 of 535).  The measured values of this filter are given
next to each bound.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from functools import cache
from pathlib import Path

import numpy as np

from shimcast.core.estimation import (
    FilterParams,
    axis_status,
    fit_accel_model,
    fit_params,
    fleet_growth_prior,
    forecast,
    replay,
    update,
)

CUTTERS = ("c1", "c4", "c6")
N_DRAWS = 5


def _load_bench():
    """bench/forecast_accuracy.py, whose PHM reader (phm_curves, phm_axis: the curves, the
    method mix, the noise) is the one definition of how a flute becomes an axis."""
    path = Path(__file__).resolve().parents[3] / "bench" / "forecast_accuracy.py"
    spec = importlib.util.spec_from_file_location("forecast_accuracy", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("forecast_accuracy", module)
    spec.loader.exec_module(module)
    return module


bench = _load_bench()
LIMIT_DEG = bench.LIMIT_DEG
_CURVES = {(c, int(name[-1])): (cut, wear) for name, c, cut, wear in bench.phm_curves()}


@cache
def _curve(cutter: str, flute: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(day of each cut, true level deg, true crossing day) of one flute."""
    cut, wear = _CURVES[(cutter, flute)]
    axis = bench.phm_axis(cut, wear, np.random.default_rng(0))
    return bench.PHM_DAYS_PER_CUT * cut, wear / bench.PHM_UM_PER_DEG, axis.t_cross_day


def _readings(cutter: str, flute: int, seed: int) -> list[tuple]:
    """(reading, true level) every 5th cut with one seeded noise draw (bench.phm_axis)."""
    cut, wear = _CURVES[(cutter, flute)]
    axis = bench.phm_axis(cut, wear, np.random.default_rng(seed))
    return list(zip(axis.readings, axis.truth_deg, strict=True))


def _seed(cutter: str, flute: int, draw: int) -> int:
    return 1000 * CUTTERS.index(cutter) + 10 * flute + draw


def fitted_params(held_out: str) -> FilterParams:
    """Parameters fitted on the other cutters' flutes (draw 0 of each), as the service fits."""
    train = [
        (_readings(c, f, _seed(c, f, 0)), _curve(c, f)[2])
        for c in CUTTERS
        if c != held_out
        for f in (1, 2, 3)
    ]
    histories = [([r for r, _ in rs if r.t_day <= t_cross], []) for rs, t_cross in train]
    params = fit_params(histories)
    growths = [replay(r, [], params).growth_deg_per_day for r, _ in histories]
    params = fleet_growth_prior(growths, params)
    whole = [([r for r, _ in rs], []) for rs, _ in train]
    return fit_accel_model(whole, params, [LIMIT_DEG] * len(train))


@cache
def _fitted(held_out: str) -> FilterParams:
    return fitted_params(held_out)


def replays(params_for=_fitted, up=update, fc=forecast) -> list[dict]:
    """Per flute and draw (1..N_DRAWS): the forecast 30 days before the crossing, and from the
    3rd reading on before the crossing each (true level, forecast, readings so far)."""
    out = []
    for cutter in CUTTERS:
        params = params_for(cutter)
        for flute in (1, 2, 3):
            t_cross = _curve(cutter, flute)[2]
            for draw in range(1, N_DRAWS + 1):
                state, at_30, steps = None, None, []
                draws = _readings(cutter, flute, _seed(cutter, flute, draw))
                for n, (reading, truth) in enumerate(draws, start=1):
                    if at_30 is None and reading.t_day > t_cross - 30.0:
                        at_30 = fc(state, params, LIMIT_DEG, t_cross - 30.0)
                    state = up(state, reading, params).state
                    if n >= 3 and reading.t_day < t_cross:
                        steps.append((truth, fc(state, params, LIMIT_DEG, reading.t_day), n))
                out.append(
                    {
                        "name": f"{cutter}/{flute}/{draw}",
                        "t_cross": t_cross,
                        "at_30": at_30,
                        "steps": steps,
                    }
                )
    return out


@cache
def _ours() -> list[dict]:
    return replays()


def test_the_band_warns_thirty_days_before_the_crossing():
    """30 days before the true crossing every replay has a due date, the P10 lies before the
    crossing (the axis shows "plan" or worse) on at least 70 % of them (measured 80 %, 36 of 45)
    and no P10 is more than 60 days late (measured worst 28 days)."""
    late = []
    for row in _ours():
        f = row["at_30"]
        assert f is not None and f.due_p50_day is not None, row["name"]
        late.append(f.due_p10_day - row["t_cross"])
        status = axis_status(f, 3, row["t_cross"] - 30.0)
        in_time = f.due_p10_day <= row["t_cross"]
        assert in_time == (status in ("plan", "due", "overdue")), (row["name"], status)
    share = sum(1 for d in late if d <= 0.0) / len(late)
    assert share >= 0.70, (share, sorted(late)[-5:])
    assert max(late) <= 60.0, sorted(late)[-5:]


def _near_crossing(days: float) -> list[tuple[str, str]]:
    """(replay, status) of the forecasts from the 3rd reading on within ``days`` of the crossing."""
    return [
        (row["name"], axis_status(f, n, f.as_of_day))
        for row in _ours()
        for _, f, n in row["steps"]
        if row["t_cross"] - f.as_of_day <= days
    ]


def test_never_ok_within_weeks_of_the_crossing():
    """From the 3rd reading on, no forecast within 20 days of the true crossing shows "ok"
    (measured 0 of 90), and at most 5 % within 30 days (measured 2 of 135)."""
    near_20 = _near_crossing(20.0)
    assert len(near_20) == 90
    assert [name for name, status in near_20 if status == "ok"] == []
    near_30 = _near_crossing(30.0)
    ok_30 = [name for name, status in near_30 if status == "ok"]
    assert len(ok_30) <= 0.05 * len(near_30), ok_30


def test_a_due_date_near_the_limit():
    """From the 3rd reading on, where the true level is at 0.8 of the limit or above, at least
    99 % of the forecasts give a due date (measured 534 of 535; the one without is on c6
    flute 2, draw 1)."""
    near = [
        (row["name"], f)
        for row in _ours()
        for truth, f, _ in row["steps"]
        if truth >= 0.8 * LIMIT_DEG
    ]
    assert len(near) > 500
    no_due = [name for name, f in near if f.due_p50_day is None]
    assert len(no_due) <= 0.01 * len(near), no_due


def test_the_estimate_follows_the_readings():
    """The estimate never reads 0.0 (or near it) when the readings say otherwise: from the 3rd
    reading on, wherever the true level is at 0.2 of the limit or above, the estimated level is
    at least half of it (measured minimum 0.70 of it)."""
    ratios = [
        (f.backlash_deg / truth, row["name"])
        for row in _ours()
        for truth, f, _ in row["steps"]
        if truth >= 0.2 * LIMIT_DEG
    ]
    assert all(math.isfinite(r) for r, _ in ratios)
    assert min(ratios)[0] >= 0.5, min(ratios)
