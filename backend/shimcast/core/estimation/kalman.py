"""Per-axis Kalman filter of worm-gear backlash with thermal state, gating and step detection.

State x = [b, g, k]^T (shape (3, 1)):
    b  backlash at the reference temperature 20 °C (deg)
    g  growth of b (deg/day)
    k  thermal sensitivity of the reading (deg/K)

Transition over dt days:  F = [[1, dt, 0], [0, 1, 0], [0, 0, 1]],
    Q = q * [[dt^3/3, dt^2/2, 0], [dt^2/2, dt, 0], [0, 0, 0]] + diag(0, 0, q_k * dt).
Measurement:  z = b + k * (T - 20) + v,  H = [1, 0, T - 20] (H = [1, 0, 0] without a temperature),
    v ~ N(0, R_method).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from filterpy.kalman import KalmanFilter, rts_smoother

from .params import REFERENCE_TEMPERATURE_C, FilterParams

DIM_X = 3
_LOG_2PI = math.log(2.0 * math.pi)
# filterpy's predict/update rebind (never mutate) their arrays, so a shallow copy of one
# template filter is an independent filter and saves the constructor's cost per reading.
_KF_TEMPLATE = KalmanFilter(dim_x=DIM_X, dim_z=1)


def _new_kf() -> KalmanFilter:
    return copy.copy(_KF_TEMPLATE)


@dataclass(frozen=True)
class Reading:
    t_day: float
    backlash_deg: float
    method: str
    temperature_c: float | None = None


@dataclass(frozen=True)
class Adjustment:
    """A shim change at ``t_day``. ``removed_deg`` is the backlash the shim change removes
    (converted by the caller with the axis's shim model); ``backlash_after_deg`` wins if given."""

    t_day: float
    removed_deg: float
    backlash_after_deg: float | None = None


@dataclass
class StepCandidate:
    """A pending "level step at ``readings[0]``" hypothesis, run alongside the no-step filter.

    ``readings``: every reading since the opening one (dicts t_day, z, dtemp_k, r and outlier =
    1.0 when the no-step filter gated it out); ``xs``/``Ps``: the candidate filter's posterior
    after each of them (the last is its current state); ``llr``: accumulated log-likelihood
    ratio of the readings after the opening one, candidate against no step.
    """

    readings: list[dict[str, float]]
    xs: list[np.ndarray]
    Ps: list[np.ndarray]
    llr: float = 0.0

    @property
    def start_day(self) -> float:
        return self.readings[0]["t_day"]

    def to_dict(self) -> dict[str, Any]:
        return {
            "readings": [{k: float(v) for k, v in e.items()} for e in self.readings],
            "xs": [[float(v) for v in x[:, 0]] for x in self.xs],
            "Ps": [[[float(v) for v in row] for row in P] for P in self.Ps],
            "llr": float(self.llr),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StepCandidate:
        return cls(
            readings=[{k: float(v) for k, v in e.items()} for e in data["readings"]],
            xs=[np.array(x, dtype=float).reshape(DIM_X, 1) for x in data["xs"]],
            Ps=[np.array(P, dtype=float).reshape(DIM_X, DIM_X) for P in data["Ps"]],
            llr=float(data["llr"]),
        )


@dataclass
class AxisFilterState:
    """Everything needed to continue the filter with the next reading in O(1)."""

    x: np.ndarray  # (3, 1)
    P: np.ndarray  # (3, 3)
    t_day: float
    n_readings: int = 0
    n_used: int = 0
    n_outliers: int = 0
    n_steps: int = 0
    n_adjustments: int = 0
    segment_start_day: float = 0.0
    last_step_day: float | None = None
    step_candidate: StepCandidate | None = None

    @property
    def backlash_deg(self) -> float:
        return float(self.x[0, 0])

    @property
    def growth_deg_per_day(self) -> float:
        return float(self.x[1, 0])

    @property
    def thermal_deg_per_k(self) -> float:
        return float(self.x[2, 0])

    def copy(self) -> AxisFilterState:
        return AxisFilterState.from_dict(self.to_dict())

    def to_dict(self) -> dict[str, Any]:
        cand = self.step_candidate
        return {
            "x": [float(v) for v in self.x[:, 0]],
            "P": [[float(v) for v in row] for row in self.P],
            "t_day": float(self.t_day),
            "n_readings": int(self.n_readings),
            "n_used": int(self.n_used),
            "n_outliers": int(self.n_outliers),
            "n_steps": int(self.n_steps),
            "n_adjustments": int(self.n_adjustments),
            "segment_start_day": float(self.segment_start_day),
            "last_step_day": None if self.last_step_day is None else float(self.last_step_day),
            "step_candidate": None if cand is None else cand.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AxisFilterState:
        # States stored before the likelihood-ratio detector carry a "pending" run: not used.
        cand = data.get("step_candidate")
        return cls(
            x=np.array(data["x"], dtype=float).reshape(DIM_X, 1),
            P=np.array(data["P"], dtype=float).reshape(DIM_X, DIM_X),
            t_day=float(data["t_day"]),
            n_readings=int(data.get("n_readings", 0)),
            n_used=int(data.get("n_used", 0)),
            n_outliers=int(data.get("n_outliers", 0)),
            n_steps=int(data.get("n_steps", 0)),
            n_adjustments=int(data.get("n_adjustments", 0)),
            segment_start_day=float(data.get("segment_start_day", data["t_day"])),
            last_step_day=(
                None if data.get("last_step_day") is None else float(data["last_step_day"])
            ),
            step_candidate=None if cand is None else StepCandidate.from_dict(cand),
        )


@dataclass
class UpdateResult:
    state: AxisFilterState
    outlier: bool
    step_detected: bool
    nis: float
    # Innovation log-likelihood of this reading, Huberised: -0.5*(log(2*pi*S) + min(nis, gate)).
    log_likelihood: float = 0.0
    # On a step: (t_day, x, P) filtered posteriors of the candidate's readings in the new segment
    # (level re-initialised at the first one), oldest first; the last one equals ``state``.
    refiltered: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)


def transition(dt_day: float) -> np.ndarray:
    """F(dt) of the constant-growth model."""
    F = np.eye(DIM_X)
    F[0, 1] = dt_day
    return F


def process_noise(dt_day: float, params: FilterParams) -> np.ndarray:
    """Q(dt) = q [[dt^3/3, dt^2/2], [dt^2/2, dt]] (white-noise acceleration), plus q_k dt on k."""
    q = params.q_deg2_per_day3
    Q = np.zeros((DIM_X, DIM_X))
    Q[0, 0] = q * dt_day**3 / 3.0
    Q[0, 1] = Q[1, 0] = q * dt_day**2 / 2.0
    Q[1, 1] = q * dt_day
    Q[2, 2] = params.thermal_q_deg2_per_k2_day * dt_day
    return Q


def _dtemp_k(reading: Reading) -> float:
    if reading.temperature_c is None:
        return 0.0
    return float(reading.temperature_c) - REFERENCE_TEMPERATURE_C


def _check_reading(reading: Reading) -> None:
    if not (math.isfinite(reading.t_day) and math.isfinite(reading.backlash_deg)):
        raise ValueError("reading t_day and backlash_deg must be finite")
    if reading.temperature_c is not None and not math.isfinite(reading.temperature_c):
        raise ValueError("reading temperature_c must be finite or None")


def _symmetrise(P: np.ndarray) -> np.ndarray:
    return 0.5 * (P + P.T)


def _predict(x: np.ndarray, P: np.ndarray, dt: float, params: FilterParams):
    if dt <= 0.0:
        return x.copy(), P.copy()
    kf = _new_kf()
    kf.x = x.copy()
    kf.P = P.copy()
    kf.F = transition(dt)
    kf.Q = process_noise(dt, params)
    kf.predict()
    return kf.x.copy(), _symmetrise(kf.P)


def _kf_update(x: np.ndarray, P: np.ndarray, z: float, dtemp: float, r: float):
    """Measurement update (filterpy, Joseph form) with H = [1, 0, dT]."""
    kf = _new_kf()
    kf.x = x.copy()
    kf.P = P.copy()
    H = np.array([[1.0, 0.0, dtemp]])
    kf.update(np.array([[z]]), R=np.array([[r]]), H=H)
    return kf.x.copy(), _symmetrise(kf.P)


def _innovation(x: np.ndarray, P: np.ndarray, z: float, dtemp: float, r: float):
    H = np.array([[1.0, 0.0, dtemp]])
    y = z - float((H @ x)[0, 0])
    S = float((H @ P @ H.T)[0, 0]) + r
    return y, S


def _init_level(
    t_day: float, z: float, dtemp: float, r: float, gk_mean: np.ndarray, gk_cov: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Level from one reading given (g, k) ~ N(gk_mean, gk_cov) and a flat prior on b:
    b = z - k dT, var b = r + dT^2 P_kk, cov(b, g) = -dT P_gk, cov(b, k) = -dT P_kk."""
    x = np.zeros((DIM_X, 1))
    x[1, 0], x[2, 0] = gk_mean
    x[0, 0] = z - x[2, 0] * dtemp
    P = np.zeros((DIM_X, DIM_X))
    P[1:, 1:] = gk_cov
    P[0, 0] = r + dtemp * dtemp * gk_cov[1, 1]
    P[0, 1] = P[1, 0] = -dtemp * gk_cov[0, 1]
    P[0, 2] = P[2, 0] = -dtemp * gk_cov[1, 1]
    return x, P


def _prior_gk(params: FilterParams) -> tuple[np.ndarray, np.ndarray]:
    mean = np.array([params.growth_prior_deg_per_day, 0.0])
    cov = np.diag(
        [params.growth_prior_sigma_deg_per_day**2, params.thermal_prior_sigma_deg_per_k**2]
    )
    return mean, cov


def initial_state(reading: Reading, params: FilterParams) -> AxisFilterState:
    """State after the first reading: level from the reading, growth and k from their priors."""
    _check_reading(reading)
    r = params.measurement_variance(reading.method)
    x, P = _init_level(
        reading.t_day, reading.backlash_deg, _dtemp_k(reading), r, *_prior_gk(params)
    )
    return AxisFilterState(
        x=x, P=P, t_day=reading.t_day, n_readings=1, n_used=1, segment_start_day=reading.t_day
    )


def update(state: AxisFilterState | None, reading: Reading, params: FilterParams) -> UpdateResult:
    """One reading: predict to reading.t_day, gate on NIS = y^2/S (S = H P H' + R), update.

    A reading with NIS > chi2_1(p_gate) is an outlier (reported, not used by the filter).

    Steps (damage) by a likelihood-ratio test.  An outlier with no candidate pending opens the
    hypothesis "the level stepped at this reading": a second filter whose level restarts from
    the reading (flat prior on b, (g, k) and their covariance from the no-step prediction).  Every
    later reading, in gate or not, updates both filters and adds to the log-likelihood ratio

        llr += log N(y_c; 0, S_c) - log N_H(y; 0, S)
             = 1/2 [log S + min(y^2/S, gate) - log S_c - y_c^2/S_c],

    with the no-step density Huberised at the gate (it allows gross errors, as the tuning
    likelihood does) and the candidate's not.  Then llr >= step_llr_threshold: the step is
    confirmed and the candidate's filter becomes the state (its readings are the new segment's
    first ones).  A reading outside the candidate's own gate (y_c^2/S_c > gate), llr <
    step_llr_floor, or step_max_readings readings without a decision drop the candidate; an
    outlier that finds no candidate left opens a new one.
    """
    if state is None:
        return UpdateResult(
            state=initial_state(reading, params), outlier=False, step_detected=False, nis=0.0
        )
    _check_reading(reading)
    if reading.t_day < state.t_day:
        raise ValueError(
            f"reading at t_day={reading.t_day} is older than the state ({state.t_day}); replay"
        )
    r = params.measurement_variance(reading.method)
    dtemp = _dtemp_k(reading)
    z = float(reading.backlash_deg)
    x, P = _predict(state.x, state.P, reading.t_day - state.t_day, params)
    y, S = _innovation(x, P, z, dtemp, r)
    nis = y * y / S
    gate = params.gate_nis
    loglik = -0.5 * (_LOG_2PI + math.log(S) + min(nis, gate))
    outlier = nis > gate
    new = AxisFilterState(
        x=x,
        P=P,
        t_day=reading.t_day,
        n_readings=state.n_readings + 1,
        n_used=state.n_used,
        n_outliers=state.n_outliers,
        n_steps=state.n_steps,
        n_adjustments=state.n_adjustments,
        segment_start_day=state.segment_start_day,
        last_step_day=state.last_step_day,
    )
    if outlier:
        new.n_outliers += 1
    else:
        new.x, new.P = _kf_update(x, P, z, dtemp, r)
        new.n_used += 1
    entry = {"t_day": reading.t_day, "z": z, "dtemp_k": dtemp, "r": r, "outlier": float(outlier)}

    cand = state.step_candidate
    if cand is not None:
        xc, Pc = _predict(
            cand.xs[-1], cand.Ps[-1], reading.t_day - cand.readings[-1]["t_day"], params
        )
        yc, Sc = _innovation(xc, Pc, z, dtemp, r)
        nis_c = yc * yc / Sc
        llr = cand.llr + 0.5 * (math.log(S) + min(nis, gate) - math.log(Sc) - nis_c)
        if nis_c > gate or llr < params.step_llr_floor:
            cand = None
        else:
            xc, Pc = _kf_update(xc, Pc, z, dtemp, r)
            cand = StepCandidate(
                readings=[*cand.readings, entry], xs=[*cand.xs, xc], Ps=[*cand.Ps, Pc], llr=llr
            )
            if llr >= params.step_llr_threshold:
                return _confirm_step(new, cand, nis, loglik)
            if len(cand.readings) >= params.step_max_readings:
                cand = None
    if cand is None and nis > params.step_open_nis:
        xc, Pc = _init_level(reading.t_day, z, dtemp, r, x[1:, 0].copy(), P[1:, 1:].copy())
        cand = StepCandidate(readings=[entry], xs=[xc], Ps=[Pc])
    new.step_candidate = cand
    return UpdateResult(
        state=new, outlier=outlier, step_detected=False, nis=nis, log_likelihood=loglik
    )


def _confirm_step(
    new: AxisFilterState, cand: StepCandidate, nis: float, loglik: float
) -> UpdateResult:
    """The candidate's filter becomes the state; its gated readings count as used."""
    n_gated = sum(1 for e in cand.readings if e["outlier"])
    new.x, new.P = cand.xs[-1].copy(), cand.Ps[-1].copy()
    new.n_outliers -= n_gated
    new.n_used += n_gated
    new.n_steps += 1
    new.last_step_day = cand.start_day
    new.segment_start_day = cand.start_day
    new.step_candidate = None
    refiltered = [
        (e["t_day"], xr.copy(), Pr.copy())
        for e, xr, Pr in zip(cand.readings, cand.xs, cand.Ps, strict=True)
    ]
    return UpdateResult(
        state=new,
        outlier=False,
        step_detected=True,
        nis=nis,
        log_likelihood=loglik,
        refiltered=refiltered,
    )


def apply_adjustment(
    state: AxisFilterState | None, adj: Adjustment, params: FilterParams
) -> AxisFilterState | None:
    """Reset the level at a shim change; growth and thermal sensitivity carry over.

    With backlash_after_deg: b = after, var b = sigma_after^2, cross-covariances of b zeroed.
    Otherwise: b = b_prior - removed, var b = P_bb + (rel_sigma * removed)^2 (cross-cov kept).
    Without a state, an adjustment with a measured after-value starts one (growth from prior).
    """
    if not math.isfinite(adj.t_day) or not math.isfinite(adj.removed_deg):
        raise ValueError("adjustment t_day and removed_deg must be finite")
    after = adj.backlash_after_deg
    if after is not None and not math.isfinite(after):
        raise ValueError("backlash_after_deg must be finite or None")
    if state is None:
        if after is None:
            return None
        mean, cov = _prior_gk(params)
        x, P = _init_level(adj.t_day, after, 0.0, params.adjust_after_sigma_deg**2, mean, cov)
        return AxisFilterState(
            x=x, P=P, t_day=adj.t_day, n_adjustments=1, segment_start_day=adj.t_day
        )
    if adj.t_day < state.t_day:
        raise ValueError(f"adjustment at {adj.t_day} is older than the state ({state.t_day})")
    x, P = _predict(state.x, state.P, adj.t_day - state.t_day, params)
    if after is not None:
        x[0, 0] = after
        P[0, :] = 0.0
        P[:, 0] = 0.0
        P[0, 0] = params.adjust_after_sigma_deg**2
    else:
        x[0, 0] -= adj.removed_deg
        P[0, 0] += (params.adjust_removed_rel_sigma * adj.removed_deg) ** 2
    return AxisFilterState(
        x=x,
        P=P,
        t_day=adj.t_day,
        n_readings=state.n_readings,
        n_used=state.n_used,
        n_outliers=state.n_outliers,
        n_steps=state.n_steps,
        n_adjustments=state.n_adjustments + 1,
        segment_start_day=adj.t_day,
        last_step_day=state.last_step_day,
    )


def merge_events(
    readings: Iterable[Reading], adjustments: Iterable[Adjustment]
) -> list[Reading | Adjustment]:
    """Time order; an adjustment at the same time as a reading comes first; stable otherwise."""
    keyed = [((a.t_day, 0, i), a) for i, a in enumerate(adjustments)]
    keyed += [((r.t_day, 1, i), r) for i, r in enumerate(readings)]
    keyed.sort(key=lambda kv: kv[0])
    return [e for _, e in keyed]


def replay(
    readings: Iterable[Reading], adjustments: Iterable[Adjustment], params: FilterParams
) -> AxisFilterState | None:
    """Run the filter over a full history (same steps as calling update/apply_adjustment)."""
    state, _ = replay_with_likelihood(readings, adjustments, params)
    return state


def replay_with_likelihood(
    readings: Iterable[Reading], adjustments: Iterable[Adjustment], params: FilterParams
) -> tuple[AxisFilterState | None, float]:
    """Replay and the summed (Huberised) innovation log-likelihood."""
    state: AxisFilterState | None = None
    loglik = 0.0
    for event in merge_events(readings, adjustments):
        if isinstance(event, Adjustment):
            state = apply_adjustment(state, event, params)
        else:
            res = update(state, event, params)
            state = res.state
            loglik += res.log_likelihood
    return state, loglik


@dataclass
class AxisHistory:
    """Per-reading estimates for plots (arrays are aligned with the time-sorted readings)."""

    t_day: np.ndarray
    measured_deg: np.ndarray
    method: list[str]
    temperature_c: list[float | None]
    outlier: np.ndarray  # bool
    segment: np.ndarray  # int, a new segment starts at each adjustment and step
    filtered_deg: np.ndarray
    filtered_sigma_deg: np.ndarray
    filtered_growth_deg_per_day: np.ndarray
    smoothed_deg: np.ndarray
    smoothed_sigma_deg: np.ndarray
    smoothed_growth_deg_per_day: np.ndarray
    smoothed_growth_sigma_deg_per_day: np.ndarray
    step_t_day: list[float]
    adjustment_t_day: list[float]
    state: AxisFilterState | None


def smooth_segment(
    t_day: Sequence[float], xs: np.ndarray, Ps: np.ndarray, params: FilterParams
) -> tuple[np.ndarray, np.ndarray]:
    """RTS smoother over one reset-free chain with per-step F(dt_k), Q(dt_k):
    C_k = P_k F' (F P_k F' + Q)^-1, x^s_k = x_k + C_k (x^s_{k+1} - F x_k),
    P^s_k = P_k + C_k (P^s_{k+1} - F P_k F' - Q) C_k'."""
    n = len(t_day)
    if n < 2:
        return xs.copy(), Ps.copy()
    dts = np.diff(np.asarray(t_day, dtype=float))
    Fs = np.array([transition(dt) for dt in dts] + [np.eye(DIM_X)])
    Qs = np.array([process_noise(dt, params) for dt in dts] + [np.zeros((DIM_X, DIM_X))])
    xs_s, Ps_s, _, _ = rts_smoother(xs.copy(), Ps.copy(), Fs, Qs)
    return xs_s, Ps_s


def history(
    readings: Iterable[Reading], adjustments: Iterable[Adjustment], params: FilterParams
) -> AxisHistory:
    """Filter the history, then RTS-smooth each segment between resets separately."""
    readings = list(readings)
    adjustments = list(adjustments)
    rec_t: list[float] = []
    rec_z: list[float] = []
    rec_method: list[str] = []
    rec_temp: list[float | None] = []
    rec_outlier: list[bool] = []
    rec_seg: list[int] = []
    rec_x: list[np.ndarray] = []
    rec_P: list[np.ndarray] = []
    steps: list[float] = []
    adj_t: list[float] = []
    segment = 0
    state: AxisFilterState | None = None
    for event in merge_events(readings, adjustments):
        if isinstance(event, Adjustment):
            state = apply_adjustment(state, event, params)
            adj_t.append(event.t_day)
            if rec_t:
                segment += 1
            continue
        res = update(state, event, params)
        state = res.state
        rec_t.append(event.t_day)
        rec_z.append(event.backlash_deg)
        rec_method.append(event.method)
        rec_temp.append(event.temperature_c)
        rec_outlier.append(res.outlier)
        rec_seg.append(segment)
        rec_x.append(state.x.copy())
        rec_P.append(state.P.copy())
        idx = len(rec_t) - 1
        if res.step_detected:
            # The candidate spans the last len(refiltered) readings (adjustments drop it).
            segment += 1
            for i, (_, xr, Pr) in zip(
                range(idx + 1 - len(res.refiltered), idx + 1), res.refiltered, strict=True
            ):
                rec_outlier[i] = False
                rec_seg[i] = segment
                rec_x[i] = xr
                rec_P[i] = Pr
            steps.append(res.refiltered[0][0])

    n = len(rec_t)
    t_arr = np.array(rec_t, dtype=float)
    seg_arr = np.array(rec_seg, dtype=int)
    X = np.array(rec_x).reshape(n, DIM_X, 1) if n else np.zeros((0, DIM_X, 1))
    P = np.array(rec_P).reshape(n, DIM_X, DIM_X) if n else np.zeros((0, DIM_X, DIM_X))
    Xs, Ps = X.copy(), P.copy()
    for s in np.unique(seg_arr):
        idx = np.flatnonzero(seg_arr == s)
        Xs[idx], Ps[idx] = smooth_segment(t_arr[idx], X[idx], P[idx], params)

    def sig(a: np.ndarray) -> np.ndarray:
        return np.sqrt(np.clip(a, 0.0, None))

    return AxisHistory(
        t_day=t_arr,
        measured_deg=np.array(rec_z, dtype=float),
        method=rec_method,
        temperature_c=rec_temp,
        outlier=np.array(rec_outlier, dtype=bool),
        segment=seg_arr,
        filtered_deg=X[:, 0, 0].copy(),
        filtered_sigma_deg=sig(P[:, 0, 0]),
        filtered_growth_deg_per_day=X[:, 1, 0].copy(),
        smoothed_deg=Xs[:, 0, 0].copy(),
        smoothed_sigma_deg=sig(Ps[:, 0, 0]),
        smoothed_growth_deg_per_day=Xs[:, 1, 0].copy(),
        smoothed_growth_sigma_deg_per_day=sig(Ps[:, 1, 1]),
        step_t_day=steps,
        adjustment_t_day=adj_t,
        state=state,
    )
