"""Source use cases: the admin's CRUD, and what a running connector records.

A connector's poll is one transaction: the samples and readings of every mapped axis, the
stream position (``last_sequence``, ``instance_id``, ``watermarks``), the counters and any gap.
A crash between polls therefore loses nothing acknowledged by the machine's buffer and stores
nothing twice: the next run resumes after the stored position.
"""

import logging
from dataclasses import dataclass, field
from datetime import UTC, datetime

from sqlalchemy import select
from sqlalchemy.orm import Session

from shimcast import pipeline
from shimcast.database import utcnow
from shimcast.errors import NotFound, Unprocessable, problem
from shimcast.fleet.models import Axis, Head
from shimcast.measurements import service as measurements
from shimcast.measurements.bulk import CurrentBatch
from shimcast.measurements.schemas import BacklashIn
from shimcast.paging import page_of
from shimcast.schemas import Page
from shimcast.sources.models import Source, SourceGap
from shimcast.sources.schemas import SourceIn, SourcePatch, _check_url

log = logging.getLogger("shimcast.sources")

STREAM_FIELDS = ("url", "device")
"""Changing one of these points the source at another stream: its position starts afresh."""


def source_view(source: Source, serial: str) -> dict:
    return {
        "id": source.id,
        "kind": source.kind,
        "url": source.url,
        "serial": serial,
        "device": source.device,
        "axes": source.axes,
        "interval_s": source.interval_s,
        "enabled": source.enabled,
        "created_at": source.created_at,
        "status": source,
    }


def _head_id(session: Session, serial: str) -> int:
    head_id = session.scalar(select(Head.id).where(Head.serial == serial))
    if head_id is None:
        raise Unprocessable([problem(["body", "serial"], f"no head {serial!r}")])
    return head_id


def _mapping(body_axes) -> dict:
    return {name: mapping.model_dump(exclude_none=True) for name, mapping in body_axes.items()}


def create_source(session: Session, body: SourceIn) -> dict:
    source = Source(
        kind=body.kind,
        url=body.url,
        head_id=_head_id(session, body.serial),
        device=body.device,
        axes=_mapping(body.axes),
        interval_s=body.interval_s,
        enabled=body.enabled,
        state="idle",
        samples=0,
        gaps=0,
        restarts=0,
        watermarks={},
    )
    session.add(source)
    session.commit()
    return source_view(source, body.serial)


def _serial(session: Session, source: Source) -> str:
    return session.scalar(select(Head.serial).where(Head.id == source.head_id))


def get_source(session: Session, source_id: int) -> Source:
    source = session.get(Source, source_id)
    if source is None:
        raise NotFound(f"no source {source_id}")
    return source


def read_source(session: Session, source_id: int) -> dict:
    source = get_source(session, source_id)
    return source_view(source, _serial(session, source))


def list_sources(
    session: Session, serial: str | None, kind: str | None, limit: int, offset: int
) -> Page:
    query = select(Source, Head.serial).join(Head, Head.id == Source.head_id)
    if serial is not None:
        query = query.where(Head.serial == serial)
    if kind is not None:
        query = query.where(Source.kind == kind)
    order = (Source.created_at.desc(), Source.id.desc())
    return page_of(session, query, order, limit, offset, item=lambda row: source_view(*row))


def patch_source(session: Session, source_id: int, body: SourcePatch) -> dict:
    source = get_source(session, source_id)
    changes = body.model_dump(exclude_unset=True)
    for name in ("url", "axes", "interval_s", "enabled"):
        if name in changes and changes[name] is None:
            raise Unprocessable([problem(["body", name], "may not be null")])
    if "url" in changes:
        try:
            _check_url(source.kind, changes["url"])
        except ValueError as error:
            raise Unprocessable([problem(["body", "url"], str(error))]) from None
    if "axes" in changes:
        changes["axes"] = _mapping(body.axes)
    if any(name in changes and changes[name] != getattr(source, name) for name in STREAM_FIELDS):
        source.last_sequence = None
        source.instance_id = None
        source.state = "idle"
    for name, value in changes.items():
        setattr(source, name, value)
    source.updated_at = utcnow()
    session.commit()
    return source_view(source, _serial(session, source))


def delete_source(session: Session, source_id: int) -> None:
    session.delete(get_source(session, source_id))
    session.commit()


def gaps_page(session: Session, source_id: int, limit: int, offset: int) -> Page:
    get_source(session, source_id)
    query = select(SourceGap).where(SourceGap.source_id == source_id)
    order = (SourceGap.detected_at.desc(), SourceGap.id.desc())
    return page_of(session, query, order, limit, offset, scalars=True)


# --- what a running connector records -----------------------------------------------------


@dataclass
class Gap:
    kind: str  # "out_of_range" | "restart"
    from_sequence: int | None
    to_sequence: int | None
    lost: int | None
    message: str


@dataclass
class Reading:
    """A reversal backlash reading made by the connector; ``key`` makes it idempotent."""

    t_s: float
    backlash_deg: float
    spread_deg: float
    key: str


@dataclass
class Poll:
    """Everything one poll of a source delivers, stored in one transaction."""

    samples: dict[str, list[CurrentBatch]] = field(default_factory=dict)  # axis name → batches
    readings: dict[str, list[Reading]] = field(default_factory=dict)
    last_sequence: int | None = None
    instance_id: str | None = None
    watermarks: dict[str, float] = field(default_factory=dict)  # data item → newest t_s
    gaps: list[Gap] = field(default_factory=list)
    restarted: bool = False
    more: bool = False  # the machine has more waiting: poll again at once
    # The stored position this poll continues from; record_poll refuses it if another poller
    # (a second process on the same source) moved the position meanwhile.
    after: tuple | None = None

    def sample_count(self) -> int:
        return sum(len(batch) for batches in self.samples.values() for batch in batches)


class PositionMoved(Exception):
    """Another poller stored this source's stream meanwhile: reload the position, retry."""


def position(source: Source) -> tuple:
    return (source.last_sequence, source.instance_id, dict(source.watermarks or {}))


def record_poll(session: Session, source_id: int, poll: Poll) -> Source:
    """Store a poll's samples and readings with the stream position, in one transaction.

    The source row is locked first (FOR UPDATE on PostgreSQL) and its position compared with
    the one the poll continues from: two pollers of one source never both store a stretch.
    """
    source = session.get(Source, source_id, with_for_update=True)
    if source is None:
        raise NotFound(f"no source {source_id}")
    if poll.after is not None and position(source) != poll.after:
        session.rollback()
        raise PositionMoved(f"source {source_id} was advanced by another poller")
    axes = {
        axis.name: axis
        for axis in session.scalars(select(Axis).where(Axis.head_id == source.head_id))
    }
    touched = []
    for name, batches in poll.samples.items():
        for batch in batches:
            if len(batch):
                measurements.add_current(session, axes[name], batch)
                touched.append(name)
    for name, readings in poll.readings.items():
        rows = [
            BacklashIn(
                measured_at=datetime.fromtimestamp(r.t_s, UTC),
                backlash_deg=min(r.backlash_deg, 0.999999),
                method="reversal_probe",
                key=r.key,
            )
            for r in readings
        ]
        if rows:
            pipeline.ingest_backlash(session, axes[name], rows, [r.spread_deg for r in readings])
    for name in dict.fromkeys(touched):
        pipeline.judge_current(session, axes[name])
    for gap in poll.gaps:
        session.add(SourceGap(source_id=source.id, detected_at=utcnow(), **gap.__dict__))
        log.warning("source %s: %s gap: %s", source.id, gap.kind, gap.message)
    if poll.last_sequence is not None:
        source.last_sequence = poll.last_sequence
    if poll.instance_id is not None:
        source.instance_id = poll.instance_id
    if poll.watermarks:
        source.watermarks = {**(source.watermarks or {}), **poll.watermarks}
    source.samples += poll.sample_count()
    source.gaps += sum(1 for gap in poll.gaps if gap.kind == "out_of_range")
    source.restarts += int(poll.restarted)
    source.state = "streaming"
    source.last_error = None
    source.last_seen_at = utcnow()
    session.commit()
    poll.after = position(source)
    return source


def set_state(session: Session, source_id: int, state: str, error: str | None = None) -> None:
    """A connector's state change (``unreachable``, ``error`` …) with the error it saw."""
    source = session.get(Source, source_id)
    if source is None:
        return  # deleted while running: the runner stops it at its next look
    source.state = state
    if error is not None:
        source.last_error = error[:2000]
    session.commit()
