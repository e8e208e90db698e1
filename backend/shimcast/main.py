"""The FastAPI application: routers of every domain, error shapes, the dashboard."""

from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from sqlalchemy import text
from sqlalchemy.exc import DBAPIError

from shimcast import __version__, csv_lists, errors
from shimcast.alerts import outbox
from shimcast.alerts.fanout import Listener
from shimcast.alerts.hub import AlertHub
from shimcast.alerts.router import router as alerts_router
from shimcast.audit import service as audit
from shimcast.audit.router import router as audit_router
from shimcast.auth import oidc
from shimcast.auth.dependencies import bearer
from shimcast.auth.router import admin_router as auth_admin_router
from shimcast.auth.router import router as auth_router
from shimcast.auth.throttle import FailedAuthLimiter
from shimcast.calc.router import router as calc_router
from shimcast.compensation.router import router as compensation_router
from shimcast.compensation.router import spares_router
from shimcast.config import Settings, get_settings
from shimcast.connectors.runner import ConnectorRuntime
from shimcast.database import get_session, make_engine, make_sessionmaker
from shimcast.estimates.router import router as estimates_router
from shimcast.fleet.router import router as fleet_router
from shimcast.fleet.router import summary_router as fleet_summary_router
from shimcast.guard import RequestGuard
from shimcast.idempotency import service as idempotency
from shimcast.idempotency.middleware import IdempotencyMiddleware
from shimcast.jobs.router import router as jobs_router
from shimcast.measurements.router import fleet_router as fleet_backlash_router
from shimcast.measurements.router import router as measurements_router
from shimcast.observability.metrics import (
    install_commit_counts,
    instrument_pool,
    mark_process_dead,
)
from shimcast.observability.requests import RequestContextMiddleware
from shimcast.observability.router import router as metrics_router
from shimcast.periodic import Periodic
from shimcast.reports.router import router as reports_router
from shimcast.sources.router import router as sources_router
from shimcast.transactions import TransactionRetry
from shimcast.usage.router import calendar_router, head_calendar_router
from shimcast.usage.router import fleet_router as fleet_usage_router
from shimcast.usage.router import router as usage_router
from shimcast.web import router as web_router


class ShimcastApp(FastAPI):
    """The app: FastAPI, its OpenAPI documenting every list's CSV (``csv_lists.document``)."""

    def openapi(self) -> dict[str, Any]:
        if not self.openapi_schema:
            self.openapi_schema = csv_lists.document(self, super().openapi())
        return self.openapi_schema


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()
    engine = make_engine(settings.database_url)
    instrument_pool(engine)
    hub = AlertHub(settings)
    listener: Listener | None = None

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        periodic = Periodic(app.state.sessionmaker, settings, hub, listener)
        periodic.start()
        connectors = ConnectorRuntime(
            app.state.sessionmaker, settings, leadership=periodic.leadership
        )
        if settings.sources_enabled:
            connectors.start()  # the sources are polled by the leading replica only
        try:
            yield
        finally:
            await connectors.stop()
            await periodic.stop()
            engine.dispose()
            mark_process_dead()

    app = ShimcastApp(
        title="Shimcast",
        version=__version__,
        description="Backlash forecasts and shim recommendations for split-worm A/C axis drives.",
        lifespan=lifespan,
        docs_url=None,  # /docs and /redoc come from shimcast.web with locally served assets
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.engine = engine
    app.state.sessionmaker = make_sessionmaker(engine, settings)  # its sessions: settings_of
    app.state.auth_limiter = FailedAuthLimiter(
        settings.auth_failure_limit, settings.auth_failure_window_s
    )
    # Single sign-on, where an issuer and a client are configured (its metadata read lazily).
    sso = settings.oidc_issuer and settings.oidc_client_id
    app.state.oidc = oidc.Provider(settings) if sso else None
    # Wrong passwords per account (per address they count in auth_limiter with wrong keys).
    app.state.login_limiter = FailedAuthLimiter(
        settings.login_failure_limit, settings.auth_failure_window_s
    )
    # The session listeners live on the app's own sessionmaker, never on the Session class, so
    # two apps in one process (tests) or a CLI's sessions don't fire each other's.
    audit.install(app.state.sessionmaker)  # a write request's commit writes its audit entry
    install_commit_counts(app.state.sessionmaker)  # ingest counters move only on commit
    idempotency.install(app.state.sessionmaker)  # a write commits only while it holds its key
    # The app's sessions carry the hub: committed alert events reach SSE and wake the workers.
    outbox.install(app.state.sessionmaker, hub)
    app.state.alerts_hub = hub
    if not hub.local_fanout:  # PostgreSQL: events of every replica arrive through NOTIFY
        listener = Listener(settings.database_url, app.state.sessionmaker, hub)
    app.state.alerts_listener = listener
    errors.install(app)
    csv_lists.install(app)
    routers = (
        fleet_router,
        fleet_summary_router,
        measurements_router,
        fleet_backlash_router,
        estimates_router,
        compensation_router,
        usage_router,
        fleet_usage_router,
        calendar_router,
        head_calendar_router,
        spares_router,
        alerts_router,
        jobs_router,
        reports_router,
        calc_router,
        sources_router,
        metrics_router,
        audit_router,
        auth_router,
        auth_admin_router,
        web_router,
    )
    api_routes = [route for r in routers for route in r.routes]
    errors.declare_error_responses(
        api_routes,
        uses_database=lambda calls: get_session in calls,
        # require_scope, or a route checking the key itself from the bearer header (feeds)
        needs_scope=lambda calls: any(hasattr(c, "required_scope") or c is bearer for c in calls),
    )
    for router in routers:
        app.include_router(router)
    # Innermost: a transaction that lost a race (deadlock) runs again before anything is answered.
    app.add_middleware(TransactionRetry)
    app.add_middleware(IdempotencyMiddleware)  # inside the guard: bodies capped, keys checked
    # Answers what the headers decide before a body is read.
    app.add_middleware(RequestGuard, routes=api_routes)
    # Outermost (added last): every answer, the guard's too, carries its X-Request-ID.
    app.add_middleware(RequestContextMiddleware)

    @app.get("/api/v1/health", tags=["meta"])
    def health() -> dict[str, str]:
        """Liveness: the process answers. Touches no database (see ``/api/v1/ready``)."""
        return {"status": "ok", "version": __version__}

    def _database_answers() -> None:
        with engine.connect() as connection:
            connection.execute(text("SELECT 1"))

    @app.get(
        "/api/v1/ready",
        tags=["meta"],
        response_model=dict[str, str],
        responses={503: {"model": errors.ErrorOut, "description": "The database is unreachable."}},
    )
    async def ready(request: Request) -> dict[str, str] | JSONResponse:
        """Readiness: 200 when the database answers, else 503 with ``Retry-After``."""
        try:
            await run_in_threadpool(_database_answers)
        except DBAPIError:
            return JSONResponse(
                {"detail": "database unreachable"}, status_code=503, headers={"Retry-After": "5"}
            )
        return {"status": "ready", "version": __version__}

    return app
