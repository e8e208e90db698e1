"""Motor-current features: daily friction current and duty, tracked with a local-level filter.

A rise of the friction current after a shim change is the over-preload signal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shimcast.core.units import SECONDS_PER_DAY

MIN_STEADY_SAMPLES = 5


@dataclass(frozen=True)
class DailyFriction:
    t_day: float  # start of the (UTC) day, days since the epoch
    friction_current_a: float | None  # median |I| at near-constant velocity
    duty_a_deg: float | None  # sum |I_k| * |pos_k - pos_{k-1}|
    n_samples: int
    n_steady: int


def _as_array(values: Sequence[float] | np.ndarray | None) -> np.ndarray | None:
    return None if values is None else np.asarray(values, dtype=float)


def daily_friction_features(
    t_s: Sequence[float] | np.ndarray,
    current_a: Sequence[float] | np.ndarray,
    velocity_deg_s: Sequence[float] | np.ndarray | None = None,
    position_deg: Sequence[float] | np.ndarray | None = None,
    min_speed_deg_s: float = 0.5,
    max_accel_deg_s2: float = 1.0,
) -> list[DailyFriction]:
    """Per-day features from motor-current samples.

    Steady samples: |v| >= min_speed and |dv/dt| <= max_accel (v from position by finite
    differences when velocity is missing).  friction = median(|I|) over steady samples (None
    with fewer than 5); duty = sum |I_k| |pos_k - pos_(k-1)| (|v| dt without positions).
    """
    t = np.asarray(t_s, dtype=float)
    current = np.asarray(current_a, dtype=float)
    vel = _as_array(velocity_deg_s)
    pos = _as_array(position_deg)
    if current.shape != t.shape or any(a is not None and a.shape != t.shape for a in (vel, pos)):
        raise ValueError("t_s, current_a, velocity_deg_s and position_deg must have one length")
    # Gateways send finite samples in time order; only then can the copies below be skipped.
    ordered = t.size and bool(np.all(np.diff(t) > 0))
    if not (ordered and np.isfinite(t).all() and np.isfinite(current).all()):
        ok = np.isfinite(t) & np.isfinite(current)
        order = np.argsort(t[ok], kind="stable")
        t, current = t[ok][order], current[ok][order]
        vel = None if vel is None else vel[ok][order]
        pos = None if pos is None else pos[ok][order]
        keep = np.concatenate([[True], np.diff(t) > 0]) if t.size else np.zeros(0, bool)
        t, current = t[keep], current[keep]
        vel = None if vel is None else vel[keep]
        pos = None if pos is None else pos[keep]

    days = np.floor(t / SECONDS_PER_DAY)
    # Sorted by time, so each day is one contiguous slice.
    bounds = np.flatnonzero(np.diff(days)) + 1
    starts = np.concatenate([[0], bounds]) if t.size else np.zeros(0, int)
    stops = np.concatenate([bounds, [t.size]]) if t.size else np.zeros(0, int)
    out: list[DailyFriction] = []
    for start, stop in zip(starts, stops, strict=True):
        day = days[start]
        sel = slice(start, stop)
        td, id_ = t[sel], np.abs(current[sel])
        pd = None if pos is None else pos[sel]
        if vel is not None:
            vd = vel[sel]
        elif pd is not None and td.size >= 2:
            vd = np.gradient(pd, td)
        else:
            vd = None
        n_steady = 0
        friction = None
        if vd is not None and td.size >= 2:
            accel = np.gradient(vd, td)
            steady = (
                np.isfinite(vd)
                & np.isfinite(accel)
                & (np.abs(vd) >= min_speed_deg_s)
                & (np.abs(accel) <= max_accel_deg_s2)
            )
            n_steady = int(steady.sum())
            if n_steady >= MIN_STEADY_SAMPLES:
                friction = float(np.median(id_[steady]))
        duty = None
        if pd is not None and td.size >= 2:
            dpos = np.abs(np.diff(pd))
            good = np.isfinite(dpos)
            duty = float(np.sum(id_[1:][good] * dpos[good]))
        elif vd is not None and td.size >= 2:
            dpos = np.abs(0.5 * (vd[1:] + vd[:-1])) * np.diff(td)
            good = np.isfinite(dpos)
            duty = float(np.sum(id_[1:][good] * dpos[good]))
        out.append(DailyFriction(float(day), friction, duty, int(td.size), n_steady))
    return out


@dataclass
class FrictionTrack:
    t_day: np.ndarray
    friction_a: np.ndarray  # daily measured friction current
    level_a: np.ndarray  # filtered local level
    sigma_a: np.ndarray
    q_a2_per_day: float
    r_a2: float


def track_friction(
    features: Sequence[DailyFriction], q_a2_per_day: float | None = None, r_a2: float | None = None
) -> FrictionTrack | None:
    """Local-level Kalman filter x_k = x_(k-1) + w (Var q dt), z_k = x_k + v (Var r).

    Defaults: r from the MAD of day-to-day differences, r = (1.4826 MAD)^2 / 2, q = r / 100 per
    day.  None without any day that has a friction value.
    """
    pts = [(f.t_day, f.friction_current_a) for f in features if f.friction_current_a is not None]
    if not pts:
        return None
    pts.sort()
    t = np.array([p[0] for p in pts], dtype=float)
    z = np.array([p[1] for p in pts], dtype=float)
    if r_a2 is None:
        if z.size >= 3:
            d = np.diff(z)
            mad = float(np.median(np.abs(d - np.median(d))))
            r_a2 = (1.4826 * mad) ** 2 / 2.0
        else:
            r_a2 = 0.0
        if r_a2 <= 0.0:
            r_a2 = max((0.02 * float(np.median(np.abs(z)))) ** 2, 1e-12)
    if q_a2_per_day is None:
        q_a2_per_day = r_a2 / 100.0
    level = np.empty_like(z)
    var = np.empty_like(z)
    x, p = z[0], r_a2
    level[0], var[0] = x, p
    for i in range(1, z.size):
        p += q_a2_per_day * (t[i] - t[i - 1])
        gain = p / (p + r_a2)
        x += gain * (z[i] - x)
        p *= 1.0 - gain
        level[i], var[i] = x, p
    return FrictionTrack(t, z, level, np.sqrt(var), float(q_a2_per_day), float(r_a2))


@dataclass(frozen=True)
class FrictionRise:
    share: float  # (after / before) - 1
    sigma_share: float
    before_a: float
    after_a: float
    n_before: int
    n_after: int


def friction_rise_after(
    track: FrictionTrack, t_day: float, window_days: float = 30.0
) -> FrictionRise | None:
    """Relative rise of the mean daily friction in (t, t + window] over [t - window, t).

    share = m_after / m_before - 1, sigma by the delta method from the standard errors of the
    two means.  None unless both windows have at least two days.
    """
    before = track.friction_a[(track.t_day < t_day) & (track.t_day >= t_day - window_days)]
    after = track.friction_a[(track.t_day > t_day) & (track.t_day <= t_day + window_days)]
    if before.size < 2 or after.size < 2:
        return None
    mb, ma = float(before.mean()), float(after.mean())
    if mb <= 0.0:
        return None
    se_b = float(before.std(ddof=1)) / math.sqrt(before.size)
    se_a = float(after.std(ddof=1)) / math.sqrt(after.size)
    ratio = ma / mb
    sigma = ratio * math.sqrt((se_a / ma) ** 2 + (se_b / mb) ** 2) if ma > 0 else se_a / mb
    return FrictionRise(ratio - 1.0, sigma, mb, ma, int(before.size), int(after.size))
