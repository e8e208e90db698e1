"""The lean tuning likelihood (estimation.likelihood) against the filterpy reference path."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from shimcast.core.estimation import (
    DEFAULT_PARAMS,
    METHODS,
    Adjustment,
    Reading,
    apply_adjustment,
    fit_params,
    fleet_log_likelihood,
    merge_events,
    replay,
    replay_with_likelihood,
    update,
)
from shimcast.core.estimation.likelihood import compile_histories, compiled_log_likelihood

LASER = "laser_interferometer"


def varied_axis(rng: np.random.Generator, axis_index: int):
    """An axis with mixed methods, temperatures (or none), gross outliers, maybe a damage step,
    shim changes with and without a measured after-value, and same-time events."""
    b, g, k = 0.001 + 0.001 * rng.random(), 4e-6 + 6e-6 * rng.random(), rng.normal(0, 2e-5)
    t = 100.0 * axis_index
    step_at = int(rng.integers(15, 40)) if axis_index % 3 == 0 else -1
    readings, adjustments = [], []
    if axis_index % 4 == 1:
        # A shim change before the first reading: with an after-value it starts the state.
        after = 0.0008 if axis_index % 8 == 1 else None
        adjustments.append(Adjustment(t - 5.0, removed_deg=0.0005, backlash_after_deg=after))
    for i in range(60):
        t += float(rng.uniform(2.0, 20.0)) if i % 17 else 0.0  # some readings share a time
        b += g * 10.0
        if i == step_at:
            b += float(rng.choice([-1.0, 1.0])) * float(rng.uniform(0.0015, 0.003))
        if i in (25, 45):
            removed = float(rng.uniform(0.0005, 0.0015))
            measured = i == 25 and axis_index % 2 == 0
            adjustments.append(
                Adjustment(
                    t, removed_deg=removed, backlash_after_deg=b - removed if measured else None
                )
            )
            b -= removed
        method = METHODS[int(rng.integers(0, len(METHODS)))]
        temperature = float(20.0 + rng.normal(0, 5)) if rng.random() < 0.7 else None
        dtemp = 0.0 if temperature is None else temperature - 20.0
        z = b + k * dtemp + float(rng.normal(0, DEFAULT_PARAMS.method_sigma_deg[method]))
        if rng.random() < 0.06:
            z += float(rng.choice([-1.0, 1.0])) * float(rng.uniform(0.0015, 0.004))
        readings.append(Reading(t, z, method, temperature))
    if axis_index % 5 == 2:
        # Out-of-gate tails: disagreeing (run trimmed), opposite sides, then a consistent step.
        t, level = readings[-1].t_day, readings[-1].backlash_deg
        for j, jump in enumerate((0.002, 0.0035, 0.002, -0.003, 0.003, 0.003, 0.003)):
            readings.append(Reading(t + 10.0 * (j + 1), level + jump, LASER))
    if axis_index % 5 == 3:
        # A step candidate left undecided until it expires: halfway readings by a loose method.
        t, level = readings[-1].t_day, readings[-1].backlash_deg
        readings.append(Reading(t + 5.0, level + 0.002, LASER))
        for j in range(6):
            readings.append(Reading(t + 10.0 + 5.0 * j, level + 0.001, "reversal_probe"))
    return readings, adjustments


@pytest.fixture(scope="module")
def varied_fleet():
    rng = np.random.default_rng(2024)
    return [varied_axis(rng, i) for i in range(20)]


def candidate_events(readings, adjustments, params):
    """Counts of the step detector's transitions over one replay."""
    counts = dict.fromkeys(("opened", "confirmed", "dropped", "reopened", "expired"), 0)
    state = None
    for event in merge_events(readings, adjustments):
        if isinstance(event, Adjustment):
            state = apply_adjustment(state, event, params)
            continue
        before = None if state is None else state.step_candidate
        res = update(state, event, params)
        state, after = res.state, res.state.step_candidate
        if res.step_detected:
            counts["confirmed"] += 1
        elif before is not None and (after is None or len(after.readings) == 1):
            expired = len(before.readings) + 1 >= params.step_max_readings
            counts["expired" if expired else "dropped"] += 1
            counts["reopened"] += after is not None
        elif before is None and after is not None:
            counts["opened"] += 1
    return counts


def test_varied_fleet_exercises_every_branch(varied_fleet):
    states = [replay(r, a, DEFAULT_PARAMS) for r, a in varied_fleet]
    assert sum(s.n_steps for s in states) >= 5
    counts = Counter()
    for r, a in varied_fleet:
        counts.update(candidate_events(r, a, DEFAULT_PARAMS))
    assert min(counts.values()) >= 1, counts
    assert sum(s.n_outliers for s in states) >= 20
    adjustments = [a for _, adjs in varied_fleet for a in adjs]
    assert any(a.backlash_after_deg is None for a in adjustments)
    assert any(a.backlash_after_deg is not None for a in adjustments)
    readings = [r for rs, _ in varied_fleet for r in rs]
    assert {r.method for r in readings} == set(METHODS)
    assert any(r.temperature_c is None for r in readings)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"q_deg2_per_day3": 3e-13},
        {"step_open_probability": 0.99, "step_llr_threshold": 6.9, "step_max_readings": 4},
        {"q_deg2_per_day3": 1e-17, "thermal_q_deg2_per_k2_day": 1e-12},
        {
            "method_variance_scale": {m: 0.3 + 0.5 * i for i, m in enumerate(METHODS)},
            "step_llr_threshold": 2.0,
            "step_max_readings": 3,
        },
        {
            "gate_probability": 0.99,
            "step_llr_threshold": 9.0,
            "step_llr_floor": -6.0,
            "growth_prior_deg_per_day": 3e-6,
        },
    ],
)
def test_lean_likelihood_equals_filterpy_replay(varied_fleet, changes):
    params = DEFAULT_PARAMS.with_updates(**changes)
    compiled = compile_histories(varied_fleet)
    reference = fleet_log_likelihood(varied_fleet, params)
    lean = compiled_log_likelihood(compiled, params)
    assert math.isfinite(reference)
    assert lean == pytest.approx(reference, rel=1e-9, abs=0)
    for readings, adjustments in varied_fleet:
        one = compiled_log_likelihood(compile_histories([(readings, adjustments)]), params)
        ref_one = replay_with_likelihood(readings, adjustments, params)[1]
        assert one == pytest.approx(ref_one, rel=1e-9, abs=1e-9)


def test_lean_likelihood_rejects_what_replay_rejects():
    with pytest.raises(ValueError):
        compile_histories([([Reading(0.0, math.nan, LASER)], [])])
    with pytest.raises(ValueError):
        compile_histories([([Reading(0.0, 0.001, LASER)], [Adjustment(1.0, math.inf)])])
    compiled = compile_histories([([Reading(0.0, 0.001, "feeler_gauge")], [])])
    with pytest.raises(ValueError, match="unknown measurement method"):
        compiled_log_likelihood(compiled, DEFAULT_PARAMS)


def test_fit_params_reports_the_reference_likelihood_of_its_optimum(varied_fleet):
    fitted = fit_params(varied_fleet)
    assert fitted.fitted
    reference = fleet_log_likelihood(varied_fleet, fitted)
    assert fitted.fit_log_likelihood == pytest.approx(reference, rel=1e-9, abs=0)
    assert reference > fleet_log_likelihood(varied_fleet, DEFAULT_PARAMS)
