"""The usage store: an axis's usage days, upserted by (axis, date), and their pages."""

from collections.abc import Sequence
from datetime import date
from typing import NamedTuple

from sqlalchemy import case, func, select
from sqlalchemy.dialects.postgresql import insert as pg_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.orm import Session

from shimcast.core.usage import SampleUsage, daily_usage
from shimcast.database import utcnow
from shimcast.errors import NotFound
from shimcast.fleet.models import Axis, Head
from shimcast.measurements.bulk import CurrentBatch
from shimcast.paging import page_of
from shimcast.schemas import Page
from shimcast.usage.models import AxisUsageDay, HeadCalendar, SiteCalendar
from shimcast.usage.schemas import USAGE_MEASURES, CalendarIn, UsageDayIn

UPSERT_CHUNK = 2000
"""Rows an INSERT of usage days holds: 7 parameters each, within PostgreSQL's 65,535 and
SQLite's 32,766 a statement."""


class UsageStored(NamedTuple):
    accepted: int
    replaced: int


def upsert_days(session: Session, axis: Axis, days: Sequence[UsageDayIn]) -> UsageStored:
    """Store the days (a day already stored is replaced whole: a measure the new post lacks
    becomes null); no commit (:func:`upsert_days_many`)."""
    replaced = upsert_days_many(session, [(axis, days)])[0]
    return UsageStored(len(replaced), sum(replaced))


def upsert_days_many(
    session: Session, groups: Sequence[tuple[Axis, Sequence[UsageDayIn]]]
) -> list[list[bool]]:
    """:func:`upsert_days` for many axes: one query for the days already stored, then INSERT …
    ON CONFLICT (axis, date) DO UPDATE of every day (a statement a ``UPSERT_CHUNK``); no
    commit. Per group, aligned with its days: whether the day replaced a stored one."""
    axis_ids = sorted({axis.id for axis, _ in groups})
    dates = sorted({day.date for _, days in groups for day in days})
    known = set(
        session.execute(
            select(AxisUsageDay.axis_id, AxisUsageDay.date).where(
                AxisUsageDay.axis_id.in_(axis_ids), AxisUsageDay.date.in_(dates)
            )
        ).all()
    )
    now = utcnow()
    rows = [
        {"axis_id": axis.id, "date": day.date, "updated_at": now}
        | {name: getattr(day, name) for name in USAGE_MEASURES}
        for axis, days in groups
        for day in days
    ]
    insert = pg_insert if session.get_bind().dialect.name == "postgresql" else sqlite_insert
    # Rows in (axis, date) order: two batches over overlapping axes take the rows' locks in
    # the same order; in chunks, within the databases' limits on a statement's parameters.
    rows.sort(key=lambda r: (r["axis_id"], r["date"]))
    for start in range(0, len(rows), UPSERT_CHUNK):
        statement = insert(AxisUsageDay).values(rows[start : start + UPSERT_CHUNK])
        statement = statement.on_conflict_do_update(
            index_elements=["axis_id", "date"],
            set_={name: statement.excluded[name] for name in (*USAGE_MEASURES, "updated_at")},
        )
        session.execute(statement)
    return [[(axis.id, day.date) in known for day in days] for axis, days in groups]


EPOCH = date(1970, 1, 1)


def fold_samples(session: Session, axis: Axis, batch: CurrentBatch) -> bool:
    """Add a sample batch's travel, reversals and load-weighted travel (``core.usage``) to the
    axis's usage days (:func:`fold_days`). A batch without angles adds nothing."""
    if batch.position_deg is None or len(batch) < 2:
        return False
    return fold_days(session, axis, daily_usage(batch.t_s, batch.position_deg, batch.load_pct))


def fold_days(session: Session, axis: Axis, days: Sequence[SampleUsage]) -> bool:
    """Add days' usage (from samples or execution spans, ``core.usage``) to the axis's stored
    days; no commit. One INSERT … ON CONFLICT DO UPDATE adding to the stored day, so concurrent
    batches into one day lose nothing; a measure a day does not carry (None) leaves the stored
    one as it is. Returns whether a day was opened (the days before it are then complete: the
    caller re-runs the estimate once a day, not per batch)."""
    if not days:
        return False
    dates = [EPOCH.fromordinal(EPOCH.toordinal() + d.day) for d in days]
    known = set(
        session.scalars(
            select(AxisUsageDay.date).where(
                AxisUsageDay.axis_id == axis.id, AxisUsageDay.date.in_(dates)
            )
        )
    )
    now = utcnow()
    rows = [
        {"axis_id": axis.id, "date": on, "updated_at": now}
        | {name: getattr(d, name) for name in USAGE_MEASURES}
        for on, d in zip(dates, days, strict=True)
    ]
    insert = pg_insert if session.get_bind().dialect.name == "postgresql" else sqlite_insert
    statement = insert(AxisUsageDay).values(rows)
    table = AxisUsageDay.__table__.c
    added = {
        name: case(
            (statement.excluded[name].is_(None), table[name]),
            else_=func.coalesce(table[name], 0) + statement.excluded[name],
        )
        for name in USAGE_MEASURES
    }
    statement = statement.on_conflict_do_update(
        index_elements=["axis_id", "date"],
        set_={**added, "updated_at": statement.excluded.updated_at},
    )
    session.execute(statement)
    return any(on not in known for on in dates)


def usage_days(session: Session, axis: Axis) -> list[AxisUsageDay]:
    """The axis's usage days, oldest first: the wear clock's input."""
    return list(
        session.scalars(
            select(AxisUsageDay).where(AxisUsageDay.axis_id == axis.id).order_by(AxisUsageDay.date)
        )
    )


def page(
    session: Session,
    axis: Axis,
    limit: int,
    offset: int,
    since: date | None = None,
    until: date | None = None,
) -> Page:
    """One page of the axis's usage days in [since, until], newest first, with the total."""
    query = select(AxisUsageDay).where(AxisUsageDay.axis_id == axis.id)
    if since is not None:
        query = query.where(AxisUsageDay.date >= since)
    if until is not None:
        query = query.where(AxisUsageDay.date <= until)
    return page_of(session, query, (AxisUsageDay.date.desc(),), limit, offset, scalars=True)


def get_calendar(session: Session, site: str) -> SiteCalendar:
    calendar = session.get(SiteCalendar, site)
    if calendar is None:
        raise NotFound(f"site {site!r} has no calendar")
    return calendar


def put_calendar(session: Session, site: str, body: CalendarIn) -> SiteCalendar:
    """Store the site's plan, replacing the one before; no commit."""
    calendar = session.get(SiteCalendar, site) or SiteCalendar(site=site)
    _fill(calendar, body)
    session.add(calendar)
    session.flush()
    return calendar


def _fill(calendar: SiteCalendar | HeadCalendar, body: CalendarIn) -> None:
    calendar.hours_by_weekday = list(body.hours_by_weekday)
    calendar.exceptions = [
        {"from": e.from_.isoformat(), "to": e.to.isoformat(), "hours": e.hours}
        for e in body.exceptions
    ]
    calendar.updated_at = utcnow()


def get_head_calendar(session: Session, head: Head) -> HeadCalendar:
    calendar = session.get(HeadCalendar, head.id)
    if calendar is None:
        raise NotFound(f"head {head.serial!r} has no calendar of its own")
    return calendar


def put_head_calendar(session: Session, head: Head, body: CalendarIn) -> HeadCalendar:
    """Store the head's own plan (over its site's), replacing the one before; no commit."""
    calendar = session.get(HeadCalendar, head.id) or HeadCalendar(head_id=head.id)
    _fill(calendar, body)
    session.add(calendar)
    session.flush()
    return calendar


def delete_head_calendar(session: Session, head: Head) -> None:
    """Drop the head's own plan (its site's applies again); no commit. 404 when none."""
    session.delete(get_head_calendar(session, head))
    session.flush()
