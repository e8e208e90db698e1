"""Estimate use cases: keep each axis's filter state current, and answer forecasts and shims.

The filter itself is the pure ``shimcast.core.estimation``; this module moves rows in and out of it.
A reading newer than the stored state costs one filter step. A reading older than the state, a
back-dated adjustment or a drive change re-runs the axis from its first reading.
"""

import math
import statistics
from collections.abc import Sequence
from datetime import UTC, datetime

from sqlalchemy import select
from sqlalchemy.orm import Session

from shimcast.alerts.service import on_estimate_changed
from shimcast.core import estimation
from shimcast.core.mechanics import backlash_removed_deg
from shimcast.core.units import SECONDS_PER_DAY
from shimcast.database import utcnow
from shimcast.estimates.models import AxisEstimate, FilterTuning
from shimcast.fleet.models import Axis
from shimcast.measurements.models import BacklashMeasurement, ShimAdjustment
from shimcast.observability import metrics


def to_day(moment: datetime) -> float:
    return moment.timestamp() / SECONDS_PER_DAY


def from_day(t_day: float | None) -> datetime | None:
    if t_day is None:
        return None
    return datetime.fromtimestamp(t_day * SECONDS_PER_DAY, UTC)


def to_reading(row: BacklashMeasurement) -> estimation.Reading:
    return estimation.Reading(
        t_day=to_day(row.measured_at),
        backlash_deg=row.backlash_deg,
        method=row.method,
        temperature_c=row.temperature_c,
    )


def removed_by_shim_deg(axis: Axis, shim_change_mm: float) -> float:
    """Backlash a shim change closes, by the axis's shim model; a thinner shim (< 0) closes it."""
    from shimcast.fleet.service import drive_of

    drive = drive_of(axis)
    return backlash_removed_deg(
        -shim_change_mm,
        drive.effective_wheel_pitch_radius_mm,
        drive.lead_angle_deg,
        drive.shim_model,
    )


def to_adjustment(axis: Axis, row: ShimAdjustment) -> estimation.Adjustment:
    return estimation.Adjustment(
        t_day=to_day(row.performed_at),
        removed_deg=removed_by_shim_deg(axis, row.shim_change_mm),
        backlash_after_deg=row.backlash_after_deg,
    )


def current_params(session: Session) -> estimation.FilterParams:
    tuning = session.scalar(select(FilterTuning).order_by(FilterTuning.id.desc()).limit(1))
    if tuning is None:
        return estimation.DEFAULT_PARAMS
    return estimation.FilterParams.from_dict(tuning.params)


def get_estimate(session: Session, axis_id: int) -> AxisEstimate | None:
    return session.get(AxisEstimate, axis_id)


def _estimate_row(session: Session, axis: Axis) -> AxisEstimate:
    """The axis's estimate row, locked for the rest of the transaction on PostgreSQL.

    The lock serialises writers of one axis (two gateways posting at once, the tuning job's
    replay): each continues from the state the other committed instead of overwriting it.
    SQLite has one writer at a time anyway.
    """
    row = session.get(AxisEstimate, axis.id, with_for_update=True)
    if row is None:
        row = AxisEstimate(axis_id=axis.id, n_readings=0, status="unknown")
        session.add(row)
    return row


def _state(row: AxisEstimate) -> estimation.AxisFilterState | None:
    if row.filter_state is None:
        return None
    return estimation.AxisFilterState.from_dict(row.filter_state)


def axis_events(session: Session, axis: Axis):
    readings_rows = session.scalars(
        select(BacklashMeasurement)
        .where(BacklashMeasurement.axis_id == axis.id)
        .order_by(BacklashMeasurement.measured_at, BacklashMeasurement.id)
    ).all()
    adjustment_rows = session.scalars(
        select(ShimAdjustment)
        .where(ShimAdjustment.axis_id == axis.id)
        .order_by(ShimAdjustment.performed_at, ShimAdjustment.id)
    ).all()
    return readings_rows, adjustment_rows


def rerun_axis(session: Session, axis: Axis, params: estimation.FilterParams | None = None) -> None:
    """Replay the axis from its first reading and refresh its stored summary."""
    params = params or current_params(session)
    row = _estimate_row(session, axis)  # lock first: no reading may commit between read and write
    readings_rows, adjustment_rows = axis_events(session, axis)
    state = estimation.replay(
        [to_reading(r) for r in readings_rows],
        [to_adjustment(axis, a) for a in adjustment_rows],
        params,
    )
    row.last_measured_at = readings_rows[-1].measured_at if readings_rows else None
    _store(session, row, axis, state, params)


def ingest_readings(session: Session, axis: Axis, rows: Sequence[BacklashMeasurement]) -> None:
    if not rows:
        return
    with metrics.FILTER_UPDATE_SECONDS.time():
        _ingest_readings(session, axis, rows)


def _ingest_readings(session: Session, axis: Axis, rows: Sequence[BacklashMeasurement]) -> None:
    params = current_params(session)
    estimate = _estimate_row(session, axis)
    state = _state(estimate)
    readings = sorted((to_reading(r) for r in rows), key=lambda r: r.t_day)
    if state is not None and readings[0].t_day < state.t_day:
        rerun_axis(session, axis, params)
        return
    for reading in readings:
        state = estimation.update(state, reading, params).state
    newest = max(r.measured_at for r in rows)
    if estimate.last_measured_at is None or newest > estimate.last_measured_at:
        estimate.last_measured_at = newest
    _store(session, estimate, axis, state, params)


def ingest_adjustment(session: Session, axis: Axis, row: ShimAdjustment) -> None:
    params = current_params(session)
    estimate = _estimate_row(session, axis)
    state = _state(estimate)
    adjustment = to_adjustment(axis, row)
    if state is not None and adjustment.t_day < state.t_day:
        rerun_axis(session, axis, params)
        return
    state = estimation.apply_adjustment(state, adjustment, params)
    _store(session, estimate, axis, state, params)


def forecast_for(
    axis: Axis,
    state: estimation.AxisFilterState | None,
    params: estimation.FilterParams,
    as_of: datetime | None = None,
) -> estimation.Forecast | None:
    if state is None:
        return None
    as_of_day = to_day(as_of or utcnow())
    return estimation.forecast(state, params, axis.backlash_limit_deg, max(as_of_day, state.t_day))


def _write_summary(
    row: AxisEstimate,
    axis: Axis,
    state: estimation.AxisFilterState | None,
    params: estimation.FilterParams,
) -> None:
    now = utcnow()
    forecast = forecast_for(axis, state, params, now)
    row.filter_state = state.to_dict() if state is not None else None
    row.n_readings = state.n_readings if state is not None else 0
    row.as_of = now
    row.status = estimation.axis_status(forecast, row.n_readings, to_day(now))
    row.last_step_at = from_day(state.last_step_day) if state is not None else None
    if forecast is None:
        row.backlash_deg = row.backlash_sigma_deg = None
        row.growth_deg_per_day = row.growth_sigma_deg_per_day = row.thermal_deg_per_k = None
        row.due_p10 = row.due_p50 = row.due_p90 = None
        row.due_reason = "insufficient_data"
        return
    row.backlash_deg = forecast.backlash_deg
    row.backlash_sigma_deg = forecast.backlash_sigma_deg
    row.growth_deg_per_day = forecast.growth_deg_per_day
    row.growth_sigma_deg_per_day = forecast.growth_sigma_deg_per_day
    row.thermal_deg_per_k = forecast.thermal_deg_per_k
    row.due_p10 = from_day(forecast.due_p10_day)
    row.due_p50 = from_day(forecast.due_p50_day)
    row.due_p90 = from_day(forecast.due_p90_day)
    row.due_reason = forecast.due_reason


def _store(
    session: Session,
    row: AxisEstimate,
    axis: Axis,
    state: estimation.AxisFilterState | None,
    params: estimation.FilterParams,
) -> None:
    """Persist the state and its summary, then let the alert rules look at the new estimate."""
    _write_summary(row, axis, state, params)
    on_estimate_changed(session, axis, row)


def refresh_axis(session: Session, axis: Axis) -> AxisEstimate:
    """Re-derive the summary at the present time from the stored state (no replay)."""
    row = _estimate_row(session, axis)
    _store(session, row, axis, _state(row), current_params(session))
    return row


def refit_params(session: Session) -> estimation.FilterParams:
    """Fit noise levels to the fleet's own history, store them, and re-run every axis."""
    axes = session.scalars(select(Axis)).all()
    sequences = []
    n_readings = 0
    for axis in axes:
        readings_rows, adjustment_rows = axis_events(session, axis)
        n_readings += len(readings_rows)
        sequences.append(
            (
                [to_reading(r) for r in readings_rows],
                [to_adjustment(axis, a) for a in adjustment_rows],
            )
        )
    params = estimation.fit_params(sequences)
    session.add(FilterTuning(params=params.to_dict(), n_axes=len(axes), n_readings=n_readings))
    session.commit()
    # One transaction per axis, so ingest waits for at most one axis's replay.
    for axis in axes:
        rerun_axis(session, axis, params)
        session.commit()
    return params


# --- read views -------------------------------------------------------------------------------

TARGET_RESIDUAL_SHARE = 0.1
"""Backlash to leave after an adjustment, as a share of the limit: closing the mesh to zero
would preload the worm against the wheel (friction, heat, wear), so the target keeps a margin."""


def _finite_or_none(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


def forecast_view(session: Session, axis: Axis) -> dict:
    """The forecast at the present time from the stored state (read only: nothing is written)."""
    params = current_params(session)
    estimate = session.get(AxisEstimate, axis.id)
    state = _state(estimate) if estimate is not None else None
    now = utcnow()
    forecast = forecast_for(axis, state, params, now)
    return _forecast_dict(axis, forecast, estimate.n_readings if estimate else 0, now)


def _forecast_dict(axis: Axis, forecast, n_readings: int, now: datetime) -> dict:
    if forecast is None:
        return {
            "as_of": now,
            "backlash_deg": None,
            "backlash_sigma_deg": None,
            "growth_deg_per_day": None,
            "growth_sigma_deg_per_day": None,
            "limit_deg": axis.backlash_limit_deg,
            "status": "unknown",
            "due": None,
            "due_reason": "insufficient_data",
            "thermal_deg_per_k": None,
            "n_readings": n_readings,
        }
    due = None
    if forecast.due_p50_day is not None:
        due = {
            "p10": from_day(forecast.due_p10_day),
            "p50": from_day(forecast.due_p50_day),
            "p90": from_day(forecast.due_p90_day),
        }
    return {
        "as_of": from_day(forecast.as_of_day),
        "backlash_deg": forecast.backlash_deg,
        "backlash_sigma_deg": forecast.backlash_sigma_deg,
        "growth_deg_per_day": forecast.growth_deg_per_day,
        "growth_sigma_deg_per_day": forecast.growth_sigma_deg_per_day,
        "limit_deg": forecast.limit_deg,
        "status": estimation.axis_status(forecast, n_readings, to_day(now)),
        "due": due,
        "due_reason": forecast.due_reason,
        "thermal_deg_per_k": _finite_or_none(forecast.thermal_deg_per_k),
        "n_readings": n_readings,
    }


def _decimation_index(t_day, values, max_points: int):
    import numpy as np
    from tsdownsample import MinMaxLTTBDownsampler

    if len(t_day) <= max_points:
        return None
    index = MinMaxLTTBDownsampler().downsample(
        np.asarray(t_day, dtype=np.float64), np.asarray(values, dtype=np.float64), n_out=max_points
    )
    return np.sort(index)


def history_view(session: Session, axis: Axis, max_points: int = 5000) -> dict:
    """Everything the axis trend draws, columnar, thinned to ``max_points`` per trace."""
    params = current_params(session)
    readings_rows, adjustment_rows = axis_events(session, axis)
    readings = [to_reading(r) for r in readings_rows]
    result = estimation.history(readings, [to_adjustment(axis, a) for a in adjustment_rows], params)
    now = utcnow()
    forecast = forecast_for(axis, result.state, params, now)
    index = _decimation_index(result.t_day, result.smoothed_deg, max_points)

    def column(values):
        values = list(values)
        return values if index is None else [values[i] for i in index]

    times = column(from_day(t) for t in result.t_day)
    view = {
        "serial": axis.head.serial,
        "axis": axis.name,
        "limit_deg": axis.backlash_limit_deg,
        "decimated": index is not None,
        "readings": {
            "t": times,
            "backlash_deg": column(result.measured_deg.tolist()),
            "method": column(result.method),
            "temperature_c": column(result.temperature_c),
            "outlier": column(bool(v) for v in result.outlier),
        },
        "filtered": {
            "t": times,
            "backlash_deg": column(result.filtered_deg.tolist()),
            "sigma_deg": column(result.filtered_sigma_deg.tolist()),
        },
        "smoothed": {
            "t": times,
            "backlash_deg": column(result.smoothed_deg.tolist()),
            "sigma_deg": column(result.smoothed_sigma_deg.tolist()),
            "growth_deg_per_day": column(result.smoothed_growth_deg_per_day.tolist()),
        },
        "steps": [from_day(t) for t in result.step_t_day],
        "adjustments": [
            {
                "performed_at": a.performed_at,
                "shim_change_mm": a.shim_change_mm,
                "backlash_before_deg": a.backlash_before_deg,
                "backlash_after_deg": a.backlash_after_deg,
                "technician": a.technician,
            }
            for a in adjustment_rows
        ],
        "forecast": _forecast_dict(axis, forecast, len(readings), now),
        "fan": None,
        "friction": None,
    }
    if forecast is not None and forecast.fan_t_day:
        view["fan"] = {
            "t": [from_day(t) for t in forecast.fan_t_day],
            "p10_deg": forecast.fan_p10_deg,
            "p50_deg": forecast.fan_p50_deg,
            "p90_deg": forecast.fan_p90_deg,
        }
    track = friction_track(session, axis)
    if track is not None:
        view["friction"] = {
            "t": [from_day(float(t)) for t in track.t_day],
            "friction_current_a": track.friction_a.tolist(),
            "level_a": track.level_a.tolist(),
            "sigma_a": track.sigma_a.tolist(),
        }
    return view


def friction_track(session: Session, axis: Axis):
    from shimcast.measurements.service import current_days

    days = current_days(session, axis)
    # Amperes when any day has them; an axis whose connector reports only the drive load in
    # percent is tracked in percent (over_preload compares a relative rise, so either serves).
    in_amperes = any(d.friction_current_a is not None for d in days)
    features = [
        estimation.DailyFriction(
            t_day=float(d.day),
            friction_current_a=d.friction_current_a if in_amperes else d.friction_load_pct,
            duty_a_deg=d.duty_a_deg,
            n_samples=d.n_samples,
            n_steady=d.n_constant_velocity if in_amperes else d.n_steady_load,
        )
        for d in days
    ]
    return estimation.track_friction(features) if features else None


def _drive_type_axes(session: Session, axis: Axis):
    return select(Axis.id).where(
        Axis.lead_mm == axis.lead_mm,
        Axis.pitch_diameter_mm == axis.pitch_diameter_mm,
        Axis.worm_starts == axis.worm_starts,
        Axis.wheel_teeth == axis.wheel_teeth,
    )


def learned_sensitivity(session: Session, axis: Axis):
    """Shim mm per degree removed, fitted on this axis, else on the fleet's axes of its drive type.

    Returns (sensitivity, source) where source is "axis" or "fleet", or (None, None).
    """
    for source, axis_filter in (
        ("axis", ShimAdjustment.axis_id == axis.id),
        ("fleet", ShimAdjustment.axis_id.in_(_drive_type_axes(session, axis))),
    ):
        rows = session.execute(
            select(
                ShimAdjustment.shim_change_mm,
                ShimAdjustment.backlash_before_deg,
                ShimAdjustment.backlash_after_deg,
            ).where(axis_filter)
        ).all()
        # Closing the clearance is a thinner shim: fit on the closing amount so the slope is > 0.
        fit = estimation.fit_shim_sensitivity((-change, b, a) for change, b, a in rows)
        if fit is not None and fit.well_determined and fit.mm_per_deg > 0:
            return fit, source
    return None, None


def shim_view(session: Session, axis: Axis) -> dict:
    from shimcast.core.mechanics import (
        axial_force_n,
        backlash_linear_mm,
        clamping_force_required_n,
        round_to_step_mm,
        shim_delta_mm,
        tangential_force_n,
        thermal_expansion_mm,
    )
    from shimcast.fleet.service import drive_of

    drive = drive_of(axis)
    forecast = forecast_view(session, axis)
    r_p_mm = drive.effective_wheel_pitch_radius_mm
    lambda_deg = drive.lead_angle_deg
    backlash = forecast["backlash_deg"]
    sigma = forecast["backlash_sigma_deg"] or 0.0
    notes: list[str] = []
    target_residual = TARGET_RESIDUAL_SHARE * axis.backlash_limit_deg
    if backlash is None:
        notes.append("Too few readings for an estimate: no shim change is recommended yet.")
        backlash = 0.0
    remove = max(0.0, backlash - target_residual)
    remove_conservative = max(0.0, backlash - 2.0 * sigma - target_residual)

    fit, source = learned_sensitivity(session, axis)
    model_mm_per_deg = shim_delta_mm(1.0, r_p_mm, lambda_deg, drive.shim_model)
    if fit is not None:
        mm_per_deg = fit.mm_per_deg
        notes.append(
            f"Shim sensitivity learned from {fit.n} adjustments ({source}): "
            f"{fit.mm_per_deg:.3f} ± {fit.sigma_mm_per_deg:.3f} mm/deg, "
            f"used instead of the {drive.shim_model} model's {model_mm_per_deg:.3f} mm/deg."
        )
    else:
        mm_per_deg = model_mm_per_deg
    delta = mm_per_deg * remove
    delta_conservative = mm_per_deg * remove_conservative
    step = axis.shim_step_mm
    shim_now = axis.shim_thickness_mm
    shim_new = round_to_step_mm(max(0.0, shim_now - delta), step)
    if shim_now - delta < 0:
        notes.append("The shim needed is thinner than zero: the worm pair is worn out; replace it.")
    if drive.shim_model == "lead_angle":
        notes.append(
            "lead_angle model (the article's Δx = β·r_p/tan λ) asks for 1/tan λ = "
            f"{1 / math.tan(math.radians(lambda_deg)):.1f}× the axial "
            "pitch model's shim and over-preloads a real split worm."
        )
    f_t = tangential_force_n(axis.rated_torque_nm, r_p_mm)
    f_a = axial_force_n(f_t, axis.pressure_angle_deg, lambda_deg)
    f_c = clamping_force_required_n(f_a, axis.friction_coefficient)
    clamping_ok = f_c <= axis.clamping_force_capacity_n
    if not clamping_ok:
        notes.append(
            f"The expansion sleeve's {axis.clamping_force_capacity_n:,.0f} N is below the "
            f"{f_c:,.0f} N needed at rated torque: the shim may creep under load."
        )
    operating_c = _operating_temperature_c(session, axis)
    if operating_c is not None:
        growth_mm = thermal_expansion_mm(
            axis.thermal_expansion_per_k, axis.worm_length_mm, operating_c - 20.0
        )
        notes.append(
            f"At the axis's typical {operating_c:.1f} °C the worm is {growth_mm * 1000:.1f} µm "
            f"longer than at 20 °C (ΔL = α·L0·ΔT); shim at a settled temperature."
        )
    shim_new_conservative = round_to_step_mm(max(0.0, shim_now - delta_conservative), step)
    if remove == 0.0 and forecast["backlash_deg"] is not None:
        notes.append("Backlash is within the target residual: no shim change needed.")
    return {
        "backlash_deg": backlash,
        "backlash_sigma_deg": sigma,
        "target_residual_deg": target_residual,
        "remove_deg": remove,
        "remove_conservative_deg": remove_conservative,
        "model": drive.shim_model,
        "lead_angle_deg": lambda_deg,
        "backlash_linear_mm": backlash_linear_mm(backlash, r_p_mm),  # δ = β·r_p, now
        "shim_delta_mm": delta,
        "shim_delta_conservative_mm": delta_conservative,
        "shim_now_mm": shim_now,
        "shim_new_mm": shim_new,
        "shim_new_conservative_mm": shim_new_conservative,
        # The adjustments' sign: negative = thinner; rounded to shed float noise (nm are moot).
        "shim_change_mm": round(shim_new - shim_now, 9),
        "shim_change_conservative_mm": round(shim_new_conservative - shim_now, 9),
        "step_mm": step,
        "tangential_force_n": f_t,
        "axial_force_n": f_a,
        "clamping_force_required_n": f_c,
        "clamping_force_capacity_n": axis.clamping_force_capacity_n,
        "clamping_ok": clamping_ok,
        "learned_mm_per_deg": fit.mm_per_deg if fit is not None else None,
        "learned_sigma_mm_per_deg": fit.sigma_mm_per_deg if fit is not None else None,
        "learned_n": fit.n if fit is not None else None,
        "sensitivity_source": source or "model",
        "model_mm_per_deg": model_mm_per_deg,
        "operating_temperature_c": operating_c,
        "notes": notes,
    }


def _operating_temperature_c(session: Session, axis: Axis) -> float | None:
    """Median temperature of the axis's last 20 readings that carry one."""
    temperatures = session.scalars(
        select(BacklashMeasurement.temperature_c)
        .where(
            BacklashMeasurement.axis_id == axis.id,
            BacklashMeasurement.temperature_c.is_not(None),
        )
        .order_by(BacklashMeasurement.measured_at.desc())
        .limit(20)
    ).all()
    return statistics.median(temperatures) if temperatures else None
