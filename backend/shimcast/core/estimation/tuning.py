"""Noise levels by maximum likelihood over the fleet's histories.

Maximises sum over axes and readings of the (Huberised) innovation log-likelihood
    l = -1/2 * (log(2 pi S_i) + min(y_i^2 / S_i, gate))
over theta = (log q, log s_m for each method with enough readings), R_m = sigma_m^2 * s_m,
with Nelder-Mead.  Too few readings: the base (default) parameters are returned unchanged.

The optimiser's evaluations use the lean scalar filter of :mod:`.likelihood` (histories compiled
once, ~1 µs a reading); ``fleet_log_likelihood`` is the filterpy reference it is tested against.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

import numpy as np
from scipy.optimize import minimize

from .kalman import Adjustment, Reading, replay_with_likelihood
from .likelihood import compile_histories, compiled_log_likelihood
from .params import DEFAULT_PARAMS, FilterParams

MIN_FLEET_READINGS = 40
MIN_AXES = 2
MIN_AXIS_READINGS = 5
MIN_METHOD_READINGS = 20
LOG_BOUND = math.log(1e4)
SCALE_LOG_BOUND = math.log(1e2)


def fleet_log_likelihood(
    histories: Sequence[tuple[Sequence[Reading], Sequence[Adjustment]]], params: FilterParams
) -> float:
    """Sum of ``replay_with_likelihood`` over the histories (filterpy reference path)."""
    return float(sum(replay_with_likelihood(r, a, params)[1] for r, a in histories))


def fit_params(
    histories: Sequence[tuple[Sequence[Reading], Sequence[Adjustment]]],
    base: FilterParams = DEFAULT_PARAMS,
    max_evaluations: int = 400,
) -> FilterParams:
    """Fit q and per-method variance scales; ``base`` when the fleet is too young."""
    histories = [(list(r), list(a)) for r, a in histories]
    n_total = sum(len(r) for r, _ in histories)
    n_axes = sum(1 for r, _ in histories if len(r) >= MIN_AXIS_READINGS)
    if n_total < MIN_FLEET_READINGS or n_axes < MIN_AXES:
        return base
    counts = Counter(reading.method for r, _ in histories for reading in r)
    methods = sorted(m for m, c in counts.items() if c >= MIN_METHOD_READINGS)
    compiled = compile_histories(histories)

    def params_of(theta: np.ndarray) -> FilterParams:
        scale = dict(base.method_variance_scale)
        for m, v in zip(methods, theta[1:], strict=True):
            scale[m] = base.method_variance_scale.get(m, 1.0) * math.exp(v)
        return base.with_updates(
            q_deg2_per_day3=base.q_deg2_per_day3 * math.exp(theta[0]), method_variance_scale=scale
        )

    bounds = [(-LOG_BOUND, LOG_BOUND)] + [(-SCALE_LOG_BOUND, SCALE_LOG_BOUND)] * len(methods)

    def objective(theta: np.ndarray) -> float:
        theta = np.clip(theta, [b[0] for b in bounds], [b[1] for b in bounds])
        return -compiled_log_likelihood(compiled, params_of(theta))

    dim = 1 + len(methods)
    start = np.zeros(dim)
    simplex = np.vstack([start] + [start + 1.5 * np.eye(dim)[i] for i in range(dim)])
    res = minimize(
        objective,
        start,
        method="Nelder-Mead",
        bounds=bounds,
        options={
            "initial_simplex": simplex,
            "xatol": 0.05,
            "fatol": 0.05,
            "maxfev": max_evaluations,
        },
    )
    theta = np.clip(res.x, [b[0] for b in bounds], [b[1] for b in bounds])
    best = -float(res.fun)
    if not math.isfinite(best):
        return base
    return params_of(theta).with_updates(
        fitted=True, n_fit_readings=n_total, fit_log_likelihood=best
    )
