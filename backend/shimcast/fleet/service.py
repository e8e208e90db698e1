"""Fleet use cases: heads, axes and their drives (the fleet's list views, which join the
estimates and alerts, are ``fleet/views.py``, above those domains)."""

from collections.abc import Sequence
from typing import Protocol

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, contains_eager, selectinload

from shimcast.core.mechanics import WormDrive, geometry_errors
from shimcast.errors import Conflict, NotFound, Unprocessable, problem
from shimcast.fleet.models import AXIS_NAMES, DRIVE_FIELDS, Axis, Head
from shimcast.fleet.schemas import DriveIn, HeadCreate, HeadPatch
from shimcast.paging import within_sites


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


def add_head(session: Session, body: HeadCreate) -> Head:
    """A new head and its axes, flushed (ids given), no commit: ``pipeline.create_head`` gives
    each axis its estimate row and commits."""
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


def axes_of_site(session: Session, site: str) -> list[Axis]:
    """The axes of a site's heads, in id order."""
    query = select(Axis).join(Head, Head.id == Axis.head_id).where(Head.site == site)
    return list(session.scalars(query.order_by(Axis.id)))


def axes_by_serial(
    session: Session, serials: Sequence[str], sites: frozenset[str] = frozenset()
) -> dict[tuple[str, str], Axis]:
    """The axes of many heads in one query, by (serial, axis name), each with its head loaded;
    only heads at ``sites`` (empty: every site)."""
    query = (
        select(Axis)
        .join(Axis.head)
        .where(Head.serial.in_(sorted(set(serials))))
        .options(contains_eager(Axis.head))
    )
    rows = session.scalars(within_sites(query, Head.site, sites))
    return {(axis.head.serial, axis.name): axis for axis in rows}


class NamesAnAxis(Protocol):
    """A row of a fleet batch: it names its axis by the head's serial and the axis name."""

    @property
    def serial(self) -> str: ...

    @property
    def axis(self) -> str: ...


def named_axes(
    session: Session, rows: Sequence[NamesAnAxis], field: str, sites: frozenset[str]
) -> dict[tuple[str, str], Axis]:
    """The axes a fleet batch's ``rows`` name (``axes_by_serial``); a 422 naming
    ``["body", field, i, "serial" | "axis"]`` for every row whose head or axis does not exist
    (or is not at ``sites``), so that nothing of the batch is stored."""
    axes = axes_by_serial(session, [row.serial for row in rows], sites)
    known_heads = {serial for serial, _ in axes}
    problems = [
        problem(["body", field, i, "axis"], f"head {row.serial!r} has no axis {row.axis!r}")
        if row.serial in known_heads
        else problem(["body", field, i, "serial"], f"no head with serial {row.serial!r}")
        for i, row in enumerate(rows)
        if (row.serial, row.axis) not in axes
    ]
    if problems:
        raise Unprocessable(problems)
    return axes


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
