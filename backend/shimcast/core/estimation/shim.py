"""Learned shim sensitivity from past adjustments."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

MIN_WELL_DETERMINED_N = 3
MAX_WELL_DETERMINED_REL_SE = 0.25
MIN_REMOVED_DEG = 1e-9


@dataclass(frozen=True)
class ShimSensitivity:
    mm_per_deg: float
    sigma_mm_per_deg: float
    n: int
    well_determined: bool


def fit_shim_sensitivity(
    adjustments: Iterable[tuple[float, float | None, float | None]],
) -> ShimSensitivity | None:
    """Least squares through the origin of shim change on backlash removed.

    With x_i = before_i - after_i (deg) and y_i = shim_change_i (mm):
        s = sum(x y) / sum(x^2),  sigma_s = sqrt(sum((y - s x)^2) / (n - 1) / sum(x^2)).
    Entries without before/after or with |x| ~ 0 are skipped; None if fewer than two remain.
    well_determined: n >= 3 and sigma_s / |s| <= 25 %.
    """
    xs: list[float] = []
    ys: list[float] = []
    for shim_change_mm, before_deg, after_deg in adjustments:
        if before_deg is None or after_deg is None:
            continue
        x = float(before_deg) - float(after_deg)
        y = float(shim_change_mm)
        if not (math.isfinite(x) and math.isfinite(y)) or abs(x) < MIN_REMOVED_DEG:
            continue
        xs.append(x)
        ys.append(y)
    n = len(xs)
    if n < 2:
        return None
    sxx = sum(x * x for x in xs)
    slope = sum(x * y for x, y in zip(xs, ys, strict=True)) / sxx
    rss = sum((y - slope * x) ** 2 for x, y in zip(xs, ys, strict=True))
    sigma = math.sqrt(rss / (n - 1) / sxx)
    well = (
        n >= MIN_WELL_DETERMINED_N
        and slope != 0.0
        and sigma / abs(slope) <= (MAX_WELL_DETERMINED_REL_SE)
    )
    return ShimSensitivity(mm_per_deg=slope, sigma_mm_per_deg=sigma, n=n, well_determined=well)
