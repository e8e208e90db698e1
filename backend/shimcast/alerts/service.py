"""Alert and webhook use cases of the API: list and acknowledge alerts, manage subscriptions,
read the delivery log. Each command is one transaction, committed here."""

import base64
import os
from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from shimcast.alerts.models import (
    Alert,
    AlertEvent,
    AlertSilence,
    WebhookAttempt,
    WebhookDelivery,
    WebhookSubscription,
    silence_covers,
)
from shimcast.alerts.outbox import emit, silence_queued
from shimcast.alerts.schemas import alert_json, webhook_json
from shimcast.database import utcnow
from shimcast.errors import Conflict, NotFound, Unprocessable, problem
from shimcast.fleet.models import Axis, Head
from shimcast.paging import page_of, where_given
from shimcast.schemas import Page


def _alert_query():
    return (
        select(Alert, Head.serial, Axis.name, Head.site)
        .join(Axis, Alert.axis_id == Axis.id)
        .join(Head, Axis.head_id == Head.id)
    )


def _silences_of(session: Session, axis_ids: set[int]) -> dict[int, int]:
    """axis id → the oldest active silence covering it, for the axes that have one."""
    if not axis_ids:
        return {}
    rows = session.execute(
        select(Axis.id, func.min(AlertSilence.id))
        .join(AlertSilence, silence_covers(Axis.head_id, Axis.name, utcnow()))
        .where(Axis.id.in_(axis_ids))
        .group_by(Axis.id)
    )
    return {key: value for key, value in rows}


def _items(session: Session, rows) -> list[dict]:
    silences = _silences_of(session, {row[0].axis_id for row in rows})
    return [alert_json(*row, silences.get(row[0].axis_id)) for row in rows]


def list_alerts(
    session: Session,
    *,
    status_filter: str | None,
    serial: str | None,
    axis: str | None,
    severity: str | None,
    rule: str | None,
    limit: int,
    offset: int,
) -> Page:
    query = where_given(
        _alert_query(),
        (Alert.status, status_filter),
        (Head.serial, serial),
        (Axis.name, axis),
        (Alert.severity, severity),
        (Alert.rule, rule),
    )
    order = (Alert.started_at.desc(), Alert.id.desc())
    return page_of(session, query, order, limit, offset, items=lambda rows: _items(session, rows))


def get_alert(session: Session, alert_id: int) -> dict:
    row = session.execute(_alert_query().where(Alert.id == alert_id)).first()
    if row is None:
        raise NotFound(f"no alert {alert_id}")
    return _items(session, [row])[0]


def _mark_acknowledged(
    session: Session, alert: Alert, who: str | None, note: str | None, now: datetime
) -> None:
    """firing → acknowledged, with its ``alert.acknowledged`` event."""
    alert.status = "acknowledged"
    alert.acknowledged_at = now
    alert.acknowledged_by = who
    alert.ack_note = note
    alert.updated_at = now
    emit(session, session.get(Axis, alert.axis_id), alert, "alert.acknowledged", now)


def acknowledge(session: Session, alert_id: int, who: str | None, note: str | None) -> dict:
    """firing → acknowledged. A later ack of an acknowledged alert appends its note to the
    alert's notes (without a note it changes nothing); a resolved alert: 409."""
    alert = session.scalar(select(Alert).where(Alert.id == alert_id).with_for_update())
    if alert is None:
        raise NotFound(f"no alert {alert_id}")
    if alert.status == "resolved":
        raise Conflict(f"alert {alert_id} is already resolved")
    now = utcnow()
    changed = bool(note) or alert.status == "firing"
    if note:
        entry = {"at": now.isoformat(), "by": who, "note": note}
        alert.notes = [*(alert.notes or []), entry]  # a new list: JSON columns track assignment
    if alert.status == "firing":
        _mark_acknowledged(session, alert, who, note, now)
    elif note:
        alert.updated_at = now
    if changed:
        session.commit()
    return get_alert(session, alert_id)


def acknowledge_many(session: Session, ids: list[int], who: str | None, note: str | None) -> dict:
    """Acknowledge several alerts in one transaction. An unknown id is a 422 naming its index
    and acknowledges nothing; acknowledged or resolved ones are left as they are (unchanged)."""
    wanted = list(dict.fromkeys(ids))
    rows = {
        alert.id: alert
        for alert in session.scalars(
            select(Alert).where(Alert.id.in_(wanted)).order_by(Alert.id).with_for_update()
        )
    }
    missing = [i for i, alert_id in enumerate(ids) if alert_id not in rows]
    if missing:
        raise Unprocessable(
            [problem(["body", "ids", i], f"no alert {ids[i]}", "not_found") for i in missing]
        )
    now = utcnow()
    acknowledged, unchanged = [], []
    for alert_id in wanted:
        alert = rows[alert_id]
        if alert.status != "firing":
            unchanged.append(alert_id)
            continue
        _mark_acknowledged(session, alert, who, note, now)
        acknowledged.append(alert_id)
    session.commit()
    items = [get_alert(session, alert_id) for alert_id in wanted]
    return {"acknowledged": acknowledged, "unchanged": unchanged, "items": items}


# --- silences -----------------------------------------------------------------------------------


def _silenced_counts(session: Session, silence_ids: list[int]) -> dict[int, int]:
    """silence id → deliveries it kept from being sent (at emit time or cancelled queued)."""
    if not silence_ids:
        return {}
    rows = session.execute(
        select(WebhookDelivery.silence_id, func.count())
        .where(WebhookDelivery.silence_id.in_(silence_ids))
        .group_by(WebhookDelivery.silence_id)
    )
    return {key: value for key, value in rows}


def _silence_out(silence: AlertSilence, serial: str, now, silenced_deliveries: int) -> dict:
    return {
        "id": silence.id,
        "serial": serial,
        "axis": silence.axis,
        "reason": silence.reason,
        "created_by": silence.created_by,
        "created_at": silence.created_at,
        "expires_at": silence.expires_at,
        "ended_at": silence.ended_at,
        "active": silence.ended_at is None and silence.expires_at > now,
        "silenced_deliveries": silenced_deliveries,
    }


def create_silence(session: Session, body, who: str | None) -> dict:
    head = session.scalar(select(Head).where(Head.serial == body.serial))
    if head is None:
        raise Unprocessable([problem(["body", "serial"], f"no head {body.serial!r}")])
    now = utcnow()
    if body.expires_at <= now:
        raise Unprocessable([problem(["body", "expires_at"], "lies in the past")])
    silence = AlertSilence(
        head_id=head.id,
        axis=body.axis,
        reason=body.reason,
        created_by=who,
        created_at=now,
        expires_at=body.expires_at,
    )
    session.add(silence)
    session.flush()
    cancelled = silence_queued(session, silence, now)
    session.commit()
    return _silence_out(silence, head.serial, now, cancelled)


def list_silences(
    session: Session, active: bool | None, serial: str | None, limit: int, offset: int
) -> Page:
    now = utcnow()
    query = select(AlertSilence, Head.serial).join(Head, AlertSilence.head_id == Head.id)
    is_active = AlertSilence.ended_at.is_(None) & (AlertSilence.expires_at > now)
    if active is True:
        query = query.where(is_active)
    elif active is False:
        query = query.where(~is_active)
    query = where_given(query, (Head.serial, serial))

    def items(rows) -> list[dict]:
        counts = _silenced_counts(session, [silence.id for silence, _ in rows])
        return [_silence_out(s, serial, now, counts.get(s.id, 0)) for s, serial in rows]

    order = (AlertSilence.created_at.desc(), AlertSilence.id.desc())
    return page_of(session, query, order, limit, offset, items=items)


def end_silence(session: Session, silence_id: int) -> dict:
    row = session.execute(
        select(AlertSilence, Head.serial)
        .join(Head, AlertSilence.head_id == Head.id)
        .where(AlertSilence.id == silence_id)
    ).first()
    if row is None:
        raise NotFound(f"no silence {silence_id}")
    silence, serial = row
    now = utcnow()
    if silence.ended_at is None and silence.expires_at > now:
        silence.ended_at = now
        session.commit()
    counts = _silenced_counts(session, [silence.id])
    return _silence_out(silence, serial, now, counts.get(silence.id, 0))


def new_secret() -> str:
    """A Standard Webhooks signing secret: ``whsec_`` + base64 of 24 random bytes."""
    return "whsec_" + base64.b64encode(os.urandom(24)).decode()


def create_subscription(
    session: Session,
    *,
    kind: str,
    url: str | None,
    recipients: list[str] | None,
    min_severity: str,
    site: str | None,
    created_by: str | None,
) -> WebhookSubscription:
    """A target; the router has checked that ``url`` or ``recipients`` suits ``kind``."""
    subscription = WebhookSubscription(
        kind=kind,
        url=url or "",
        recipients=list(dict.fromkeys(recipients)) if recipients else None,
        secret=new_secret(),
        min_severity=min_severity,
        site=site,
        created_at=utcnow(),
        created_by=created_by,
    )
    session.add(subscription)
    session.commit()
    return subscription


def list_subscriptions(session: Session, limit: int, offset: int) -> Page:
    """The webhooks, newest first, as ``webhook_json`` items."""
    query = select(WebhookSubscription)
    order = (WebhookSubscription.id.desc(),)
    return page_of(session, query, order, limit, offset, item=webhook_json, scalars=True)


def get_subscription(session: Session, subscription_id: int) -> WebhookSubscription:
    subscription = session.get(WebhookSubscription, subscription_id)
    if subscription is None:
        raise NotFound(f"no webhook {subscription_id}")
    return subscription


def delete_subscription(session: Session, subscription_id: int) -> None:
    """Remove the subscription; its pending deliveries go with it (nothing more is sent)."""
    subscription = get_subscription(session, subscription_id)
    session.delete(subscription)
    session.commit()


def list_deliveries(
    session: Session, subscription_id: int, status_filter: str | None, limit: int, offset: int
) -> Page:
    get_subscription(session, subscription_id)
    query = (
        select(WebhookDelivery, AlertEvent.type, AlertEvent.alert_id)
        .join(AlertEvent, WebhookDelivery.event_id == AlertEvent.id)
        .where(WebhookDelivery.subscription_id == subscription_id)
    )
    query = where_given(query, (WebhookDelivery.status, status_filter))
    page = page_of(session, query, (WebhookDelivery.id.desc(),), limit, offset)
    rows = page.items
    attempts: dict[int, list[dict]] = {delivery.id: [] for delivery, _, _ in rows}
    if attempts:
        for attempt in session.scalars(
            select(WebhookAttempt)
            .where(WebhookAttempt.delivery_id.in_(list(attempts)))
            .order_by(WebhookAttempt.id)
        ):
            attempts[attempt.delivery_id].append(
                {
                    "attempted_at": attempt.attempted_at,
                    "status_code": attempt.status_code,
                    "latency_ms": attempt.latency_ms,
                    "error": attempt.error,
                }
            )
    items = [
        {
            "id": delivery.id,
            "webhook_id": delivery.webhook_id,
            "event_type": event_type,
            "alert_id": alert_id,
            "status": delivery.status,
            "attempts": delivery.attempts,
            "created_at": delivery.created_at,
            "last_attempt_at": delivery.last_attempt_at,
            "next_attempt_at": delivery.next_attempt_at if delivery.status == "pending" else None,
            "delivered_at": delivery.delivered_at,
            "last_status_code": delivery.last_status_code,
            "last_latency_ms": delivery.last_latency_ms,
            "last_error": delivery.last_error,
            "silence_id": delivery.silence_id,
            "silenced_at": delivery.silenced_at,
            "log": attempts[delivery.id],
        }
        for delivery, event_type, alert_id in rows
    ]
    return Page(total=page.total, items=items)
