"""Session listeners (the audit entry, commit-time counters, alert events) are installed by
``create_app`` on the app's own sessionmaker: two apps in one process, or a session made
outside any app, never fire each other's."""

from prometheus_client import Counter
from sqlalchemy import event, func, select
from sqlalchemy.orm import Session

from shimcast.alerts import outbox
from shimcast.audit import service as audit
from shimcast.audit.models import AuditEntry
from shimcast.database import AUDIT_INFO, make_sessionmaker
from shimcast.main import create_app
from shimcast.observability import metrics

LISTENERS = [
    ("before_commit", audit._audit_committed_write),
    ("after_commit", metrics._count_committed),
    ("after_rollback", metrics._forget_rolled_back),
    ("after_commit", outbox._publish_committed),
]
COMMITS = Counter("shimcast_test_session_listener_commits", "Test counter.")


def entries(maker) -> int:
    with maker() as session:
        return session.scalar(select(func.count()).select_from(AuditEntry))


def audited_commit(maker, action: str) -> None:
    with maker() as session:
        session.info[AUDIT_INFO] = {
            "key_name": "k",
            "scope": "admin",
            "action": action,
            "target": "t",
        }
        metrics.count_on_commit(session, COMMITS, 5)
        session.commit()


def test_listeners_sit_on_each_apps_sessionmaker_only(settings):
    first, second = create_app(settings), create_app(settings)
    try:
        for name, listener in LISTENERS:
            assert not event.contains(Session, name, listener), name
            for app in (first, second):
                assert event.contains(app.state.sessionmaker, name, listener), name
    finally:
        first.state.engine.dispose()
        second.state.engine.dispose()


def test_a_session_outside_the_app_fires_none_of_them(app):
    maker = app.state.sessionmaker
    plain = make_sessionmaker(app.state.engine)
    before = COMMITS._value.get()
    audited_commit(plain, "outside")
    assert entries(maker) == 0
    assert COMMITS._value.get() == before
    audited_commit(maker, "inside")
    assert entries(maker) == 1
    assert COMMITS._value.get() == before + 5
