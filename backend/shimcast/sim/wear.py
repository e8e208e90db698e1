"""Seeded wear simulator for the demo fleet of double swivel heads (A and C worm drives).

Pure and deterministic for a seed and ``as_of``: numbers in, dataclasses and numpy arrays out.

Physics of the truth, per axis, as mechanical clearance c at 20 °C (negative c is preload):

* run-in: dc/dt gets a_r/τ_r · exp(-(t - t_commissioned)/τ_r) (fast early growth decaying), plus a
  small re-bedding term of the same form after every shim adjustment;
* steady wear: dc/dt = w · m(t) · (1 + preload_deg / 0.001), w drawn log-uniform in
  [5e-6, 4e-5] °/day, m(t) = exp(OU process) drifting slowly around 1 (τ = 120 days, σ ≈ 0.25);
  preload wears the mesh faster;
* thermal: the backlash a gauge sees is max(0, c + s · (T - 20 °C)), s in [1e-5, 5e-5] °/K, with
  shop temperature swinging seasonally between about 20 and 28 °C;
* maintenance: when a reading reaches 80 % of the limit, a technician comes 3–12 days later,
  measures with a dial indicator (and calls it off below 60 %), and re-shims with the
  axial-pitch model Δx = β·r_p from the measured backlash minus a small target residual (rounded
  to the shim step). The mesh removes |Δx| · e / r_p of clearance, e in [0.9, 1.05] (shim seating
  differs a little per axis). Shim change sign: negative = thinner shim = less backlash (the
  article's "one that is 0.41 mm thinner").

Motor current: one short burst a day at constant velocity, half forward and half after a reversal:
I = I_load(position) + sign(v) · I_friction + c_v · v + noise, with
I_friction = I_c0 · (1 - 0.012 · (T - 20)) + 450 A/° · preload_deg (+ a little after a crash).

Scenarios (fleet index → what it shows; the full set needs n_heads >= 10 and years >= 0.5):

* 1: stale — no readings or current in the last 62 days;
* 2/A: over_preload — an over-zealous adjustment 40 days before as_of (measured backlash plus
  6 µm) leaves the mesh preloaded, and the friction current rises;
* 4/C: crash_step — abnormal jump 12 days before as_of, inspected the next morning and
  re-checked 3 days later;
* 6/A: over_limit, 9/C: near_limit — a planned stop 170 days before as_of, then no maintenance,
  with wear tuned to end above / just under the limit;
* 7 and 11: commissioned inside the window (11 only 24 days before as_of: few readings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import NamedTuple

import numpy as np

from shimcast.core.mechanics import WormDrive, round_to_step_mm, shim_delta_axial_pitch_mm
from shimcast.core.units import SECONDS_PER_DAY

METHOD_NOISE_DEG: dict[str, float] = {
    "laser_interferometer": 1.0e-4,
    "rotary_calibrator": 1.5e-4,
    "ballbar": 3.0e-4,
    "dial_indicator": 5.0e-4,
    "reversal_probe": 4.0e-4,
}
SITES = ("Augsburg", "Chemnitz", "Turin")
TECHNICIANS = {
    "Augsburg": ("M. Huber", "S. Wagner"),
    "Chemnitz": ("K. Richter", "A. Vogel"),
    "Turin": ("L. Bianchi", "G. Rossi"),
}
SITE_TEMPERATURE_OFFSET_K = {"Augsburg": 0.0, "Chemnitz": -0.6, "Turin": 0.8}
HEAD_MODELS = (
    {"label": "DSH-60", "lead_mm": 10.0, "pitch_diameter_mm": 50.0, "wheel_teeth": 60},
    {"label": "DSH-72", "lead_mm": 12.0, "pitch_diameter_mm": 60.0, "wheel_teeth": 72},
)
MACHINES = ("Gantry mill GM", "Portal mill PM", "Floor-type mill FM")

STALE_DAYS = 62
OVER_PRELOAD_DAYS_BEFORE = 40
OVER_PRELOAD_EXTRA_MM = 0.006
CRASH_DAYS_BEFORE = 12
CRASH_STEP_DEG = 0.0022
UNATTENDED_WINDOW_DAYS = 170
SCENARIO_TARGET_FRACTION = {"over_limit": 1.12, "near_limit": 0.9, "crash_step": 0.5}
ACTION_FRACTION = 0.8
CANCEL_FRACTION = 0.6
PLANNED_MIN_FRACTION = 0.35
PRELOAD_FRICTION_A_PER_DEG = 450.0
PRELOAD_WEAR_SCALE_DEG = 0.001
OUTLIER_PROBABILITY = 0.015
SHIM_THICKNESS_START_RANGE_MM = (1.9, 2.1)
BURST_SAMPLE_INTERVAL_S = 0.2

_HEAD_SCENARIOS = {1: "stale"}
_AXIS_SCENARIOS = {
    (2, "A"): "over_preload",
    (4, "C"): "crash_step",
    (6, "A"): "over_limit",
    (9, "C"): "near_limit",
}
_COMMISSIONED_DAYS_BEFORE_AS_OF = {7: 430, 11: 24}


class SimulatedReading(NamedTuple):
    measured_at: datetime
    backlash_deg: float
    method: str
    temperature_c: float | None


class SimulatedAdjustment(NamedTuple):
    performed_at: datetime
    shim_change_mm: float
    backlash_before_deg: float
    backlash_after_deg: float
    technician: str
    note: str


@dataclass(frozen=True)
class SimulatedEvent:
    """Something the truth knows and the data only shows: a crash, an over-preload, going stale."""

    at: datetime
    kind: str
    magnitude: float
    note: str


@dataclass(frozen=True, eq=False)
class SimulatedAxis:
    """One simulated axis.

    ``drive`` holds spec drive field overrides; its shim_thickness_mm is the thickness when the data
    start (before ``adjustments``): add their shim_change_mm for the thickness at as_of, which is
    ``shim_thickness_at_as_of_mm``. ``current`` has arrays t_s (epoch seconds),
    current_a, position_deg, velocity_deg_s. ``truth`` has the daily grid t_s (ending at as_of),
    clearance_deg (at 20 °C, negative = preload), backlash_deg (what a perfect gauge would read),
    temperature_c, wear_rate_deg_per_day, run_in_rate_deg_per_day (run-in plus re-bedding after
    adjustments), preload_deg, friction_current_a; and, aligned with
    ``readings``, reading_truth_deg and reading_is_outlier.
    """

    name: str
    drive: dict[str, float | int]
    readings: list[SimulatedReading]
    adjustments: list[SimulatedAdjustment]
    current: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    thermal_deg_per_k: float
    base_wear_rate_deg_per_day: float
    shim_efficiency: float
    shim_thickness_at_as_of_mm: float
    events: list[SimulatedEvent]
    scenarios: frozenset[str]

    @property
    def truth_backlash_at_as_of_deg(self) -> float:
        return float(self.truth["backlash_deg"][-1])

    @property
    def limit_deg(self) -> float:
        return float(self.drive["backlash_limit_deg"])


@dataclass(frozen=True, eq=False)
class SimulatedHead:
    serial: str
    name: str
    machine: str
    site: str
    axes: dict[str, SimulatedAxis]
    data_since: datetime
    scenarios: frozenset[str] = field(default_factory=frozenset)


@dataclass
class _Session:
    """One measuring visit on a head: both axes measured minutes apart with the same method."""

    day: int
    second: float
    method: str
    calibration: bool


def _midnight(moment: datetime) -> datetime:
    return moment.replace(hour=0, minute=0, second=0, microsecond=0)


def _ambient_temperature_c(days_since_epoch: np.ndarray, offset_k: float) -> np.ndarray:
    """Seasonal shop temperature: 24 °C ± 4 K, warmest late July."""
    day_of_year = np.mod(days_since_epoch, 365.25)
    return 24.0 + offset_k + 4.0 * np.sin(2.0 * np.pi * (day_of_year - 115.0) / 365.25)


def _measuring_sessions(
    rng: np.random.Generator, n_days: int, last_second_of_last_day: float
) -> list[_Session]:
    """Weekly visits with occasional gaps of 2–5 weeks, and a calibration about every 3 months."""
    sessions: list[_Session] = []
    day = int(rng.integers(0, 7))
    after_gap = False
    while day < n_days:
        if not after_gap and rng.random() < 0.04:
            day += 7 * int(rng.integers(2, 6))
            after_gap = True
            continue
        after_gap = False
        method = str(
            rng.choice(["reversal_probe", "dial_indicator", "ballbar"], p=[0.55, 0.35, 0.10])
        )
        sessions.append(_Session(day, float(rng.uniform(7.0, 15.5)) * 3600.0, method, False))
        day += 7 + int(rng.integers(-1, 2))
    calibration_methods = ("laser_interferometer", "rotary_calibrator")
    first = int(rng.integers(0, 2))
    day = int(rng.integers(20, 80))
    count = 0
    while day < n_days:
        method = calibration_methods[(first + count) % 2]
        sessions.append(_Session(day, float(rng.uniform(9.0, 12.0)) * 3600.0, method, True))
        day += int(rng.integers(80, 103))
        count += 1
    sessions = [
        s for s in sessions if s.day < n_days - 1 or s.second + 900.0 < last_second_of_last_day
    ]
    sessions.sort(key=lambda s: (s.day, s.second))
    return sessions


def _ou_log_multiplier(rng: np.random.Generator, n_days: int) -> np.ndarray:
    """exp of an Ornstein–Uhlenbeck process (τ = 120 days, stationary σ = 0.25)."""
    theta_days = 120.0
    sigma = 0.25 * math.sqrt(2.0 / theta_days)
    shocks = rng.normal(0.0, sigma, n_days)
    x = np.empty(n_days)
    x_prev = float(rng.normal(0.0, 0.25))
    for k in range(n_days):
        x_prev = x_prev * (1.0 - 1.0 / theta_days) + shocks[k]
        x[k] = x_prev
    return np.exp(x)


def _simulate_axis(
    rng: np.random.Generator,
    *,
    axis_name: str,
    site: str,
    model: dict,
    start_midnight: datetime,
    n_days: int,
    as_of: datetime,
    sessions: list[_Session],
    commissioned_new: bool,
    stale_from: datetime | None,
    scenario: str | None,
    current_samples_per_day: int,
) -> SimulatedAxis:
    limit_deg = float(rng.choice([0.005, 0.006]))
    drive_overrides: dict[str, float | int] = {
        "lead_mm": model["lead_mm"],
        "pitch_diameter_mm": model["pitch_diameter_mm"],
        "wheel_teeth": model["wheel_teeth"],
        "backlash_limit_deg": limit_deg,
    }
    drive = WormDrive(**drive_overrides)
    r_p_mm = drive.effective_wheel_pitch_radius_mm
    step_mm = drive.shim_step_mm

    base_rate = float(math.exp(rng.uniform(math.log(5e-6), math.log(4e-5))))
    if scenario == "over_preload":
        base_rate = float(rng.uniform(6e-6, 1.0e-5))
    thermal_deg_per_k = float(rng.uniform(1e-5, 5e-5))
    shim_efficiency = float(rng.uniform(0.9, 1.05))
    friction_base_a = float(rng.uniform(0.7, 1.1))
    viscous_a_per_deg_s = 0.02
    technicians = TECHNICIANS[site]

    rate_multiplier = _ou_log_multiplier(rng, n_days)
    day_offsets = np.arange(n_days + 1, dtype=float)
    epoch_day0 = start_midnight.timestamp() / SECONDS_PER_DAY
    seasonal_c = _ambient_temperature_c(epoch_day0 + day_offsets, SITE_TEMPERATURE_OFFSET_K[site])
    temperature_c = np.clip(seasonal_c + rng.normal(0.0, 0.8, n_days + 1), 17.0, 31.0)

    if commissioned_new:
        clearance = float(rng.uniform(0.0004, 0.0009))
        runin_start_day = 0.0
    else:
        clearance = float(rng.uniform(0.25, 0.6)) * limit_deg
        runin_start_day = -float(rng.uniform(200.0, 900.0))
    runin_amp = float(rng.uniform(0.001, 0.002))
    runin_tau = float(rng.uniform(12.0, 40.0))
    rebed_start_day, rebed_amp, rebed_tau = 0.0, 0.0, 10.0

    as_of_day = (as_of - start_midnight).total_seconds() / SECONDS_PER_DAY
    last_day_fraction = as_of_day - (n_days - 1)
    window_start_day = as_of_day - UNATTENDED_WINDOW_DAYS
    over_preload_day = as_of_day - OVER_PRELOAD_DAYS_BEFORE
    crash_day = as_of_day - CRASH_DAYS_BEFORE
    stale_day = (
        (stale_from - start_midnight).total_seconds() / SECONDS_PER_DAY if stale_from else math.inf
    )
    forced_day = None
    if scenario in SCENARIO_TARGET_FRACTION:
        forced_day = math.floor(window_start_day)
    elif scenario == "over_preload":
        forced_day = math.floor(over_preload_day)
    crash_at_day = math.floor(crash_day) if scenario == "crash_step" else None

    sessions_by_day: dict[int, list[_Session]] = {}
    for session in sessions:
        sessions_by_day.setdefault(session.day, []).append(session)
    axis_offset_s = 0.0 if axis_name == "A" else 600.0

    readings: list[SimulatedReading] = []
    reading_truth: list[float] = []
    reading_outlier: list[bool] = []
    adjustments: list[SimulatedAdjustment] = []
    events: list[SimulatedEvent] = []
    truth_clearance = np.empty(n_days + 1)
    truth_rate = np.empty(n_days + 1)
    truth_run_in_rate = np.empty(n_days + 1)
    burst_second = rng.uniform(6.0, 20.0, n_days) * 3600.0
    burst_velocity = rng.choice([5.0, 10.0, 20.0], n_days)
    burst_friction_a = np.empty(n_days)
    pending_day: int | None = None
    last_adjust_day = -math.inf
    maintenance_off_from = math.inf
    window_rate: float | None = None
    crash_bump_a = 0.0
    shim_start_mm = round(float(rng.uniform(*SHIM_THICKNESS_START_RANGE_MM)), 3)
    shim_mm = shim_start_mm

    def day_time(day: int, second: float) -> datetime:
        return start_midnight + timedelta(days=day, seconds=round(second))

    def measure(method: str, true_clearance: float, day: int, allow_outlier: bool):
        true_temp = float(temperature_c[day]) + float(rng.normal(0.0, 0.4))
        truth_deg = max(0.0, true_clearance + thermal_deg_per_k * (true_temp - 20.0))
        value = truth_deg + float(rng.normal(0.0, METHOD_NOISE_DEG[method]))
        outlier = allow_outlier and rng.random() < OUTLIER_PROBABILITY
        if outlier:
            value += float(rng.choice([-1.0, 1.0])) * float(rng.uniform(0.002, 0.004))
        value = round(float(min(max(value, 0.0), 0.99)), 5)
        reported_temp: float | None = round(true_temp + float(rng.normal(0.0, 0.2)), 1)
        if method == "dial_indicator" and rng.random() < 0.25:
            reported_temp = None
        return value, truth_deg, outlier, reported_temp

    def record(at: datetime, method: str, true_clearance: float, day: int, allow_outlier: bool):
        value, truth_deg, outlier, temp = measure(method, true_clearance, day, allow_outlier)
        readings.append(SimulatedReading(at, value, method, temp))
        reading_truth.append(truth_deg)
        reading_outlier.append(outlier)
        return value

    for day in range(n_days):
        day_end_fraction = 1.0 if day < n_days - 1 else as_of_day - (n_days - 1)
        preload_deg = max(0.0, -clearance)
        runin_rate = runin_amp / runin_tau * math.exp(-(day - runin_start_day) / runin_tau)
        rebed_rate = 0.0
        if rebed_amp:
            rebed_rate = rebed_amp / rebed_tau * math.exp(-(day - rebed_start_day) / rebed_tau)
        wear_rate = (window_rate if window_rate is not None else base_rate) * rate_multiplier[day]
        wear_rate *= 1.0 + preload_deg / PRELOAD_WEAR_SCALE_DEG
        growth_per_day = wear_rate + runin_rate + rebed_rate
        truth_clearance[day] = clearance
        truth_rate[day] = wear_rate
        truth_run_in_rate[day] = runin_rate + rebed_rate
        steps_deg = 0.0

        day_events: list[tuple[float, str, object]] = []
        for session in sessions_by_day.get(day, []):
            day_events.append((session.second + axis_offset_s, "reading", session))
        if crash_at_day == day:
            day_events.append((3.0 * 3600.0 + 1234.0, "crash", None))
        if forced_day == day:
            day_events.append((13.0 * 3600.0, "forced_adjust", None))
        elif pending_day == day:
            day_events.append((13.0 * 3600.0, "adjust", None))
        day_events.sort(key=lambda event: event[0])

        for second, kind, payload in day_events:
            if second / SECONDS_PER_DAY > day_end_fraction:
                continue
            now_clearance = clearance + growth_per_day * second / SECONDS_PER_DAY + steps_deg
            at = day_time(day, second)
            observed = day + second / SECONDS_PER_DAY < stale_day
            if kind == "crash":
                steps_deg += CRASH_STEP_DEG
                crash_bump_a = 0.12
                # Inspected the next morning and re-checked with the ballbar three days later.
                for offset, method in ((1, "reversal_probe"), (4, "ballbar")):
                    inspection = _Session(day + offset, 8.0 * 3600.0, method, False)
                    sessions_by_day.setdefault(day + offset, []).append(inspection)
                events.append(
                    SimulatedEvent(at, "crash_step", CRASH_STEP_DEG, "Collision in night shift")
                )
                continue
            if kind == "reading":
                if not observed:
                    continue
                session = payload
                value = record(at, session.method, now_clearance, day, allow_outlier=True)
                maintenance_on = day < maintenance_off_from
                if (
                    maintenance_on
                    and pending_day is None
                    and value >= ACTION_FRACTION * limit_deg
                    and day - last_adjust_day >= 14
                ):
                    pending_day = day + int(rng.integers(3, 13))
                    if forced_day is not None and day < forced_day <= pending_day:
                        pending_day = None
                continue
            # An adjustment visit: measure, re-shim if worth it, measure again.
            pending_day = None
            if not observed:
                continue
            forced = kind == "forced_adjust"
            before_at = at - timedelta(minutes=20)
            before = record(before_at, "dial_indicator", now_clearance, day, allow_outlier=False)
            if forced:
                maintenance_off_from = day
            if forced and scenario == "over_preload":
                delta_mm = shim_delta_axial_pitch_mm(before, r_p_mm) + OVER_PRELOAD_EXTRA_MM
                note = "Removed the measured backlash plus 6 µm extra for margin"
            elif before >= (PLANNED_MIN_FRACTION if forced else CANCEL_FRACTION) * limit_deg:
                residual_target = float(rng.uniform(0.0003, 0.0007))
                delta_mm = shim_delta_axial_pitch_mm(before - residual_target, r_p_mm)
                note = (
                    "Planned stop: re-shimmed core-shaft worm"
                    if forced
                    else "Re-shimmed core-shaft worm, expansion sleeve re-clamped"
                )
            else:
                delta_mm = 0.0
            shim_change_mm = -round_to_step_mm(delta_mm, step_mm)
            if shim_change_mm < 0.0:
                removed_deg = math.degrees(-shim_change_mm * shim_efficiency / r_p_mm)
                steps_deg -= removed_deg
                now_clearance -= removed_deg
                after_at = at + timedelta(minutes=30)
                after = record(after_at, "dial_indicator", now_clearance, day, allow_outlier=False)
                technician = technicians[int(rng.integers(0, len(technicians)))]
                adjustments.append(
                    SimulatedAdjustment(at, shim_change_mm, before, after, technician, note)
                )
                shim_mm = round(shim_mm + shim_change_mm, 6)
                last_adjust_day = day
                rebed_start_day = day + second / SECONDS_PER_DAY
                rebed_amp = float(rng.uniform(0.0001, 0.0003))
            if forced and scenario == "over_preload":
                events.append(
                    SimulatedEvent(at, "over_preload", float(-now_clearance), "Over-zealous shim")
                )
            elif forced:
                rebed_left_deg = 0.0
                if rebed_amp:
                    rebed_left_deg = rebed_amp * math.exp(
                        -(day + second / SECONDS_PER_DAY - rebed_start_day) / rebed_tau
                    )
                window_rate = _window_wear_rate(
                    target_deg=SCENARIO_TARGET_FRACTION[scenario] * limit_deg,
                    clearance_after_deg=now_clearance,
                    rebed_deg=rebed_left_deg,
                    rate_multiplier=rate_multiplier[day:],
                    first_day_fraction=1.0 - second / SECONDS_PER_DAY,
                    last_day_fraction=last_day_fraction,
                )

        burst_preload = max(
            0.0, -(clearance + growth_per_day * burst_second[day] / SECONDS_PER_DAY)
        )
        burst_friction_a[day] = (
            friction_base_a * (1.0 - 0.012 * (temperature_c[day] - 20.0))
            + PRELOAD_FRICTION_A_PER_DEG * burst_preload
            + crash_bump_a
        )
        clearance += growth_per_day * day_end_fraction + steps_deg

    truth_clearance[n_days] = clearance
    truth_rate[n_days] = truth_rate[n_days - 1]
    truth_run_in_rate[n_days] = truth_run_in_rate[n_days - 1]
    if stale_from is not None:
        events.append(SimulatedEvent(stale_from, "stale_from", 0.0, "Gateway offline"))
    drive_overrides["shim_thickness_mm"] = shim_start_mm

    truth_t_s = start_midnight.timestamp() + day_offsets * SECONDS_PER_DAY
    truth_t_s[n_days] = as_of.timestamp()
    truth_temperature = temperature_c.copy()
    truth_backlash = np.maximum(0.0, truth_clearance + thermal_deg_per_k * (truth_temperature - 20))
    friction_grid = np.append(burst_friction_a, burst_friction_a[-1])

    current = _current_bursts(
        rng,
        axis_name=axis_name,
        start_s=start_midnight.timestamp(),
        as_of_s=as_of.timestamp(),
        stale_s=stale_from.timestamp() if stale_from else math.inf,
        burst_second=burst_second,
        burst_velocity=burst_velocity,
        burst_friction_a=burst_friction_a,
        viscous_a_per_deg_s=viscous_a_per_deg_s,
        samples_per_day=current_samples_per_day,
    )
    order = sorted(range(len(readings)), key=lambda j: readings[j].measured_at)
    return SimulatedAxis(
        name=axis_name,
        drive=drive_overrides,
        readings=[readings[j] for j in order],
        adjustments=adjustments,
        current=current,
        truth={
            "t_s": truth_t_s,
            "clearance_deg": truth_clearance,
            "backlash_deg": truth_backlash,
            "temperature_c": truth_temperature,
            "wear_rate_deg_per_day": truth_rate,
            "run_in_rate_deg_per_day": truth_run_in_rate,
            "preload_deg": np.maximum(0.0, -truth_clearance),
            "friction_current_a": friction_grid,
            "reading_truth_deg": np.array([reading_truth[j] for j in order], dtype=float),
            "reading_is_outlier": np.array([reading_outlier[j] for j in order], dtype=bool),
        },
        thermal_deg_per_k=thermal_deg_per_k,
        base_wear_rate_deg_per_day=base_rate,
        shim_efficiency=shim_efficiency,
        shim_thickness_at_as_of_mm=shim_mm,
        events=sorted(events, key=lambda e: e.at),
        scenarios=frozenset({scenario} if scenario else ()),
    )


def _window_wear_rate(
    *,
    target_deg: float,
    clearance_after_deg: float,
    rebed_deg: float,
    rate_multiplier: np.ndarray,
    first_day_fraction: float,
    last_day_fraction: float,
) -> float:
    """Base wear rate that brings the clearance to ``target_deg`` at as_of (no maintenance).

    The clearance gains w · Σ m_k · (fraction of day k) over the window, so
    w = (target - c_after - re-bedding) / Σ m_k f_k, clipped to a plausible range.
    """
    weights = np.ones_like(rate_multiplier)
    weights[0] = first_day_fraction
    if len(weights) > 1:
        weights[-1] = last_day_fraction
    exposure_days = float(np.sum(rate_multiplier * weights))
    rate = (target_deg - clearance_after_deg - rebed_deg) / max(exposure_days, 1.0)
    return float(np.clip(rate, 5e-6, 6e-5))


def _current_bursts(
    rng: np.random.Generator,
    *,
    axis_name: str,
    start_s: float,
    as_of_s: float,
    stale_s: float,
    burst_second: np.ndarray,
    burst_velocity: np.ndarray,
    burst_friction_a: np.ndarray,
    viscous_a_per_deg_s: float,
    samples_per_day: int,
) -> dict[str, np.ndarray]:
    """A daily burst: n/2 samples at +v, then a reversal and n/2 samples at -v."""
    n_days = len(burst_second)
    n_forward = (samples_per_day + 1) // 2
    burst_start_s = start_s + np.arange(n_days) * SECONDS_PER_DAY + burst_second
    keep = (burst_start_s + samples_per_day * BURST_SAMPLE_INTERVAL_S <= as_of_s) & (
        burst_start_s < stale_s
    )
    if samples_per_day <= 0 or not keep.any():
        empty = np.empty(0)
        return {"t_s": empty, "current_a": empty, "position_deg": empty, "velocity_deg_s": empty}
    burst_start_s = burst_start_s[keep]
    velocity = burst_velocity[keep]
    friction_a = burst_friction_a[keep]
    n_bursts = len(burst_start_s)

    sample_index = np.arange(samples_per_day)
    direction = np.where(sample_index < n_forward, 1.0, -1.0)
    leg_time_s = n_forward * BURST_SAMPLE_INTERVAL_S
    # Forward until the reversal at n_forward samples, then straight back.
    travel_s = (
        np.where(sample_index <= n_forward, sample_index, 2 * n_forward - sample_index)
        * BURST_SAMPLE_INTERVAL_S
    )
    if axis_name == "A":
        start_position = -0.5 * velocity * leg_time_s + rng.uniform(-10.0, 10.0, n_bursts)
    else:
        start_position = rng.uniform(0.0, 360.0 - 20.0 * leg_time_s, n_bursts)

    t_s = burst_start_s[:, None] + sample_index[None, :] * BURST_SAMPLE_INTERVAL_S
    velocity_deg_s = velocity[:, None] * direction[None, :]
    position_deg = start_position[:, None] + velocity[:, None] * travel_s[None, :]
    if axis_name == "A":
        load_a = 0.6 * np.sin(np.radians(position_deg))
    else:
        load_a = np.zeros_like(position_deg)
    current_a = (
        load_a
        + np.sign(velocity_deg_s) * friction_a[:, None]
        + viscous_a_per_deg_s * velocity_deg_s
        + rng.normal(0.0, 0.04, position_deg.shape)
    )
    return {
        "t_s": t_s.ravel(),
        "current_a": np.round(current_a.ravel(), 4),
        "position_deg": np.round(position_deg.ravel(), 5),
        "velocity_deg_s": velocity_deg_s.ravel(),
    }


def simulate_fleet(
    seed: int = 7,
    as_of: datetime | None = None,
    n_heads: int = 12,
    years: float = 2.0,
    current_samples_per_day: int = 48,
) -> list[SimulatedHead]:
    """Simulate ``n_heads`` heads over ``years`` up to ``as_of`` (UTC; None means now).

    Deterministic for (seed, as_of, years, current_samples_per_day); head k's data does not
    depend on n_heads. No reading, adjustment or current sample lies after ``as_of``.
    """
    if as_of is None:
        as_of = datetime.now(UTC).replace(microsecond=0)
    if as_of.tzinfo is None or as_of.utcoffset() is None:
        raise ValueError("as_of must carry a time zone")
    as_of = as_of.astimezone(UTC)
    if n_heads < 0 or years <= 0:
        raise ValueError("n_heads must be >= 0 and years > 0")

    window_start = _midnight(as_of - timedelta(days=years * 365.25))
    heads: list[SimulatedHead] = []
    for head_index in range(n_heads):
        rng = np.random.default_rng([seed, head_index])
        site = SITES[head_index % len(SITES)]
        model = HEAD_MODELS[int(rng.integers(0, len(HEAD_MODELS)))]
        days_before = _COMMISSIONED_DAYS_BEFORE_AS_OF.get(head_index)
        commissioned_new = days_before is not None and as_of - timedelta(days=days_before) > (
            window_start
        )
        start_midnight = (
            _midnight(as_of - timedelta(days=days_before)) if commissioned_new else window_start
        )
        as_of_day = (as_of - start_midnight).total_seconds() / SECONDS_PER_DAY
        n_days = max(1, math.ceil(as_of_day))
        last_second = (as_of_day - (n_days - 1)) * SECONDS_PER_DAY
        sessions = _measuring_sessions(rng, n_days, last_second)
        head_scenario = _HEAD_SCENARIOS.get(head_index)
        stale_from = as_of - timedelta(days=STALE_DAYS) if head_scenario == "stale" else None

        axes: dict[str, SimulatedAxis] = {}
        for axis_name in ("A", "C"):
            axis_rng = np.random.default_rng([seed, head_index, ord(axis_name)])
            axes[axis_name] = _simulate_axis(
                axis_rng,
                axis_name=axis_name,
                site=site,
                model=model,
                start_midnight=start_midnight,
                n_days=n_days,
                as_of=as_of,
                sessions=sessions,
                commissioned_new=commissioned_new,
                stale_from=stale_from,
                scenario=_AXIS_SCENARIOS.get((head_index, axis_name)),
                current_samples_per_day=current_samples_per_day,
            )
        scenarios = set().union(*(axis.scenarios for axis in axes.values()))
        if head_scenario:
            scenarios.add(head_scenario)
        if commissioned_new:
            scenarios.add("commissioned_in_window")
        heads.append(
            SimulatedHead(
                serial=f"DSH-{head_index + 1:04d}",
                name=f"{model['label']} fork head #{head_index + 1:02d}",
                machine=f"{MACHINES[head_index % len(MACHINES)]}-{201 + head_index}",
                site=site,
                axes=axes,
                data_since=start_midnight,
                scenarios=frozenset(scenarios),
            )
        )
    return heads
