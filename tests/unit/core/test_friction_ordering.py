"""daily_friction_features: the in-order fast path gives what the general path gives."""

import numpy as np

from shimcast.core.estimation import daily_friction_features


def test_shuffled_and_ordered_samples_give_the_same_days():
    rng = np.random.default_rng(3)
    n = 20_000
    t = 1_780_000_000.0 + np.sort(rng.uniform(0, 3 * 86_400, n))
    velocity = np.where(rng.random(n) < 0.7, 2.0, 0.0)
    position = np.cumsum(velocity * np.diff(t, prepend=t[0]))
    current = 1.0 + 0.1 * rng.standard_normal(n) + 0.3 * (velocity > 0)
    ordered = daily_friction_features(t, current, velocity, position)
    order = rng.permutation(n)
    shuffled = daily_friction_features(t[order], current[order], velocity[order], position[order])
    assert len(ordered) == 4 and ordered == shuffled
    days, counts = np.unique(np.floor(t / 86_400), return_counts=True)
    assert [day.t_day for day in ordered] == days.tolist()
    assert [day.n_samples for day in ordered] == counts.tolist()
    # Day one by the docstring's definition: median |I| where |v| >= 0.5 and |dv/dt| <= 1.
    first = np.floor(t / 86_400) == days[0]
    v, accel = velocity[first], np.gradient(velocity[first], t[first])
    steady = (np.abs(v) >= 0.5) & (np.abs(accel) <= 1.0)
    assert ordered[0].friction_current_a == np.median(np.abs(current[first][steady]))
