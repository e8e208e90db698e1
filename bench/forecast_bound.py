"""How good can a due date made h days before the crossing be, on the real curves?

The P50 error of a forecast made ``h`` days before the true crossing ``t_c`` splits into the
level's error and the growth's: with level estimate ``b̂`` and the true mean growth over the
remaining days ``G = (L - b(t_c - h)) / h``, the crossing is forecast at
``t_c - h + max(L - b̂, 0) / G``, so

    |P50 error| = h · |b(t_c - h) - b̂| / (L - b(t_c - h))      (capped at h when b̂ >= L)

i.e. the level's error measured in units of the wear still left.  This bench gives the growth
away (the true G) and asks how well the level must be known to meet a median error target:

    filter level    b̂ = the fitted filter's level at t_c - h (ours, the forecast bench's fit);
    shape n         an oracle that knows the curve's exact shape over its last n readings, so
                    each of them, corrected by the true wear since, is an unbiased reading of
                    b(t_c - h): b̂ = Σ w_i (z_i - (b(t_i) - b(t_c - h))) / Σ w_i, w_i = 1/σ_i²,
                    i.e. the best any estimator can do from those n readings.

Curves, readings, noise and folds as in ``bench/forecast_accuracy.py --data phm`` (same seed,
same draws).  "LS10" is that bench's baseline, whose median error sets the issue's goal
(0.6 × LS10).  Prints the median |P50 error| per horizon for each row.

    .venv/bin/python bench/forecast_bound.py [--seed N] [--reps N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from forecast_accuracy import (
    HORIZONS_DAYS,
    LIMIT_DEG,
    PHM_DAYS_PER_CUT,
    PHM_UM_PER_DEG,
    fit_both,
    kalman_due,
    ls_due,
    phm_axis,
    phm_curves,
    today_estimation,
)

from shimcast.core.estimation import DEFAULT_PARAMS, replay

SHAPE_READINGS = (1, 2, 3, 5, 10, 20)


def true_level(cut: np.ndarray, wear_um: np.ndarray, t_day: float) -> float:
    """b(t) in degrees, linear between the curve's cuts."""
    return float(np.interp(t_day, PHM_DAYS_PER_CUT * cut, wear_um / PHM_UM_PER_DEG))


def error_days(h: float, level_true: float, level_est: float) -> float:
    """|P50 error| with the true remaining growth (module docstring)."""
    left = LIMIT_DEG - level_true
    if level_est >= LIMIT_DEG:
        return h
    return h * abs(level_true - level_est) / left


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--reps", type=int, default=10, help="noise draws per curve")
    args = parser.parse_args()
    started = time.perf_counter()
    rng = np.random.default_rng(args.seed)
    curves = phm_curves()
    # The same draws as forecast_accuracy.run_phm (same rng, same order).
    axes = [(c, cut, w, phm_axis(cut, w, rng)) for _, c, cut, w in curves for _ in range(args.reps)]
    est = today_estimation()
    rows: dict[str, dict[int, list[float]]] = {}

    def add(name: str, h: int, err: float) -> None:
        rows.setdefault(name, {k: [] for k in HORIZONS_DAYS})[h].append(err)

    for held_out in ("c1", "c4", "c6"):
        ours, _ = fit_both([a for c, _, _, a in axes if c != held_out], est)
        for c, cut, wear, axis in axes:
            if c != held_out:
                continue
            as_ofs = {h: axis.t_cross_day - h for h in HORIZONS_DAYS}
            dues = kalman_due(axis, ours, list(as_ofs.values()))
            for h, as_of in as_ofs.items():
                b_true = true_level(cut, wear, as_of)
                seen = [r for r in axis.readings if r.t_day <= as_of]
                state = replay(seen, [], ours)
                b_filter = state.backlash_deg + state.growth_deg_per_day * (as_of - state.t_day)
                add("filter level, true growth", h, error_days(h, b_true, b_filter))
                for n in SHAPE_READINGS:
                    last = seen[-n:]
                    w = np.array([DEFAULT_PARAMS.method_sigma_deg[r.method] ** -2 for r in last])
                    corrected = np.array(
                        [r.backlash_deg - (true_level(cut, wear, r.t_day) - b_true) for r in last]
                    )
                    b_shape = float(np.sum(w * corrected) / np.sum(w))
                    add(
                        f"shape known over the last {n:>2} readings",
                        h,
                        error_days(h, b_true, b_shape),
                    )
                due = dues[as_of]
                add("ours (forecast bench)", h, abs(due[1] - axis.t_cross_day) if due else np.inf)
                ls = ls_due(axis, as_of)
                add("LS10", h, abs(ls[1] - axis.t_cross_day) if ls else np.inf)

    print(
        f"PHM 2010 real curves: 9 flutes x {args.reps} draws, seed {args.seed}; "
        "median |P50 error| (days)"
    )
    print(f"{'row':<42}" + "".join(f"{h:>7} d" for h in HORIZONS_DAYS))
    for name, by_h in rows.items():
        print(f"{name:<42}" + "".join(f"{np.median(by_h[h]):>9.1f}" for h in HORIZONS_DAYS))
    ls10 = rows["LS10"]
    print(
        f"{'goal: 0.6 x LS10':<42}"
        + "".join(f"{0.6 * np.median(ls10[h]):>9.1f}" for h in HORIZONS_DAYS)
    )
    print(f"{time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
