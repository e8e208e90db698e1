"""Fleet use cases: heads, axes and their drives."""

from collections.abc import Sequence
from datetime import UTC, datetime, timedelta

from sqlalchemy import Select, func, or_, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, contains_eager, selectinload

from shimcast.alerts.models import OPEN_STATUSES, Alert
from shimcast.config import Settings
from shimcast.core.estimation import STATUS_RANK
from shimcast.core.mechanics import WormDrive, default_wheel_pitch_radius_mm, geometry_errors
from shimcast.errors import Conflict, NotFound, Unprocessable, problem
from shimcast.estimates.models import AxisEstimate
from shimcast.estimates.summary import SUMMARY_FIELDS, EstimateSummary, summary_of
from shimcast.fleet.models import AXIS_NAMES, DRIVE_FIELDS, Axis, Head
from shimcast.fleet.schemas import AxisSummary, DriveIn, HeadCreate, HeadPatch
from shimcast.schemas import Page

SUMMARY = frozenset(SUMMARY_FIELDS)

# A head's status is its worst axis's, by the estimation core's order
# (overdue > due > review > plan > ok > unknown).


def worst_status(statuses) -> str:
    return max(statuses, key=STATUS_RANK.__getitem__, default="unknown")


def drive_of(axis: Axis) -> WormDrive:
    return WormDrive(**{name: getattr(axis, name) for name in DRIVE_FIELDS})


def drive_out(axis: Axis) -> dict:
    drive = drive_of(axis)
    values = {name: getattr(axis, name) for name in DRIVE_FIELDS}
    values["wheel_pitch_radius_mm"] = drive.effective_wheel_pitch_radius_mm
    values["wheel_pitch_radius_is_default"] = axis.wheel_pitch_radius_mm is None
    defaults = WormDrive()
    values["default_fields"] = [
        name
        for name in DRIVE_FIELDS
        if getattr(axis, name) is None or getattr(axis, name) == getattr(defaults, name)
    ]
    values["lead_angle_deg"] = drive.lead_angle_deg
    values["reduction_ratio"] = drive.reduction_ratio
    return values


def _apply_drive(axis: Axis, drive: DriveIn, *, replace: bool) -> None:
    """Write given drive fields onto an axis; with ``replace`` unset fields return to defaults."""
    given = drive.model_dump(exclude_unset=not replace)
    defaults = WormDrive()
    for name in DRIVE_FIELDS:
        value = given.get(name)
        if value is None:
            if not replace:
                continue
            value = getattr(defaults, name)
        setattr(axis, name, value)


def geometry_problems(drive: WormDrive) -> list[dict]:
    """Geometry the mechanics cannot work with, in FastAPI's 422 ``detail`` shape."""
    return [
        problem(["body", field], message, "value_error.geometry")
        for field, message in geometry_errors(drive)
    ]


def drive_problems(axis: Axis) -> list[dict]:
    return geometry_problems(drive_of(axis))


def create_head(session: Session, body: HeadCreate) -> Head:
    head = Head(serial=body.serial, name=body.name, machine=body.machine, site=body.site)
    for axis_name in body.axes or dict.fromkeys(AXIS_NAMES, DriveIn()):
        axis = Axis(name=axis_name)
        _apply_drive(axis, (body.axes or {}).get(axis_name, DriveIn()), replace=True)
        problems = drive_problems(axis)
        if problems:
            for item in problems:
                item["loc"] = ["body", "axes", axis_name, item["loc"][-1]]
            raise Unprocessable(problems)
        head.axes.append(axis)
    session.add(head)
    try:
        session.flush()
    except IntegrityError:
        session.rollback()
        raise Conflict(f"a head with serial {body.serial!r} exists") from None
    for axis in head.axes:
        session.add(AxisEstimate(axis_id=axis.id))
    session.commit()
    return head


def get_head(session: Session, serial: str) -> Head:
    head = session.scalar(
        select(Head).where(Head.serial == serial).options(selectinload(Head.axes))
    )
    if head is None:
        raise NotFound(f"no head with serial {serial!r}")
    return head


def get_axis(session: Session, serial: str, axis_name: str) -> Axis:
    axis = session.scalar(
        select(Axis).join(Head).where(Head.serial == serial, Axis.name == axis_name)
    )
    if axis is None:
        get_head(session, serial)  # 404 for the head first, when it is the head that is missing
        raise NotFound(f"head {serial!r} has no axis {axis_name!r}")
    return axis


def axes_by_serial(session: Session, serials: Sequence[str]) -> dict[tuple[str, str], Axis]:
    """The axes of many heads in one query, by (serial, axis name), each with its head loaded."""
    rows = session.scalars(
        select(Axis)
        .join(Axis.head)
        .where(Head.serial.in_(sorted(set(serials))))
        .options(contains_eager(Axis.head))
    )
    return {(axis.head.serial, axis.name): axis for axis in rows}


def patch_head(session: Session, serial: str, body: HeadPatch) -> Head:
    head = get_head(session, serial)
    for name, value in body.model_dump(exclude_unset=True).items():
        if value is not None:
            setattr(head, name, value)
    session.commit()
    return head


def replace_drive(session: Session, axis: Axis, body: DriveIn) -> Axis:
    """Write the drive onto the axis (no commit: the estimate is re-run in the same transaction)."""
    _apply_drive(axis, body, replace=True)
    problems = drive_problems(axis)
    if problems:
        raise Unprocessable(problems)
    session.flush()
    return axis


def open_alert_counts(session: Session, axis_ids: Sequence[int]) -> dict[int, int]:
    if not axis_ids:
        return {}
    rows = session.execute(
        select(Alert.axis_id, func.count())
        .where(Alert.axis_id.in_(axis_ids), Alert.status.in_(OPEN_STATUSES))
        .group_by(Alert.axis_id)
    )
    return dict(rows.all())


def is_stale(last_measured_at: datetime | None, now: datetime, interval_days: float) -> bool:
    """Stale: measured once, but not within the site's reading interval. Never measured is
    ``unknown`` (no estimate yet), not stale."""
    if last_measured_at is None:
        return False
    if last_measured_at.tzinfo is None:
        last_measured_at = last_measured_at.replace(tzinfo=UTC)
    return now - last_measured_at > timedelta(days=interval_days)


def axis_summary(
    name: str,
    limit_deg: float,
    summary: EstimateSummary,
    open_alerts: int,
    stale_after_days: float,
    wheel_pitch_radius_mm: float,
    now: datetime,
) -> AxisSummary:
    """An axis's line in the fleet and head views: its estimate summary and what is beside it."""
    shown = {name: getattr(summary, name) for name in AxisSummary.model_fields if name in SUMMARY}
    return AxisSummary(
        **shown,
        name=name,
        limit_deg=limit_deg,
        open_alerts=open_alerts,
        stale=is_stale(summary.last_measured_at, now, stale_after_days),
        wheel_pitch_radius_mm=wheel_pitch_radius_mm,
    )


def axis_view(session: Session, axis: Axis, settings: Settings) -> dict:
    """One axis: its summary, serial, reading count and drive."""
    summary = summary_of(session.get(AxisEstimate, axis.id))
    line = axis_summary(
        axis.name,
        axis.backlash_limit_deg,
        summary,
        open_alert_counts(session, [axis.id]).get(axis.id, 0),
        settings.stale_after_days_for(axis.head.site),
        drive_of(axis).effective_wheel_pitch_radius_mm,
        datetime.now(UTC),
    )
    return {
        **line.model_dump(),
        "serial": axis.head.serial,
        "n_readings": summary.n_readings,
        "drive": drive_out(axis),
    }


def _head_filter(query: Select, site: str | None, q: str | None) -> Select:
    if site:
        query = query.where(Head.site == site)
    if q:
        # The search is literal: % and _ in it are not wildcards.
        escaped = q.lower().replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
        pattern = f"%{escaped}%"
        query = query.where(
            or_(
                func.lower(column).like(pattern, escape="\\")
                for column in (Head.serial, Head.name, Head.machine)
            )
        )
    return query


def _summaries(session: Session, head_ids, settings: Settings) -> list[dict]:
    """Heads with their axis summaries from one joined query over the stored summary columns.

    ``head_ids`` is a subquery of head ids, so the cost follows the number of heads, not the
    length of their history; the filter state JSON is never read here.
    """
    # Counted per axis of the page (index on alerts.axis_id), not grouped over the whole fleet's
    # open alerts: the page costs the same on 50 heads as on 10,000 (bench/scale.py).
    open_alerts = (
        select(func.count())
        .where(Alert.axis_id == Axis.id, Alert.status.in_(OPEN_STATUSES))
        .correlate(Axis)
        .scalar_subquery()
    )
    e = AxisEstimate
    rows = session.execute(
        select(
            Head.serial,
            Head.name,
            Head.machine,
            Head.site,
            Axis.name.label("axis"),
            Axis.backlash_limit_deg,
            Axis.wheel_pitch_radius_mm,
            Axis.lead_mm,
            Axis.worm_starts,
            Axis.wheel_teeth,
            open_alerts.label("open_alerts"),
            *(getattr(e, name) for name in SUMMARY_FIELDS),
        )
        .where(Head.id.in_(head_ids))
        .outerjoin(Axis, Axis.head_id == Head.id)
        .outerjoin(e, e.axis_id == Axis.id)
        .order_by(Head.serial, Axis.name)
    ).all()
    heads: list[dict] = []
    now = datetime.now(UTC)
    for row in rows:
        if not heads or heads[-1]["serial"] != row.serial:
            heads.append(
                {
                    "serial": row.serial,
                    "name": row.name,
                    "machine": row.machine,
                    "site": row.site,
                    "axes": [],
                }
            )
        if row.axis is None:
            continue
        r_p_mm = row.wheel_pitch_radius_mm
        if r_p_mm is None:
            r_p_mm = default_wheel_pitch_radius_mm(row.lead_mm, row.worm_starts, row.wheel_teeth)
        line = axis_summary(
            row.axis,
            row.backlash_limit_deg,
            summary_of(row),
            row.open_alerts,
            settings.stale_after_days_for(row.site),
            r_p_mm,
            now,
        )
        heads[-1]["axes"].append(line.model_dump())
    for head in heads:
        head["status"] = worst_status(axis["status"] for axis in head["axes"])
        head["stale"] = any(axis["stale"] for axis in head["axes"])
    return heads


def head_view(session: Session, head: Head, settings: Settings) -> dict:
    return _summaries(session, select(Head.id).where(Head.id == head.id), settings)[0]


def list_heads(
    session: Session,
    *,
    site: str | None,
    status_filter: str | None,
    stale: bool | None,
    q: str | None,
    limit: int,
    offset: int,
    settings: Settings,
) -> Page:
    ids = _head_filter(select(Head.id), site, q)
    if status_filter is None and stale is None:
        total = session.scalar(_head_filter(select(func.count(Head.id)), site, q)) or 0
        page = ids.order_by(Head.serial).limit(limit).offset(offset).subquery()
        return Page(total=total, items=_summaries(session, select(page.c.id), settings))
    # Status and staleness are derived from the axes, so filter on the derived values.
    views = [
        v
        for v in _summaries(session, ids, settings)
        if (status_filter is None or v["status"] == status_filter)
        and (stale is None or v["stale"] == stale)
    ]
    return Page(total=len(views), items=views[offset : offset + limit])
