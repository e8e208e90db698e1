"""A write's one way through the shell: store → estimate → judge → notify, forward only.

Each stage gets the result of the one before and calls nothing earlier:

    measurements.service   store the rows                  → the rows stored
    estimates.service      update the axis's filter state  → the estimate summary (row locked)
    alerts.lifecycle       judge the summary by the rules  → the alert changes
    alerts.outbox          write their events and outbox rows; after commit: SSE + webhook workers

This module is the only one that knows the order. Each ``add_…`` function, ``replace_drive``,
``refresh_axis`` and ``retune`` is one transaction and commits it, so a write answered 2xx is
stored, estimated and judged, or none of it is; ``ingest_backlash``, ``ingest_adjustment``,
``judge_current`` and ``rerun_axis`` leave the commit to a caller that writes more in the same
transaction (a connector's poll, a completed job, a bulk loader).
"""

from collections.abc import Sequence
from typing import NamedTuple

from sqlalchemy.orm import Session

from shimcast.alerts import lifecycle, outbox, rules
from shimcast.compensation import service as compensation
from shimcast.config import settings_of
from shimcast.core.estimation import FilterParams
from shimcast.core.usage import SampleUsage
from shimcast.estimates import service as estimates
from shimcast.estimates.evidence import evidence_for
from shimcast.estimates.models import AxisEstimate
from shimcast.estimates.summary import EstimateSummary
from shimcast.fleet import service as fleet
from shimcast.fleet.models import Axis, Head
from shimcast.fleet.schemas import DriveIn, HeadCreate
from shimcast.i18n import msg
from shimcast.measurements import service as measurements
from shimcast.measurements.bulk import CurrentBatch
from shimcast.measurements.models import PositioningRun, ShimAdjustment
from shimcast.measurements.schemas import AdjustmentIn, BacklashIn
from shimcast.measurements.service import BacklashGroup
from shimcast.times import json_time
from shimcast.usage import service as usage
from shimcast.usage.models import HeadCalendar, SiteCalendar
from shimcast.usage.schemas import CalendarIn, UsageDayIn


def _judge(
    session: Session, axis: Axis, summary: EstimateSummary, *, with_friction: bool | None = None
) -> None:
    _judge_many(session, [(axis, summary)], with_friction=with_friction)


def _judge_many(
    session: Session,
    judged: list[tuple[Axis, EstimateSummary]],
    *,
    with_friction: bool | None = None,
) -> None:
    """Judge (with the estimate stage's evidence, as the rules ask for it), then notify."""

    def evidence_of(axes: Sequence[Axis], prefetch: Sequence[bool]):
        return evidence_for(session, axes, prefetch)

    changes = lifecycle.judge_many(
        session, judged, evidence_of, settings_of(session), with_friction=with_friction
    )
    outbox.emit_all(session, changes)


def create_head(session: Session, body: HeadCreate) -> Head:
    """A new head; each axis gets its (empty) estimate row, which the estimate stage locks."""
    head = fleet.add_head(session, body)
    session.add_all(AxisEstimate(axis_id=axis.id) for axis in head.axes)
    session.commit()
    return head


def resolve_answered(
    session: Session, axis: Axis, reason: dict, answered: tuple[str, ...] | None = None
) -> list[int]:
    """Resolve the open alerts work on the axis answers (``lifecycle.resolve_answered``) and
    write their events; no commit. Returns the alert ids, sorted."""
    changes = lifecycle.resolve_answered(session, axis, reason, answered)
    outbox.emit_all(session, changes)
    return sorted(change.alert.id for change in changes)


class BacklashIngested(NamedTuple):
    """What a batch became: stored and duplicate counts, and the batch indices of the stored
    readings the filter doubts (reported, never dropped)."""

    accepted: int
    duplicates: int
    suspect: list[int]  # out of the gate, awaiting confirmation by a later reading
    outliers: list[int]  # out of the gate and refuted
    future: list[int] = []  # dated more than an hour ahead of the server clock (flagged)


def ingest_backlash(
    session: Session,
    axis: Axis,
    rows: list[BacklashIn],
    spreads: list[float | None] | None = None,
) -> BacklashIngested:
    """Store readings (a known ``key`` is a duplicate), estimate, judge; the caller commits."""
    return ingest_backlash_groups(session, [BacklashGroup(axis, rows, spreads)])


def ingest_backlash_groups(session: Session, groups: list[BacklashGroup]) -> BacklashIngested:
    """``ingest_backlash`` for a batch over many axes, stage by stage for the whole batch: one
    INSERT of every row, one statement locking the estimate rows, each axis's filter stepped
    from its stored state, one judgement pass; the caller commits. Indices are the groups'
    ``batch_index`` (default: positions in the group)."""
    stored = measurements.add_backlash_groups(session, groups)
    fresh = [(g.axis, s) for g, s in zip(groups, stored, strict=True) if s.rows]
    duplicates = sum(s.duplicates for s in stored)
    if not fresh:  # duplicates only: the estimates did not change, nothing to judge
        return BacklashIngested(0, duplicates, [], [])
    estimated = estimates.ingest_readings_many(session, [(axis, s.rows) for axis, s in fresh])
    _judge_many(session, [(axis, e[0]) for (axis, _), e in zip(fresh, estimated, strict=True)])
    pairs = [
        (i, verdict)
        for (_, s), (_, verdicts) in zip(fresh, estimated, strict=True)
        for i, verdict in zip(s.batch_index, verdicts, strict=True)
    ]
    future = [
        i for _, s in fresh for i, row in zip(s.batch_index, s.rows, strict=True) if row.future
    ]
    return BacklashIngested(
        len(pairs),
        duplicates,
        sorted(i for i, v in pairs if v == "suspect"),
        sorted(i for i, v in pairs if v == "outlier"),
        sorted(future),
    )


def judge_current(session: Session, axis: Axis) -> None:
    """Judge an axis on its daily friction features after current was stored; no commit."""
    _judge(session, axis, estimates.current_summary(session, axis), with_friction=True)


def add_backlash(
    session: Session,
    axis: Axis,
    rows: list[BacklashIn],
    spreads: list[float | None] | None = None,
) -> BacklashIngested:
    """``ingest_backlash`` in a transaction of its own."""
    ingested = ingest_backlash(session, axis, rows, spreads)
    session.commit()
    return ingested


def add_backlash_groups(session: Session, groups: list[BacklashGroup]) -> BacklashIngested:
    """``ingest_backlash_groups`` in a transaction of its own (``POST /api/v1/backlash``)."""
    ingested = ingest_backlash_groups(session, groups)
    session.commit()
    return ingested


def store_current(session: Session, axis: Axis, batch: CurrentBatch) -> int:
    """Store samples, their daily friction features and their usage (travel, reversals,
    load-weighted travel from the angles); when they open a usage day the axis is re-run on its
    wear clock (the days before are complete). No judgement, no commit: ``judge_current``
    follows (a connector's poll stores several batches first). Returns the samples stored."""
    stored = measurements.add_current_batch(session, axis, batch)
    # Only the samples stored count: a retried batch adds no travel twice.
    if len(stored) and usage.fold_samples(session, axis, stored):
        estimates.rerun_for_usage(session, [axis])
    return len(stored)


def store_running(session: Session, axis: Axis, days: list[SampleUsage]) -> None:
    """Add running hours a connector read from the control's execution state to the axis's
    usage days; a day opened re-runs the axis on its wear clock (as ``store_current``). No
    judgement, no commit (the connector's poll commits)."""
    if usage.fold_days(session, axis, days):
        estimates.rerun_for_usage(session, [axis])


def add_current(session: Session, axis: Axis, batch: CurrentBatch) -> int:
    """Store motor current, its daily friction features and usage; judge over_preload on them."""
    accepted = store_current(session, axis, batch)
    judge_current(session, axis)
    session.commit()
    return accepted


def add_positioning(session: Session, axis: Axis, body) -> PositioningRun:
    run, reading = measurements.add_positioning(session, axis, body)
    _judge(session, axis, estimates.ingest_readings(session, axis, [reading])[0])
    session.commit()
    return run


def add_reversal_readings(
    session: Session, axis: Axis, columns: dict, detector_options: dict
) -> dict:
    made = measurements.reversal_readings(axis, columns, detector_options)
    ingested = (
        add_backlash(session, axis, made.rows, made.spreads)
        if made.rows
        else BacklashIngested(0, 0, [], [])
    )
    return {**made.report, **ingested._asdict()}


def ingest_adjustment(session: Session, axis: Axis, body: AdjustmentIn) -> ShimAdjustment:
    """Store an adjustment, estimate, judge; the caller commits (a completed job adds its own)."""
    row = measurements.add_adjustment(session, axis, body)
    _judge(session, axis, estimates.ingest_adjustment(session, axis, row))
    return row


def add_adjustment(session: Session, axis: Axis, body: AdjustmentIn) -> ShimAdjustment:
    """An adjustment recorded without a job: it answers the axis's adjustment-family alert as a
    completed job does (resolved first; the judgement after it fires a new one if the condition
    still holds). Jump and preload alerts are left to their rules, which look at the adjustment."""
    reason = msg("resolution.adjustment", performed_at=json_time(body.performed_at))
    resolve_answered(session, axis, reason, rules.ADJUSTMENT_FAMILY)
    row = ingest_adjustment(session, axis, body)
    session.commit()
    return row


def add_compensation(session: Session, axis: Axis, body, entered_by: str | None):
    """Store a compensation entry; the readings taken through the control change with it, so
    the axis is re-run and judged; committed."""
    row = compensation.add_entry(session, axis, body, entered_by)
    _judge(session, axis, estimates.rerun_axis(session, axis))
    session.commit()
    return row


def set_void(
    session: Session,
    axis: Axis,
    kind: str,
    row_id: int,
    *,
    void: bool,
    by: str,
    reason: str | None = None,
):
    """Void or unvoid a reading or adjustment entered by mistake (it stays stored), re-run the
    axis without it (or with it again) and judge the new estimate: the alerts it raised resolve
    by their rules. One transaction; the request's audit entry commits with it."""
    row = measurements.set_void(session, axis, kind, row_id, void=void, by=by, reason=reason)
    _judge(session, axis, estimates.rerun_axis(session, axis))
    session.commit()
    return row


def add_usage(session: Session, axis: Axis, days: list[UsageDayIn]) -> usage.UsageStored:
    """Store usage days (upserted by date); the wear clock under every reading moves with them,
    so the axis is re-run (``estimates.rerun_for_usage``) and judged; committed."""
    replaced = add_usage_groups(session, [(axis, days)])[0]
    return usage.UsageStored(len(replaced), sum(replaced))


def add_usage_groups(
    session: Session, groups: list[tuple[Axis, list[UsageDayIn]]]
) -> list[list[bool]]:
    """``add_usage`` for many axes in one transaction (``POST /api/v1/usage``): every day
    stored, each axis re-run once on its wear clock (``estimates.rerun_for_usage``, one pass),
    one judgement pass over those re-run; committed. Per group, aligned with its days: whether
    the day replaced a stored one."""
    replaced = usage.upsert_days_many(session, groups)
    axes = list({axis.id: axis for axis, _ in groups}.values())
    summaries = estimates.rerun_for_usage(session, axes)
    # An axis left on the calendar clock is as it was (None): nothing to judge.
    judged = [(axis, s) for axis, s in zip(axes, summaries, strict=True) if s is not None]
    if judged:
        _judge_many(session, judged)
    session.commit()
    return replaced


def set_site_calendar(session: Session, site: str, body: CalendarIn) -> SiteCalendar:
    """Store a site's plan; the summaries of its axes (their due dates, on a usage clock,
    come through the plan) are re-derived and judged; committed."""
    calendar = usage.put_calendar(session, site, body)
    for axis in fleet.axes_of_site(session, site):
        _judge(session, axis, estimates.refresh_axis(session, axis))
    session.commit()
    return calendar


def set_head_calendar(session: Session, head: Head, body: CalendarIn) -> HeadCalendar:
    """Store a head's own plan (its axes' forecasts prefer it over the site's); their
    summaries are re-derived and judged; committed."""
    calendar = usage.put_head_calendar(session, head, body)
    for axis in head.axes:
        _judge(session, axis, estimates.refresh_axis(session, axis))
    session.commit()
    return calendar


def drop_head_calendar(session: Session, head: Head) -> None:
    """Drop a head's own plan: its axes follow the site's again; committed."""
    usage.delete_head_calendar(session, head)
    for axis in head.axes:
        _judge(session, axis, estimates.refresh_axis(session, axis))
    session.commit()


def replace_drive(session: Session, axis: Axis, body: DriveIn) -> Axis:
    """A new drive changes the shim model under every adjustment: re-run the axis."""
    fleet.replace_drive(session, axis, body)
    _judge(session, axis, estimates.rerun_axis(session, axis))
    session.commit()
    return axis


def refresh_axis(session: Session, axis: Axis) -> None:
    """The timer's pass over one axis: the summary at the present time, every rule evaluated."""
    _judge(session, axis, estimates.refresh_axis(session, axis), with_friction=True)
    session.commit()


def rerun_axis(session: Session, axis: Axis, params: FilterParams | None = None) -> None:
    """Replay and judge one axis without committing: bulk loaders batch many axes a transaction."""
    _judge(session, axis, estimates.rerun_axis(session, axis, params))


def judge_stored(session: Session, axes: list[Axis]) -> None:
    """Judge axes on their stored summaries (nothing re-derived), one pass for all of them, no
    commit: a bulk loader that wrote the estimate rows itself opens the alerts they call for."""
    summaries = estimates.current_summaries(session, axes)
    _judge_many(session, list(zip(axes, summaries, strict=True)))


def retune(session: Session) -> FilterParams:
    """Refit the filter's noise levels on the fleet, then re-run and judge every axis, one
    transaction per axis, so ingest waits for at most one axis's replay."""
    params, axes = estimates.fit_fleet_params(session)
    for axis in axes:
        _judge(session, axis, estimates.rerun_axis(session, axis, params))
        session.commit()
    return params
