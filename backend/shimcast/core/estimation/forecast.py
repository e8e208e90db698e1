"""Adjustment-date forecast: first passage of the 20 °C backlash through the limit.

From the state (b, g) ~ N(x, P) the backlash at tau days ahead follows the integrated random walk
    b(tau) = b + g tau + w(tau),  Var = P_bb + 2 tau P_bg + tau^2 P_gg + q tau^3 / 3.
The due-date distribution (first tau with b(tau) >= limit) is estimated by a seeded, vectorised
Monte Carlo of the exact discretisation of that process on a grid (crossing time linearly
interpolated inside a grid cell).  The paths are a mixture of the two wear models: a share mu
(the accelerating model's probability) starts from that model's (b, g, a) and adds max(a, 0)
per day to the growth, the rest from the steady model's (b, g).  The fan gives the quantiles of the
moment-matched Gaussian of that mixture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .kalman import (
    AxisFilterState,
    accel_process_noise,
    accel_transition,
    process_noise,
    transition,
)
from .params import FilterParams

Z90 = 1.2815515655446004  # standard normal 90% quantile
PLAN_WITHIN_DAYS = 30.0
DUE_WITHIN_DAYS = 7.0
N_GRID = 80
N_FAN = 48
FAN_MAX_DAYS = 2 * 365.0  # the fan's reach; a backlash is never below 0, so P10 is clipped there

Status = Literal["unknown", "ok", "plan", "review", "due", "overdue"]
STATUS_RANK: dict[str, int] = {
    "unknown": 0,
    "ok": 1,
    "plan": 2,
    "review": 3,
    "due": 4,
    "overdue": 5,
}
"""Severity order of the statuses (overdue > due > review > plan > ok > unknown)."""


@dataclass
class Forecast:
    as_of_day: float
    backlash_deg: float
    backlash_sigma_deg: float
    growth_deg_per_day: float
    growth_sigma_deg_per_day: float
    limit_deg: float
    due_p10_day: float | None
    due_p50_day: float | None
    due_p90_day: float | None
    due_reason: str | None
    thermal_deg_per_k: float | None
    n_readings: int = 0
    # P(wear accelerates) = mu * Phi(a / sigma_a) (mu: the accelerating model's probability,
    # also its share of the paths) and that model's acceleration a.
    accel_probability: float = 0.0
    accel_deg_per_day2: float | None = None
    n_suspects: int = 0
    fan_t_day: list[float] = field(default_factory=list)
    fan_p10_deg: list[float] = field(default_factory=list)
    fan_p50_deg: list[float] = field(default_factory=list)
    fan_p90_deg: list[float] = field(default_factory=list)


def _marginal(b: float, g: float, P2: np.ndarray, q: float, tau: np.ndarray):
    mean = b + g * tau
    var = P2[0, 0] + 2.0 * tau * P2[0, 1] + tau**2 * P2[1, 1] + q * tau**3 / 3.0
    return mean, np.sqrt(np.clip(var, 0.0, None))


def _sqrt_psd(C: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (C + C.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def _crossing_times(
    mean: np.ndarray,
    cov: np.ndarray,
    q: float,
    limit: float,
    t_end: float,
    n_paths: int,
    seed: int,
) -> np.ndarray:
    """Monte Carlo first-passage times (days from as_of; +inf if no crossing by t_end).

    ``mean``/``cov``: (b, g) or (b, g, a); with an acceleration a each path's growth also rises
    by max(a, 0) per day (the accelerating model: wear that speeds up, never slows below the
    random walk)."""
    rng = np.random.default_rng(seed)
    dt = t_end / N_GRID
    if n_paths <= 0:
        return np.empty(0)
    dim = len(mean)
    x0 = np.asarray(mean) + rng.standard_normal((n_paths, dim)) @ _sqrt_psd(cov).T
    # Exact increments of the integrated random walk over dt, by the Cholesky factor of
    # q [[dt^3/3, dt^2/2], [dt^2/2, dt]]: w_b = l00 e1, w_g = l10 e1 + l11 e2.
    l00 = math.sqrt(q * dt**3 / 3.0)
    l10 = math.sqrt(3.0 * q * dt) / 2.0
    l11 = math.sqrt(q * dt / 4.0)
    # float32 paths: increments are ~1e-5 deg, float32 resolves ~1e-10 deg at these levels.
    e = rng.standard_normal((2, n_paths, N_GRID), dtype=np.float32)
    x0 = x0.astype(np.float32)
    growth = np.cumsum(l10 * e[0] + l11 * e[1], axis=1)
    growth += x0[:, 1:2]
    step = growth * dt
    step[:, 1:] = step[:, :-1]
    step[:, 0] = x0[:, 1] * dt
    step += l00 * e[0]
    if dim == 3:
        # b gains the integral of a t over each cell: a dt^2 (k + 1/2).
        accel = np.clip(x0[:, 2:3], 0.0, None)
        step += accel * (dt * dt * (np.arange(N_GRID, dtype=np.float32) + 0.5))
    level = np.empty((n_paths, N_GRID + 1), dtype=np.float32)
    level[:, 0] = x0[:, 0]
    np.cumsum(step, axis=1, out=level[:, 1:])
    level[:, 1:] += x0[:, 0:1]
    above = level >= np.float32(limit)
    crossed = above.any(axis=1)
    first = np.argmax(above, axis=1)
    times = np.full(n_paths, np.inf)
    at0 = crossed & (first == 0)
    times[at0] = 0.0
    mid = crossed & (first > 0)
    i = first[mid]
    rows = np.flatnonzero(mid)
    lo, hi = level[rows, i - 1], level[rows, i]
    frac = np.clip((limit - lo) / np.where(hi > lo, hi - lo, 1.0), 0.0, 1.0)
    times[mid] = (i - 1 + frac) * dt
    return times


@dataclass(frozen=True)
class _Model:
    """One member of the forecast mixture: mean/cov of (b, g) or (b, g, a), q, weight."""

    mean: np.ndarray
    cov: np.ndarray
    q: float
    weight: float

    def marginal(self, tau: np.ndarray):
        """Gaussian marginal of b(tau) = b + g tau (+ a tau^2/2) + w(tau)."""
        if len(self.mean) == 2:
            return _marginal(self.mean[0], self.mean[1], self.cov, self.q, tau)
        v = np.stack([np.ones_like(tau), tau, tau * tau / 2.0])
        mean = self.mean @ v
        var = np.einsum("it,ij,jt->t", v, self.cov, v) + self.q * tau**3 / 3.0
        return mean, np.sqrt(np.clip(var, 0.0, None))


def _predicted(x: np.ndarray, P: np.ndarray, dt: float, params: FilterParams):
    F = transition(dt)
    x = F @ x
    P = F @ P @ F.T + process_noise(dt, params)
    return x, 0.5 * (P + P.T)


def _mixture_marginal(models: list[_Model], tau: np.ndarray):
    """Mean and sd of the mixture of the models' Gaussian marginals (moment matched)."""
    mean = np.zeros_like(tau)
    second = np.zeros_like(tau)
    for m in models:
        mu, sd = m.marginal(tau)
        mean += m.weight * mu
        second += m.weight * (sd**2 + mu**2)
    return mean, np.sqrt(np.clip(second - mean**2, 0.0, None))


def _mixture_crossings(
    models: list[_Model], limit: float, t_end: float, n_paths: int, seed: int
) -> np.ndarray:
    counts = [round(m.weight * n_paths) for m in models[1:]]
    counts.insert(0, n_paths - sum(counts))
    times = [
        _crossing_times(m.mean, m.cov, m.q, limit, t_end, n, seed + i)
        for i, (m, n) in enumerate(zip(models, counts, strict=True))
    ]
    return np.sort(np.concatenate(times))


BAND_LEAD_EDGES_DAYS = (20.0, 60.0)
"""Edges of the P50-lead buckets (P50 - as_of, days) that FilterParams.band_scale_by_lead
calibrates separately: near the geometric means of the 10/30/90-day crossing horizons."""


def lead_bucket(lead_days: float) -> int:
    """Index into FilterParams.band_scale_by_lead for a P50 ``lead_days`` after as_of."""
    return sum(lead_days >= e for e in BAND_LEAD_EDGES_DAYS)


def _scaled_band(p10: float, p50: float, p90: float, scales: tuple[float, ...]):
    """P10/P90 (days after as_of) moved towards P50 by s, the scale of P50's lead bucket:
    P10' = P50 - s (P50 - P10), P90' = P50 + s (P90 - P50); s = 1 leaves them."""
    s = scales[lead_bucket(p50)]
    if s == 1.0:
        return p10, p90
    return p50 - s * (p50 - p10), p50 + s * (p90 - p50)


def forecast(
    state: AxisFilterState | None,
    params: FilterParams,
    limit_deg: float,
    as_of_day: float,
    horizon_days: float = 5 * 365,
    n_paths: int = 4000,
    seed: int = 0,
) -> Forecast | None:
    """Due-date quantiles (P10/P50/P90, as days) and a fan; None only if there is no state.

    due_reason: "insufficient_data" (fewer than min_readings_forecast used readings),
    "no_growth" (P50 beyond the horizon with g <= 0), "beyond_horizon" (P50 crossing later
    than horizon_days).  A positive growth always gives a due date from the paths, however
    uncertain: an uncertain trend is shown as a wide P10-P90 band, never hidden.
    Backlash already above the limit: P10 = P50 = as_of (due now); P90 from the paths that start
    below the limit (None if a tenth of them never cross within a year).
    P90 alone beyond the horizon is reported as None with P10/P50 set.
    P10 and P90 are then moved towards P50 by ``params.band_scale_by_lead`` (1 unless
    calibrated on the fleet's crossings by ``fit_accel_model``; :func:`_scaled_band`).
    """
    if state is None:
        return None
    dt = max(as_of_day - state.t_day, 0.0)
    x, P = _predicted(state.x, state.P, dt, params)
    b, g = float(x[0, 0]), float(x[1, 0])
    P2 = P[:2, :2].copy()
    b_sd = math.sqrt(max(P2[0, 0], 0.0))
    g_sd = math.sqrt(max(P2[1, 1], 0.0))
    q = params.q_deg2_per_day3
    k_prior_var = params.thermal_prior_sigma_deg_per_k**2
    thermal = float(x[2, 0]) if P[2, 2] <= 0.25 * k_prior_var else None
    mu = float(state.accel_probability) if state.accel_x is not None else 0.0
    models = [_Model(np.array([b, g]), P2, q, 1.0 - mu)]
    accel = None
    if state.accel_x is not None:
        F = accel_transition(dt)
        ax = F @ state.accel_x
        aP = F @ state.accel_P @ F.T + accel_process_noise(dt, params)
        idx = [0, 1, 3]
        accel = float(ax[3, 0])
        models.append(_Model(ax[idx, 0].copy(), aP[np.ix_(idx, idx)].copy(), q, mu))
        # P(wear accelerates) = mu * P(a > 0 | accelerating model); the steady model has a = 0.
        a_sd = math.sqrt(max(float(aP[3, 3]), 0.0))
        p_accel = mu * (0.5 * math.erfc(-accel / (a_sd * math.sqrt(2.0))) if a_sd > 0 else 0.0)
    else:
        p_accel = 0.0

    def make(p10, p50, p90, reason, fan_end) -> Forecast:
        tau = np.linspace(0.0, min(max(fan_end - as_of_day, 1.0), FAN_MAX_DAYS), N_FAN)
        mean, sd = _mixture_marginal(models, tau)
        return Forecast(
            as_of_day=float(as_of_day),
            backlash_deg=b,
            backlash_sigma_deg=b_sd,
            growth_deg_per_day=g,
            growth_sigma_deg_per_day=g_sd,
            limit_deg=float(limit_deg),
            due_p10_day=p10,
            due_p50_day=p50,
            due_p90_day=p90,
            due_reason=reason,
            thermal_deg_per_k=thermal,
            n_readings=state.n_readings,
            accel_probability=p_accel,
            accel_deg_per_day2=accel,
            n_suspects=len(state.suspect_t_day),
            fan_t_day=[float(v) for v in as_of_day + tau],
            fan_p10_deg=[float(v) for v in np.clip(mean - Z90 * sd, 0.0, None)],
            fan_p50_deg=[float(v) for v in mean],
            fan_p90_deg=[float(v) for v in mean + Z90 * sd],
        )

    default_fan_end = as_of_day + min(horizon_days, 365.0)
    scales = params.band_scale_by_lead
    if state.n_used < params.min_readings_forecast:
        return make(None, None, None, "insufficient_data", default_fan_end)
    if b > limit_deg:
        # Estimated above the limit: due now (P50), but the estimate is uncertain, so P90 comes
        # from the same first-passage paths: those that start below the limit cross later.
        t_end = min(horizon_days, 365.0)
        times = _mixture_crossings(models, limit_deg, t_end, n_paths, seed)
        p90 = _scaled_band(0.0, 0.0, times[min(int(0.9 * n_paths), n_paths - 1)], scales)[1]
        p90_day = as_of_day + float(p90) if math.isfinite(p90) else None
        return make(as_of_day, as_of_day, p90_day, None, as_of_day + 90.0)

    # Grid end: where the mixture's marginal is above the limit with 99.5% (or the horizon).
    tau = np.geomspace(1.0, horizon_days, 200)
    mean, sd = _mixture_marginal(models, tau)
    above = (mean - 2.5758 * sd) >= limit_deg
    t_end = float(min(horizon_days, 1.25 * tau[np.argmax(above)])) if above.any() else horizon_days
    times = _mixture_crossings(models, limit_deg, t_end, n_paths, seed)
    p10, p50, p90 = (times[min(int(p * n_paths), n_paths - 1)] for p in (0.1, 0.5, 0.9))
    if math.isfinite(p50):
        p10, p90 = _scaled_band(p10, p50, p90, scales)
    if not math.isfinite(p50) or p50 > horizon_days:
        reason = "no_growth" if g <= 0.0 else "beyond_horizon"
        return make(None, None, None, reason, default_fan_end)
    p90_day = as_of_day + p90 if math.isfinite(p90) and p90 <= horizon_days else None
    fan_end = as_of_day + 1.1 * (p90 if p90_day is not None else t_end)
    return make(as_of_day + p10, as_of_day + p50, p90_day, None, fan_end)


def axis_status(
    forecast_: Forecast | None, n_readings: int, as_of_day: float, min_readings: int = 2
) -> Status:
    """unknown (no forecast or < min_readings readings), overdue (estimated backlash above the
    limit), due (P50 within 7 days), review (a suspect reading awaits confirmation: the latest
    readings disagree with the estimate, re-measure), plan (P10 within 30 days), else ok."""
    if forecast_ is None or n_readings < min_readings:
        return "unknown"
    if forecast_.backlash_deg > forecast_.limit_deg:
        return "overdue"
    if forecast_.due_p50_day is not None and forecast_.due_p50_day - as_of_day <= DUE_WITHIN_DAYS:
        return "due"
    if forecast_.n_suspects > 0:
        return "review"
    if forecast_.due_p10_day is not None and forecast_.due_p10_day - as_of_day <= PLAN_WITHIN_DAYS:
        return "plan"
    return "ok"
