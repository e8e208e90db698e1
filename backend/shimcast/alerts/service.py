"""Alert lifecycle: evaluate the rules of an axis, keep one open alert per (axis, rule), and write
the outbox rows of every change in the caller's transaction.

``on_estimate_changed`` runs on the ingest path inside the estimate's transaction; it reads the
stored summary plus at most three small indexed queries (open alerts, the latest adjustment, the
last 51 reading times), never raw samples. Committed events reach SSE subscribers and wake the
outbox workers through the session's ``AlertHub`` (``after_commit``), never before the commit.
"""

import base64
import os
import statistics
import uuid
from datetime import datetime

from fastapi import HTTPException, status
from sqlalchemy import event, func, select
from sqlalchemy.orm import Session

from shimcast.alerts import rules
from shimcast.alerts.hub import AlertHub
from shimcast.alerts.models import (
    OPEN_STATUSES,
    SEVERITY_RANK,
    Alert,
    AlertEvent,
    WebhookAttempt,
    WebhookDelivery,
    WebhookSubscription,
)
from shimcast.alerts.schemas import AlertOut
from shimcast.config import Settings, get_settings
from shimcast.core.units import SECONDS_PER_DAY
from shimcast.database import utcnow
from shimcast.estimates.models import AxisEstimate
from shimcast.fleet.models import Axis, Head
from shimcast.measurements.models import BacklashMeasurement, ShimAdjustment

HUB_KEY = "alerts_hub"
PENDING_KEY = "alerts_pending"
FULL_KEY = "alerts_full_evaluation"  # set by the refresh timer: evaluate over_preload as well
CADENCE_READINGS = 51  # the last 50 intervals set the axis's expected cadence


def hub_of(session: Session) -> AlertHub | None:
    return session.info.get(HUB_KEY)


def settings_of(session: Session) -> Settings:
    hub = hub_of(session)
    return hub.settings if hub is not None else get_settings()


def thresholds_for(settings: Settings, site: str | None) -> rules.Thresholds:
    lead_days = settings.alerts_due_lead_days_by_site.get(site or "", settings.alerts_due_lead_days)
    return rules.Thresholds(
        due_lead_days=lead_days,
        planned_lead_days=settings.alerts_planned_lead_days,
        jump_resolve_days=settings.alerts_jump_resolve_days,
        over_preload_share=settings.alerts_over_preload_share,
        stale_cadence_factor=settings.alerts_stale_cadence_factor,
        stale_min_days=settings.alerts_stale_min_days,
    )


# --- publication after commit --------------------------------------------------------------


@event.listens_for(Session, "after_commit")
def _publish_committed(session: Session) -> None:
    pending = session.info.pop(PENDING_KEY, None)
    hub = hub_of(session)
    if not pending or hub is None:
        return
    for message, _ in pending:
        hub.publish(message)
    if any(has_deliveries for _, has_deliveries in pending):
        hub.wake_workers()


@event.listens_for(Session, "after_rollback")
def _discard_rolled_back(session: Session) -> None:
    session.info.pop(PENDING_KEY, None)


# --- views ---------------------------------------------------------------------------------


def alert_out(alert: Alert, serial: str, axis_name: str, site: str | None) -> dict:
    """The JSON object of an alert: list items, SSE data and webhook bodies all use it."""
    return AlertOut(
        id=alert.id,
        rule=alert.rule,
        severity=alert.severity,
        status=alert.status,
        serial=serial,
        axis=axis_name,
        site=site,
        summary=alert.summary,
        started_at=alert.started_at,
        updated_at=alert.updated_at,
        acknowledged_at=alert.acknowledged_at,
        acknowledged_by=alert.acknowledged_by,
        ack_note=alert.ack_note,
        resolved_at=alert.resolved_at,
        details=alert.details or {},
    ).model_dump(mode="json")


def _subscribed(subscription: WebhookSubscription, severity: str, site: str | None) -> bool:
    if SEVERITY_RANK[severity] < SEVERITY_RANK[subscription.min_severity]:
        return False
    return subscription.site is None or subscription.site == site


def _emit(session: Session, axis: Axis, alert: Alert, event_type: str, now: datetime) -> None:
    """Write the event and its outbox rows; queue the in-process publication for after commit."""
    head = axis.head
    message = {"type": event_type, "alert": alert_out(alert, head.serial, axis.name, head.site)}
    row = AlertEvent(
        uid=uuid.uuid4().hex, alert_id=alert.id, type=event_type, payload=message, created_at=now
    )
    session.add(row)
    session.flush()
    deliveries = [
        WebhookDelivery(
            event_id=row.id,
            subscription_id=subscription.id,
            webhook_id=f"msg_{row.uid}_{subscription.id}",
            status="pending",
            attempts=0,
            next_attempt_at=now,
            created_at=now,
        )
        for subscription in session.scalars(select(WebhookSubscription))
        if _subscribed(subscription, alert.severity, head.site)
    ]
    session.add_all(deliveries)
    session.info.setdefault(PENDING_KEY, []).append((message, bool(deliveries)))


# --- rule evaluation -----------------------------------------------------------------------


def _lock_axis(session: Session, axis: Axis) -> None:
    """Serialise evaluations of one axis (PostgreSQL row lock; SQLite has one writer anyway)."""
    session.execute(
        select(AxisEstimate.axis_id).where(AxisEstimate.axis_id == axis.id).with_for_update()
    )


def _open_alerts(session: Session, axis_id: int) -> dict[str, Alert]:
    rows = session.scalars(
        select(Alert).where(Alert.axis_id == axis_id, Alert.status.in_(OPEN_STATUSES))
    )
    return {alert.rule: alert for alert in rows}


def _last_adjustment_at(session: Session, axis_id: int) -> datetime | None:
    return session.scalar(
        select(ShimAdjustment.performed_at)
        .where(ShimAdjustment.axis_id == axis_id)
        .order_by(ShimAdjustment.performed_at.desc())
        .limit(1)
    )


def median_interval_days(session: Session, axis_id: int) -> float | None:
    """Median gap between the axis's last 51 readings, in days; None below three readings."""
    times = session.scalars(
        select(BacklashMeasurement.measured_at)
        .where(BacklashMeasurement.axis_id == axis_id)
        .order_by(BacklashMeasurement.measured_at.desc())
        .limit(CADENCE_READINGS)
    ).all()
    if len(times) < 3:
        return None
    gaps = [
        (a - b).total_seconds() / SECONDS_PER_DAY for a, b in zip(times, times[1:], strict=False)
    ]
    return statistics.median(gaps)


def _friction_facts(session: Session, axis: Axis, adjusted_at: datetime | None, window_days):
    from shimcast.core import estimation
    from shimcast.estimates.service import friction_track, to_day

    if adjusted_at is None:
        return None
    track = friction_track(session, axis)
    if track is None:
        return None
    rise = estimation.friction_rise_after(track, to_day(adjusted_at), window_days)
    if rise is None:
        return None
    return rules.FrictionRiseFacts(
        share=rise.share,
        sigma_share=rise.sigma_share,
        before_a=rise.before_a,
        after_a=rise.after_a,
        n_before_days=rise.n_before,
        n_after_days=rise.n_after,
    )


def evaluate_axis(
    session: Session,
    axis: Axis,
    estimate: AxisEstimate | None,
    *,
    with_friction: bool | None = None,
    now: datetime | None = None,
) -> None:
    """Evaluate the rules and apply the lifecycle, in the caller's transaction (no commit).

    ``with_friction`` None: evaluate over_preload only to resolve an open one (it reads the
    daily friction table), or always in a session of the refresh timer; True: always (the
    current-ingest path).
    """
    now = now or utcnow()
    settings = settings_of(session)
    _lock_axis(session, axis)
    head = axis.head
    open_alerts = _open_alerts(session, axis.id)
    facts = rules.AxisFacts(label=f"{head.serial} {axis.name}", limit_deg=axis.backlash_limit_deg)
    if estimate is not None:
        facts.backlash_deg = estimate.backlash_deg
        facts.backlash_sigma_deg = estimate.backlash_sigma_deg
        facts.due_p10, facts.due_p50, facts.due_p90 = (
            estimate.due_p10,
            estimate.due_p50,
            estimate.due_p90,
        )
        facts.last_step_at = estimate.last_step_at
        facts.last_measured_at = estimate.last_measured_at
    if with_friction is None:
        with_friction = bool(session.info.get(FULL_KEY)) or "over_preload" in open_alerts
    if facts.last_step_at is not None or with_friction:
        facts.last_adjustment_at = _last_adjustment_at(session, axis.id)
    if with_friction:
        facts.friction_evaluated = True
        facts.friction_rise = _friction_facts(
            session, axis, facts.last_adjustment_at, settings.alerts_friction_window_days
        )
    if facts.last_measured_at is not None:
        age_days = (now - facts.last_measured_at).total_seconds() / SECONDS_PER_DAY
        if age_days > settings.alerts_stale_min_days:
            facts.median_interval_days = median_interval_days(session, axis.id)
            facts.cadence_known = True
    findings = rules.evaluate(facts, thresholds_for(settings, head.site), now)
    apply_findings(session, axis, open_alerts, findings, now)


def apply_findings(
    session: Session,
    axis: Axis,
    open_alerts: dict[str, Alert],
    findings: dict[str, rules.Finding],
    now: datetime,
) -> None:
    """Fire new conditions, update still-true ones in place, resolve cleared ones."""
    for rule, finding in findings.items():
        alert = open_alerts.get(rule)
        if finding.active and alert is None:
            alert = Alert(
                axis_id=axis.id,
                rule=rule,
                severity=rules.RULE_SEVERITY[rule],
                status="firing",
                summary=finding.summary,
                details=finding.details,
                started_at=now,
                updated_at=now,
            )
            session.add(alert)
            session.flush()
            _emit(session, axis, alert, "alert.firing", now)
        elif finding.active:
            if alert.details != finding.details or alert.summary != finding.summary:
                alert.details = finding.details
                alert.summary = finding.summary
                alert.updated_at = now
        elif alert is not None:
            _resolve(session, axis, alert, finding.reason, now)


def _resolve(session: Session, axis: Axis, alert: Alert, reason: str, now: datetime) -> None:
    alert.status = "resolved"
    alert.resolved_at = now
    alert.updated_at = now
    alert.details = {**(alert.details or {}), "resolution": reason}
    _emit(session, axis, alert, "alert.resolved", now)


def resolve_answered(session: Session, axis: Axis, reason: str) -> list[int]:
    """Resolve the axis's open alerts an adjustment answers (``rules.ANSWERED_BY_ADJUSTMENT``),
    in the caller's transaction. Returns their ids.

    Called before the adjustment is stored: the evaluation that follows it fires a new alert if
    the condition still holds after the work, so nothing the estimate says is hidden.
    """
    _lock_axis(session, axis)
    now = utcnow()
    answered = [
        alert
        for alert in _open_alerts(session, axis.id).values()
        if alert.rule in rules.ANSWERED_BY_ADJUSTMENT
    ]
    for alert in answered:
        _resolve(session, axis, alert, reason, now)
    return sorted(alert.id for alert in answered)


def on_estimate_changed(session: Session, axis, estimate) -> None:
    """Evaluate the alert rules of one axis after its estimate changed (inside its transaction)."""
    evaluate_axis(session, axis, estimate)


def on_current_ingested(session: Session, axis: Axis) -> None:
    """After motor current was folded into daily friction: evaluate over_preload (and the rest)."""
    evaluate_axis(session, axis, session.get(AxisEstimate, axis.id), with_friction=True)


# --- queries and commands of the API ---------------------------------------------------------


def _alert_query():
    return (
        select(Alert, Head.serial, Axis.name, Head.site)
        .join(Axis, Alert.axis_id == Axis.id)
        .join(Head, Axis.head_id == Head.id)
    )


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
) -> tuple[int, list[dict]]:
    query = _alert_query()
    if status_filter:
        query = query.where(Alert.status == status_filter)
    if serial:
        query = query.where(Head.serial == serial)
    if axis:
        query = query.where(Axis.name == axis)
    if severity:
        query = query.where(Alert.severity == severity)
    if rule:
        query = query.where(Alert.rule == rule)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = session.execute(
        query.order_by(Alert.started_at.desc(), Alert.id.desc()).limit(limit).offset(offset)
    ).all()
    return total, [alert_out(*row) for row in rows]


def get_alert(session: Session, alert_id: int) -> dict:
    row = session.execute(_alert_query().where(Alert.id == alert_id)).first()
    if row is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no alert {alert_id}")
    return alert_out(*row)


def acknowledge(session: Session, alert_id: int, who: str | None, note: str | None) -> dict:
    """firing → acknowledged; acknowledging an acknowledged alert changes nothing; resolved: 409."""
    alert = session.scalar(select(Alert).where(Alert.id == alert_id).with_for_update())
    if alert is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no alert {alert_id}")
    if alert.status == "resolved":
        raise HTTPException(status.HTTP_409_CONFLICT, f"alert {alert_id} is already resolved")
    if alert.status == "firing":
        now = utcnow()
        alert.status = "acknowledged"
        alert.acknowledged_at = now
        alert.acknowledged_by = who
        alert.ack_note = note
        alert.updated_at = now
        _emit(session, session.get(Axis, alert.axis_id), alert, "alert.acknowledged", now)
        session.commit()
    return get_alert(session, alert_id)


def new_secret() -> str:
    """A Standard Webhooks signing secret: ``whsec_`` + base64 of 24 random bytes."""
    return "whsec_" + base64.b64encode(os.urandom(24)).decode()


def create_subscription(
    session: Session, url: str, min_severity: str, site: str | None, created_by: str | None
) -> WebhookSubscription:
    subscription = WebhookSubscription(
        url=url,
        secret=new_secret(),
        min_severity=min_severity,
        site=site,
        created_at=utcnow(),
        created_by=created_by,
    )
    session.add(subscription)
    session.commit()
    return subscription


def list_subscriptions(session: Session, limit: int, offset: int):
    total = session.scalar(select(func.count(WebhookSubscription.id))) or 0
    rows = session.scalars(
        select(WebhookSubscription)
        .order_by(WebhookSubscription.id.desc())
        .limit(limit)
        .offset(offset)
    ).all()
    return total, rows


def get_subscription(session: Session, subscription_id: int) -> WebhookSubscription:
    subscription = session.get(WebhookSubscription, subscription_id)
    if subscription is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no webhook {subscription_id}")
    return subscription


def delete_subscription(session: Session, subscription_id: int) -> None:
    """Remove the subscription; its pending deliveries go with it (nothing more is sent)."""
    subscription = get_subscription(session, subscription_id)
    session.delete(subscription)
    session.commit()


def list_deliveries(
    session: Session, subscription_id: int, status_filter: str | None, limit: int, offset: int
) -> tuple[int, list[dict]]:
    get_subscription(session, subscription_id)
    query = (
        select(WebhookDelivery, AlertEvent.type, AlertEvent.alert_id)
        .join(AlertEvent, WebhookDelivery.event_id == AlertEvent.id)
        .where(WebhookDelivery.subscription_id == subscription_id)
    )
    if status_filter:
        query = query.where(WebhookDelivery.status == status_filter)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = session.execute(
        query.order_by(WebhookDelivery.id.desc()).limit(limit).offset(offset)
    ).all()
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
            "log": attempts[delivery.id],
        }
        for delivery, event_type, alert_id in rows
    ]
    return total, items
