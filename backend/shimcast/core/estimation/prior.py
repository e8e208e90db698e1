"""Empirical-Bayes growth prior for a new axis from the fleet's axes of the same drive type.

With the fitted growths g_1..g_n of n fleet axes (their current estimates, deg/day):

    mean  = (n ḡ + n0 g_0) / (n + n0),
    var   = s² (1 + 1/n) + σ_0² n0 / (n + n0)        (s² the sample variance of the g_i),

where (g_0, σ_0) is the wide young-fleet default and n0 = ``pseudo_axes``: the fleet's spread
plus the uncertainty of its mean, widened by a share of the default that vanishes as the fleet
grows.  Fewer than ``min_axes`` axes: the default unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from .params import FilterParams

MIN_FLEET_AXES = 3
PSEUDO_AXES = 3.0


def fleet_growth_prior(
    growths_deg_per_day: Iterable[float],
    params: FilterParams,
    min_axes: int = MIN_FLEET_AXES,
    pseudo_axes: float = PSEUDO_AXES,
) -> FilterParams:
    """``params`` with growth_prior_deg_per_day / growth_prior_sigma_deg_per_day from the fleet."""
    g = [float(v) for v in growths_deg_per_day if v is not None and math.isfinite(v)]
    n = len(g)
    if n < min_axes:
        return params
    g0, s0 = params.growth_prior_deg_per_day, params.growth_prior_sigma_deg_per_day
    mean_g = sum(g) / n
    var_g = sum((v - mean_g) ** 2 for v in g) / (n - 1)
    mean = (n * mean_g + pseudo_axes * g0) / (n + pseudo_axes)
    var = var_g * (1.0 + 1.0 / n) + s0 * s0 * pseudo_axes / (n + pseudo_axes)
    return params.with_updates(
        growth_prior_deg_per_day=mean, growth_prior_sigma_deg_per_day=math.sqrt(var)
    )
