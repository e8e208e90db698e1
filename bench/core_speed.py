"""Speed of two pure pieces the tests used to time with wall-clock asserts (now here, so a loaded
CI machine cannot fail a test on speed).

In one run, each against a baseline measured in the same run:
  1. ``core.estimation.forecast`` on a 40-reading axis (the state the unit test builds) against
     ``replay`` of the same 40 readings: the forecast's Monte Carlo first passage should cost no
     more than a few full replays (earlier goal: < 50 ms a forecast on an idle machine);
  2. ``sim.wear.simulate_fleet`` of 12 heads × 2 years against 1 head × 2 years: the demo fleet's
     cost should grow about linearly with heads (earlier goal: < 2 s for 12 heads).

    .venv/bin/python bench/core_speed.py [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from datetime import UTC, datetime

import numpy as np

from shimcast.core.estimation import DEFAULT_PARAMS, Reading, forecast, replay
from shimcast.sim.wear import simulate_fleet

AS_OF = datetime(2026, 3, 1, 8, 0, tzinfo=UTC)


def _median_s(work, repeats: int) -> float:
    work()  # warm-up
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        work()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    rng = np.random.default_rng(3)
    readings = [
        Reading(
            i * 10.0, 0.001 + 8e-6 * i * 10.0 + 1e-4 * rng.standard_normal(), "laser_interferometer"
        )
        for i in range(40)
    ]
    state = replay(readings, [], DEFAULT_PARAMS)
    forecast_s = _median_s(lambda: forecast(state, DEFAULT_PARAMS, 0.005, 390.0), args.repeats)
    replay_s = _median_s(lambda: replay(readings, [], DEFAULT_PARAMS), args.repeats)
    print(
        f"forecast {forecast_s * 1e3:.1f} ms, replay of 40 readings {replay_s * 1e3:.1f} ms: "
        f"ratio {forecast_s / replay_s:.2f} (median of {args.repeats})"
    )

    repeats = max(1, args.repeats // 2)
    fleet_s = _median_s(lambda: simulate_fleet(seed=3, as_of=AS_OF, n_heads=12, years=2.0), repeats)
    one_s = _median_s(lambda: simulate_fleet(seed=3, as_of=AS_OF, n_heads=1, years=2.0), repeats)
    print(
        f"simulate_fleet 12 heads {fleet_s:.2f} s, 1 head {one_s:.3f} s: "
        f"ratio {fleet_s / one_s:.1f} (12 = linear; median of {repeats})"
    )


if __name__ == "__main__":
    main()
