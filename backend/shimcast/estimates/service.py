"""The estimate stage: keep each axis's filter state and stored summary current.

The filter itself is the pure ``shimcast.core.estimation``; ``adapters`` moves rows in and out of
it. A reading newer than the stored state costs one filter step. A reading older than the state, a
back-dated adjustment or a drive change re-runs the axis from its first reading. Every function
here locks the axis's estimate row, writes in the caller's transaction (no commit) and returns
the summary for the next stage; only ``fit_fleet_params`` commits (the new noise levels).
"""

from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from shimcast.core import estimation
from shimcast.database import utcnow
from shimcast.estimates.adapters import (
    axis_events,
    current_params,
    forecast_for,
    from_day,
    stored_state,
    to_adjustment,
    to_day,
    to_reading,
)
from shimcast.estimates.models import AxisEstimate, FilterTuning
from shimcast.fleet.models import Axis
from shimcast.measurements.models import BacklashMeasurement, ShimAdjustment
from shimcast.observability import metrics


def estimate_row(session: Session, axis: Axis) -> AxisEstimate:
    """The axis's estimate row, locked for the rest of the transaction on PostgreSQL.

    The lock serialises writers of one axis (two gateways posting at once, the tuning job's
    replay, the alert judge): each continues from the state the other committed instead of
    overwriting it. SQLite has one writer at a time anyway.
    """
    row = session.get(AxisEstimate, axis.id, with_for_update=True)
    if row is None:
        row = AxisEstimate(axis_id=axis.id, n_readings=0, status="unknown")
        session.add(row)
    return row


def _write_summary(
    row: AxisEstimate,
    axis: Axis,
    state: estimation.AxisFilterState | None,
    params: estimation.FilterParams,
) -> AxisEstimate:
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
        return row
    row.backlash_deg = forecast.backlash_deg
    row.backlash_sigma_deg = forecast.backlash_sigma_deg
    row.growth_deg_per_day = forecast.growth_deg_per_day
    row.growth_sigma_deg_per_day = forecast.growth_sigma_deg_per_day
    row.thermal_deg_per_k = forecast.thermal_deg_per_k
    row.due_p10 = from_day(forecast.due_p10_day)
    row.due_p50 = from_day(forecast.due_p50_day)
    row.due_p90 = from_day(forecast.due_p90_day)
    row.due_reason = forecast.due_reason
    return row


def rerun_axis(
    session: Session, axis: Axis, params: estimation.FilterParams | None = None
) -> AxisEstimate:
    """Replay the axis from its first reading and refresh its stored summary."""
    params = params or current_params(session)
    row = estimate_row(session, axis)  # lock first: no reading may commit between read and write
    readings_rows, adjustment_rows = axis_events(session, axis)
    state = estimation.replay(
        [to_reading(r) for r in readings_rows],
        [to_adjustment(axis, a) for a in adjustment_rows],
        params,
    )
    row.last_measured_at = readings_rows[-1].measured_at if readings_rows else None
    return _write_summary(row, axis, state, params)


def ingest_readings(
    session: Session, axis: Axis, rows: Sequence[BacklashMeasurement]
) -> AxisEstimate:
    """Step the filter through newly stored readings (a back-dated one re-runs the axis)."""
    if not rows:
        return estimate_row(session, axis)
    with metrics.FILTER_UPDATE_SECONDS.time():
        return _ingest_readings(session, axis, rows)


def _ingest_readings(
    session: Session, axis: Axis, rows: Sequence[BacklashMeasurement]
) -> AxisEstimate:
    estimate = estimate_row(session, axis)
    params = current_params(session)
    state = stored_state(estimate)
    readings = sorted((to_reading(r) for r in rows), key=lambda r: r.t_day)
    if state is not None and readings[0].t_day < state.t_day:
        return rerun_axis(session, axis, params)
    for reading in readings:
        state = estimation.update(state, reading, params).state
    newest = max(r.measured_at for r in rows)
    if estimate.last_measured_at is None or newest > estimate.last_measured_at:
        estimate.last_measured_at = newest
    return _write_summary(estimate, axis, state, params)


def ingest_adjustment(session: Session, axis: Axis, row: ShimAdjustment) -> AxisEstimate:
    params = current_params(session)
    estimate = estimate_row(session, axis)
    state = stored_state(estimate)
    adjustment = to_adjustment(axis, row)
    if state is not None and adjustment.t_day < state.t_day:
        return rerun_axis(session, axis, params)
    state = estimation.apply_adjustment(state, adjustment, params)
    return _write_summary(estimate, axis, state, params)


def refresh_axis(session: Session, axis: Axis) -> AxisEstimate:
    """Re-derive the summary at the present time from the stored state (no replay)."""
    row = estimate_row(session, axis)
    return _write_summary(row, axis, stored_state(row), current_params(session))


def fit_fleet_params(session: Session) -> tuple[estimation.FilterParams, list[Axis]]:
    """Fit noise levels to the fleet's own history and store them (committed).

    Returns the parameters and the axes to re-run with them (``rerun_axis``, one transaction each).
    """
    axes = list(session.scalars(select(Axis)).all())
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
    return params, axes
