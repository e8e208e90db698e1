"""The estimate stage: keep each axis's filter state and stored summary current.

The filter itself is the pure ``shimcast.core.estimation``; ``adapters`` moves rows in and out of
it. A reading newer than the stored state costs one filter step. A reading older than the state, a
back-dated adjustment or a drive change re-runs the axis from its first reading. Every function
here locks the axis's estimate row, writes in the caller's transaction (no commit) and returns
the summary for the next stage; only ``fit_fleet_params`` commits (the new noise levels).
"""

from collections.abc import Sequence
from datetime import datetime
from typing import TypedDict

from sqlalchemy import inspect, select, update
from sqlalchemy.orm import Session
from sqlalchemy.orm.attributes import set_committed_value

from shimcast.core import estimation
from shimcast.core.estimation.wear_clock import DueUsage
from shimcast.core.estimation.wear_prior import with_prior
from shimcast.database import utcnow
from shimcast.estimates.adapters import (
    WEAR_CLOCK_KEY,
    AxisUsage,
    axes_events,
    axes_usage,
    axis_events,
    axis_params,
    axis_usage,
    compensation_schedules,
    current_params,
    forecast_with_usage,
    from_day,
    growth_prior_of,
    state_dict,
    stored_growth_prior,
    stored_state,
    stored_usage,
    through_control,
    to_adjustment,
    to_day,
    to_reading,
    to_readings,
)
from shimcast.estimates.models import AxisEstimate, FilterTuning
from shimcast.estimates.priors import shipped_prior
from shimcast.estimates.summary import SUMMARY_FIELDS, EstimateSummary, summary_of
from shimcast.fleet.models import Axis
from shimcast.measurements.models import BacklashMeasurement, ShimAdjustment
from shimcast.observability import metrics


def estimate_row(session: Session, axis: Axis) -> AxisEstimate:
    """The axis's estimate row, locked for the rest of the transaction on PostgreSQL.

    The lock serialises writers of one axis (two gateways posting at once, the tuning job's
    replay, the alert judge): each continues from the state the other committed instead of
    overwriting it. SQLite has one writer at a time anyway.
    """
    return estimate_rows(session, [axis])[axis.id]


def estimate_rows(session: Session, axes: Sequence[Axis]) -> dict[int, AxisEstimate]:
    """``estimate_row`` for many axes in one statement, locked in axis-id order (so two batches
    over overlapping axes wait for each other instead of deadlocking), read afresh after the
    lock so each writer continues from the state the one before it committed."""
    ids = sorted({axis.id for axis in axes})
    rows = {
        row.axis_id: row
        for row in session.scalars(
            select(AxisEstimate)
            .where(AxisEstimate.axis_id.in_(ids))
            .order_by(AxisEstimate.axis_id)
            .with_for_update()
            .execution_options(populate_existing=True)
        )
    }
    for axis_id in ids:
        if axis_id not in rows:
            rows[axis_id] = AxisEstimate(axis_id=axis_id, n_readings=0, status="unknown")
            session.add(rows[axis_id])
    return rows


class _CommonSummary(TypedDict):
    """The fields of an :class:`EstimateSummary` that do not need a forecast."""

    status: str
    n_readings: int
    last_step_at: datetime | None
    last_measured_at: datetime | None
    n_suspects: int


def summarise(
    state: estimation.AxisFilterState | None,
    forecast: estimation.Forecast | None,
    now: datetime,
    last_measured_at: datetime | None,
    usage: AxisUsage | None = None,
    due: DueUsage | None = None,
) -> EstimateSummary:
    """The summary of a filter state and its forecast at ``now`` (the forecast's times on the
    calendar; the state's on the usage clock of ``usage`` if given)."""
    n_readings = state.n_readings if state is not None else 0
    last_step = None if state is None else state.last_step_day
    if last_step is not None and usage is not None:
        last_step = usage.to_calendar(last_step)
    common = _CommonSummary(
        status=estimation.axis_status(forecast, n_readings, to_day(now)),
        n_readings=n_readings,
        last_step_at=from_day(last_step),
        last_measured_at=last_measured_at,
        n_suspects=len(state.suspect_t_day) if state is not None else 0,
    )
    if forecast is None:
        return EstimateSummary(**common, due_reason="insufficient_data")
    return EstimateSummary(
        **common,
        wear_clock="calendar" if usage is None else usage.clock.clock,
        due_usage_p50=None if due is None else due.p50,
        backlash_deg=forecast.backlash_deg,
        backlash_sigma_deg=forecast.backlash_sigma_deg,
        growth_deg_per_day=forecast.growth_deg_per_day,
        growth_sigma_deg_per_day=forecast.growth_sigma_deg_per_day,
        thermal_deg_per_k=forecast.thermal_deg_per_k,
        due_p10=from_day(forecast.due_p10_day),
        due_p50=from_day(forecast.due_p50_day),
        due_p90=from_day(forecast.due_p90_day),
        due_reason=forecast.due_reason,
        accel_probability=forecast.accel_probability,
    )


def current_summary(session: Session, axis: Axis) -> EstimateSummary:
    """The stored summary as it is, with the axis's row locked (nothing re-derived)."""
    return current_summaries(session, [axis])[0]


def current_summaries(session: Session, axes: Sequence[Axis]) -> list[EstimateSummary]:
    """``current_summary`` of many axes, their rows locked in one statement."""
    rows = estimate_rows(session, axes)
    return [summary_of(rows[axis.id]) for axis in axes]


def estimate_values(
    axis: Axis,
    state: estimation.AxisFilterState | None,
    params: estimation.FilterParams,
    now: datetime,
    last_measured_at: datetime | None,
    prior: tuple[float, float] | None = None,
    usage: AxisUsage | None = None,
) -> tuple[dict, EstimateSummary]:
    """The estimate row's columns for a filter state (state, ``as_of`` and the summary at
    ``now``) and the summary itself: what ``_write_summary`` stores, for a bulk loader too.
    ``prior``: the growth prior the state began from (default: ``params``'s, right for a
    state replayed or started with ``params``); ``usage``: the usage clock the state is on."""
    forecast, due = forecast_with_usage(axis, state, params, now, usage)
    summary = summarise(state, forecast, now, last_measured_at, usage, due)
    prior = prior or growth_prior_of(params)
    values = {
        "filter_state": state_dict(state, prior, usage) if state is not None else None,
        "as_of": now,
    }
    values.update((name, getattr(summary, name)) for name in SUMMARY_FIELDS)
    return values, summary


def _write_summary(
    row: AxisEstimate,
    axis: Axis,
    state: estimation.AxisFilterState | None,
    params: estimation.FilterParams,
    prior: tuple[float, float] | None = None,
    usage: AxisUsage | None = None,
) -> EstimateSummary:
    """Store the state and its summary on the row; the summary goes on to the judge."""
    values, summary = estimate_values(
        axis, state, params, utcnow(), row.last_measured_at, prior, usage
    )
    for name, value in values.items():
        setattr(row, name, value)
    return summary


def rerun_axis(
    session: Session, axis: Axis, params: estimation.FilterParams | None = None
) -> EstimateSummary:
    """Replay the axis from its first reading and refresh its stored summary."""
    return _rerun(session, axis, estimate_row(session, axis), params)[0]


def replay(
    axis: Axis,
    readings_rows: Sequence[BacklashMeasurement],
    adjustment_rows: Sequence[ShimAdjustment],
    params: estimation.FilterParams,
    session: Session | None = None,
    usage: AxisUsage | None = None,
) -> tuple[estimation.AxisFilterState | None, list[estimation.Reading], list[str]]:
    """The filter over an axis's whole history (rows oldest first): the state, the readings and
    their verdicts. Pure given the rows: a bulk loader that holds the rows in memory gets the
    state ``rerun_axis`` would store. With ``session``, readings taken through the control's
    compensation get it added back (``adapters.to_readings``); with ``usage`` the times are on
    its clock."""
    clock = None if usage is None else usage.clock
    readings = to_readings(session, axis, readings_rows, clock)
    state, verdicts = estimation.reading_verdicts(
        readings, params, None, [to_adjustment(axis, a, clock) for a in adjustment_rows]
    )
    return state, readings, verdicts


def _rerun(
    session: Session,
    axis: Axis,
    row: AxisEstimate,
    params: estimation.FilterParams | None = None,
    of: Sequence[estimation.Reading] = (),
) -> tuple[EstimateSummary, list[str]]:
    """``rerun_axis`` on its locked ``row`` and the verdicts of the readings ``of`` (matched by
    time, value, method). The row is locked first: no reading may commit between read and
    write."""
    params = params or axis_params(session, axis)
    readings_rows, adjustment_rows = axis_events(session, axis)
    usage = axis_usage(session, axis)
    state, readings, verdicts = replay(axis, readings_rows, adjustment_rows, params, session, usage)
    row.last_measured_at = readings_rows[-1].measured_at if readings_rows else None
    # ``of`` are on the clock the caller read them with, which is the clock replayed here
    # (usage changes re-run the axis before any reading is mapped on the new one).
    by_reading = dict(zip(readings, verdicts, strict=True))
    summary = _write_summary(row, axis, state, params, usage=usage)
    return summary, [by_reading.get(r, "used") for r in of]


def _on_calendar(state: dict | None, *, none_is: bool) -> bool:
    """Whether a stored filter state is on the calendar clock (``none_is``: for no state)."""
    if state is None:
        return none_is
    return state.get(WEAR_CLOCK_KEY, "calendar") == "calendar"


def rerun_for_usage(session: Session, axes: Sequence[Axis]) -> list[EstimateSummary | None]:
    """After usage days of ``axes`` were stored: each axis once, in one pass (its estimate rows
    locked in one statement, the fleet's parameters read once, the readings, adjustments,
    usage days, plans and compensation of all of them in one query each). Aligned with
    ``axes`` (an axis named twice is re-run once); None for an axis left as it was.

    - An axis whose stored state is on the calendar and whose days still give no usage clock
      (fewer than ``wear_clock.MIN_USAGE_DAYS`` of any measure, or forced to the calendar) is
      left as it is (None): a calendar filter reads no usage, so its replay would arrive at the
      stored state, and its summary and the judge's evidence do not read usage either (as for a
      duplicate reading, there is nothing to re-derive or judge). The lock is still taken
      before the usage days are read, so a concurrent post that brings the seventh day sees
      this one's day and replays.
    - Every other axis is replayed from its first reading on its (new) clock. The replay keeps
      the growth prior the stored state began from (the fleet prior is an axis's first
      reading's, as on the readings' path); an axis without one takes today's.
    """
    rows = estimate_rows(session, axes)
    fleet = current_params(session)
    unique = list({axis.id: axis for axis in axes}.values())
    usages = axes_usage(session, unique)

    replayed = [
        a
        for a in unique
        if usages[a.id] is not None or not _on_calendar(rows[a.id].filter_state, none_is=False)
    ]
    events = axes_events(session, replayed)
    needs_schedule = [a for a in replayed if any(map(through_control, events[a.id][0]))]
    schedules = compensation_schedules(session, needs_schedule)
    by_axis: dict[int, EstimateSummary | None] = {}
    updates: list[dict] = []
    for axis in unique:
        row, usage = rows[axis.id], usages[axis.id]
        if axis.id not in events:  # on the calendar before and after: nothing changes
            by_axis[axis.id] = None
            continue
        readings_rows, adjustment_rows = events[axis.id]
        prior = stored_growth_prior(row)
        if prior is not None:
            params = fleet.with_updates(
                growth_prior_deg_per_day=prior[0], growth_prior_sigma_deg_per_day=prior[1]
            )
        elif readings_rows:
            params = axis_params(session, axis, fleet)
        else:
            params = fleet
        clock = None if usage is None else usage.clock
        schedule = schedules.get(axis.id)
        readings = [to_reading(r, schedule, clock) for r in readings_rows]
        adjustments = [to_adjustment(axis, a, clock) for a in adjustment_rows]
        with metrics.FILTER_UPDATE_SECONDS.time():
            state, _ = estimation.reading_verdicts(readings, params, None, adjustments)
        last = readings_rows[-1].measured_at if readings_rows else None
        row_state = inspect(row)
        if not row_state.persistent or row_state.modified:
            row.last_measured_at = last
            by_axis[axis.id] = _write_summary(row, axis, state, params, usage=usage)
            continue
        values, summary = estimate_values(axis, state, params, utcnow(), last, usage=usage)
        updates.append(
            {"axis_id": axis.id, **values, "last_measured_at": last, "updated_at": utcnow()}
        )
        by_axis[axis.id] = summary
    _update_rows(session, rows, updates)
    return [by_axis[axis.id] for axis in axes]


def ingest_readings(
    session: Session, axis: Axis, rows: Sequence[BacklashMeasurement]
) -> tuple[EstimateSummary, list[str]]:
    """Step the filter through newly stored readings (a back-dated one re-runs the axis).

    Returns the summary and what the filter made of each row, aligned with ``rows``: "used",
    "suspect" (gated, awaiting confirmation) or "outlier" (``estimation.reading_verdicts``)."""
    return ingest_readings_many(session, [(axis, rows)])[0]


def ingest_readings_many(
    session: Session, batches: Sequence[tuple[Axis, Sequence[BacklashMeasurement]]]
) -> list[tuple[EstimateSummary, list[str]]]:
    """``ingest_readings`` for many axes in one transaction: their estimate rows locked in one
    statement, the fleet's parameters read once; each axis then costs one filter step per
    reading from its stored state, and its forecast. Aligned with ``batches``."""
    rows = estimate_rows(session, [axis for axis, _ in batches])
    params = current_params(session)
    # The usage clocks of the axes on one (or without a state yet), read for all at once.
    clocked = [
        axis
        for axis, stored in batches
        if stored and not _on_calendar(rows[axis.id].filter_state, none_is=False)
    ]
    usages = axes_usage(session, clocked) if len(clocked) > 1 else {}
    out: list[tuple[EstimateSummary, list[str]]] = []
    updates: list[dict] = []
    for axis, stored in batches:
        estimate = rows[axis.id]
        if not stored:
            out.append((summary_of(estimate), []))
            continue
        with metrics.FILTER_UPDATE_SECONDS.time():
            out.append(_ingest_readings(session, axis, stored, estimate, params, updates, usages))
    _update_rows(session, rows, updates)
    return out


def _update_rows(session: Session, rows: dict[int, AxisEstimate], updates: list[dict]) -> None:
    """Write the new columns of stored estimate rows in one executemany UPDATE by primary key
    (instead of the unit of work's per-object bookkeeping), and put the same values on the
    loaded rows as their committed state, so the session holds what the database now holds."""
    if not updates:
        return
    session.execute(update(AxisEstimate), updates)
    for values in updates:
        row = rows[values["axis_id"]]
        for name, value in values.items():
            set_committed_value(row, name, value)


def _ingest_readings(
    session: Session,
    axis: Axis,
    rows: Sequence[BacklashMeasurement],
    estimate: AxisEstimate,
    fleet_params: estimation.FilterParams,
    updates: list[dict] | None = None,
    usages: dict[int, AxisUsage | None] | None = None,
) -> tuple[EstimateSummary, list[str]]:
    """One axis's filter steps; with ``updates``, a stored row without pending changes gets its
    new columns appended there (the caller writes them in bulk) instead of set on the row;
    ``usages``: usage clocks read for the batch (``stored_usage`` for an axis not in it)."""
    state = stored_state(estimate)
    if usages is not None and axis.id in usages:
        usage = usages[axis.id]
    else:
        usage = stored_usage(session, axis, estimate)
    readings = to_readings(session, axis, rows, None if usage is None else usage.clock)
    if state is not None and min(r.t_day for r in readings) < state.t_day:
        return _rerun(session, axis, estimate, None, readings)
    # The fleet prior only matters for an axis's first reading: skip its query otherwise.
    params = axis_params(session, axis, fleet_params) if state is None else fleet_params
    prior = (stored_growth_prior(estimate) if state is not None else None) or growth_prior_of(
        params
    )
    state, verdicts = estimation.reading_verdicts(readings, params, state)
    newest = max(r.measured_at for r in rows)
    last = estimate.last_measured_at
    if last is None or newest > last:
        last = newest
    row_state = inspect(estimate)
    if updates is None or not row_state.persistent or row_state.modified:
        estimate.last_measured_at = last
        return _write_summary(estimate, axis, state, params, prior, usage), verdicts
    values, summary = estimate_values(axis, state, params, utcnow(), last, prior, usage)
    updates.append({"axis_id": axis.id, **values, "last_measured_at": last, "updated_at": utcnow()})
    return summary, verdicts


def ingest_adjustment(session: Session, axis: Axis, row: ShimAdjustment) -> EstimateSummary:
    params = current_params(session)
    estimate = estimate_row(session, axis)
    state = stored_state(estimate)
    usage = stored_usage(session, axis, estimate)
    adjustment = to_adjustment(axis, row, None if usage is None else usage.clock)
    if state is not None and adjustment.t_day < state.t_day:
        return _rerun(session, axis, estimate)[0]
    prior = stored_growth_prior(estimate) if state is not None else None
    state = estimation.apply_adjustment(state, adjustment, params)
    return _write_summary(estimate, axis, state, params, prior, usage)


def refresh_axis(session: Session, axis: Axis) -> EstimateSummary:
    """Re-derive the summary at the present time from the stored state (no replay)."""
    row = estimate_row(session, axis)
    params = current_params(session)
    usage = stored_usage(session, axis, row)
    return _write_summary(row, axis, stored_state(row), params, stored_growth_prior(row), usage)


def fit_fleet_params(session: Session) -> tuple[estimation.FilterParams, list[Axis]]:
    """Fit noise levels (and the accelerating-wear model, on the fleet's limit crossings) to the
    fleet's own history and store them (committed).

    Returns the parameters and the axes to re-run with them (``rerun_axis``, one transaction each).
    """
    axes = list(session.scalars(select(Axis)).all())
    sequences = []
    n_readings = 0
    for axis in axes:
        readings_rows, adjustment_rows = axis_events(session, axis)
        n_readings += len(readings_rows)
        usage = axis_usage(session, axis)  # each axis tuned on the clock it runs on
        clock = None if usage is None else usage.clock
        sequences.append(
            (
                to_readings(session, axis, readings_rows, clock),
                [to_adjustment(axis, a, clock) for a in adjustment_rows],
            )
        )
    params = with_prior(estimation.fit_params(sequences), shipped_prior())
    # The accelerating-wear model's settings, band and growth to the limit from the fleet's own
    # limit crossings, blended with the shipped prior by weight (the prior is not stored).
    params = estimation.fit_accel_model(
        sequences, params, [axis.backlash_limit_deg for axis in axes]
    )
    session.add(FilterTuning(params=params.to_dict(), n_axes=len(axes), n_readings=n_readings))
    session.commit()
    return params, axes
