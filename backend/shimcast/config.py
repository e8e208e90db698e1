"""Service settings, read from the environment (prefix ``SHIMCAST_``), and ``SettingsDep``."""

from functools import lru_cache
from typing import TYPE_CHECKING, Annotated, Any, Literal

from argon2.profiles import RFC_9106_LOW_MEMORY
from fastapi import Depends, Request
from pydantic import Field, IPvAnyNetwork, SecretStr, ValidationInfo, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

if TYPE_CHECKING:
    from sqlalchemy.orm import Session

LogLevel = Literal["debug", "info", "warning", "error", "critical"]
"""A logger's level as ``SHIMCAST_LOG_LEVELS`` names it."""

THIRD_PARTY_LOG_LEVELS: dict[str, LogLevel] = {
    "asyncua": "warning",
    "httpx": "warning",
    "httpcore": "warning",
}
"""Default levels of chatty libraries' loggers (``SHIMCAST_LOG_LEVELS`` replaces the mapping)."""


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SHIMCAST_", env_file=".env", extra="ignore")

    database_url: str = "sqlite:///./shimcast.db"
    public_read: bool = Field(
        default=False,
        description="Serve read-scope endpoints without a key (the demo sets it to true).",
    )
    max_current_samples_per_request: int = Field(
        default=100_000, ge=1, le=1_000_000, description="Larger current batches get 413."
    )
    idempotency_retention_s: float = Field(
        default=86_400.0,
        ge=86_400.0,
        description="Idempotency-Key answers are kept at least this long (24 h or more).",
    )
    idempotency_lease_s: float = Field(
        default=300.0,
        ge=30.0,
        description="A retry takes over an Idempotency-Key whose first request claimed it this "
        "long ago and neither answered nor committed a write (the server stopped before it did).",
    )
    auth_failure_limit: int = Field(
        default=20,
        ge=1,
        description="Wrong keys one client address may send within auth_failure_window_s; "
        "after that its requests carrying a key get 429 with Retry-After.",
    )
    auth_failure_window_s: float = Field(
        default=60.0, gt=0, description="The window of auth_failure_limit, in seconds."
    )
    session_idle_timeout_s: float = Field(
        default=2 * 3600.0,
        ge=60.0,
        description="A browser session without a request this long ends (sign in again).",
    )
    session_absolute_timeout_s: float = Field(
        default=12 * 3600.0,
        ge=300.0,
        description="A browser session ends this long after sign-in, however busy.",
    )
    login_failure_limit: int = Field(
        default=5,
        ge=1,
        description="Wrong passwords one account may be given within auth_failure_window_s; "
        "after that its sign-ins get 429 with Retry-After (wrong passwords from one address "
        "count towards auth_failure_limit too).",
    )
    password_hash_time_cost: int = Field(
        default=RFC_9106_LOW_MEMORY.time_cost,
        ge=1,
        description="argon2id passes over the memory per password hash (argon2-cffi's default, "
        "RFC 9106's low-memory profile); more is slower for a guesser and for every sign-in.",
    )
    password_hash_parallelism: int = Field(
        default=RFC_9106_LOW_MEMORY.parallelism,
        ge=1,
        le=255,
        description="argon2id lanes per password hash (the default 4).",
    )
    password_hash_memory_kib: int = Field(
        default=RFC_9106_LOW_MEMORY.memory_cost,
        ge=8,
        description="argon2id memory per password hash in KiB (the default 64 MiB); at least "
        "8 per lane. A stored hash made with other parameters is made anew at its next sign-in.",
    )
    oidc_issuer: str = Field(
        default="",
        description="The identity provider's issuer URL (its /.well-known/openid-configuration "
        "is read); empty: no single sign-on.",
    )
    oidc_client_id: str = Field(default="", description="The client id registered there.")
    oidc_client_secret: str = Field(default="", description="The client's secret.")
    oidc_scopes: str = Field(
        default="openid profile email", description="Scopes asked for at sign-in."
    )
    oidc_role_claim: str = Field(
        default="groups",
        description="The ID token claim holding the groups (or roles) the role comes from.",
    )
    oidc_role_map: dict[str, str] = Field(
        default_factory=lambda: {
            "shimcast-admins": "admin",
            "shimcast-engineers": "engineer",
            "shimcast-technicians": "technician",
            "shimcast-viewers": "viewer",
        },
        description="Group (claim value) → role; the highest role any group maps to wins.",
    )
    oidc_missing_role: str = Field(
        default="viewer",
        pattern="^(viewer|refuse)$",
        description="A person none of whose groups maps to a role: 'viewer', or 'refuse' the "
        "sign-in. Never admin.",
    )
    oidc_site_claim: str = Field(
        default="",
        description="The ID token claim holding the groups the sites come from; empty: the "
        "role's claim (oidc_role_claim).",
    )
    oidc_site_map: dict[str, list[str]] = Field(
        default_factory=dict,
        description="Group (claim value) → site, or a list of sites, or '*' for every site; the "
        "person gets the sites of all their mapped groups at every sign-in. Empty: sites are "
        "given by an admin.",
    )
    oidc_unmapped_sites: str | None = Field(
        default=None,
        pattern="^(all|refuse)$",
        description="A person none of whose groups maps to a site (and no sites an admin gave "
        "them): 'all' sites, or 'refuse' the sign-in (403). Unset: 'refuse' when "
        "oidc_site_map is set, else 'all'.",
    )
    oidc_login_claim: str = Field(
        default="preferred_username",
        description="The claim used as the person's login (falls back to email, then sub).",
    )
    http_header_timeout_s: float = Field(
        default=10.0,
        gt=0,
        description="`shimcast serve`: a connection that has not sent a request's headers this "
        "long after it opened (or after the previous answer) is closed.",
    )
    http_body_timeout_s: float = Field(
        default=60.0,
        gt=0,
        description="A request body not received in full this long after its headers is "
        "answered 408 (nothing stored).",
    )
    http_max_connections: int = Field(
        default=500,
        ge=1,
        description="`shimcast serve`: connections and requests at once; beyond, 503.",
    )
    frontend_dir: str | None = None
    current_retention_days: float | None = Field(
        default=None,
        gt=0,
        description="Forget motor-current samples older than this (None: keep all). Their daily "
        "features stay. PostgreSQL drops whole months; SQLite deletes rows.",
    )
    current_partitions_ahead_months: int = Field(
        default=2, ge=1, le=24, description="PostgreSQL: monthly partitions created this far ahead."
    )
    samples_upkeep_interval_s: float = Field(
        default=3600.0,
        ge=0,
        description="Create motor-current partitions ahead and apply the retention this often "
        "(also once when a replica becomes leader; 0: never).",
    )
    leader_poll_s: float = Field(
        default=2.0,
        gt=0,
        description="PostgreSQL: how often a replica tries to become the periodic-jobs leader.",
    )
    log_format: Literal["json", "text"] = Field(
        default="json", description="`shimcast serve` logs one JSON object a line, or text."
    )
    log_level: Literal["debug", "info", "warning", "error"] = "info"
    log_levels: dict[str, LogLevel] = Field(
        default_factory=lambda: dict(THIRD_PARTY_LOG_LEVELS),
        description="Levels of other libraries' loggers, JSON, e.g. "
        '{"asyncua": "warning", "httpx": "warning"}: asyncua logs every OPC UA publish at INFO, '
        "about 1.6 MB a minute at 20 Hz.",
    )
    language: Literal["en", "de"] = Field(
        default="en",
        description="Language of what is sent without a request: e-mails, Slack and Teams "
        "messages (a request's own language comes from lang= or Accept-Language).",
    )
    implausible_limit_factor: float = Field(
        default=5.0,
        gt=1.0,
        description="A backlash reading above this multiple of its axis's limit is refused "
        '(422, a unit slip?) unless its batch says "confirm_implausible": true.',
    )
    public_base_url: str = Field(
        default="http://127.0.0.1:8000",
        description="Where people reach the dashboard: links in webhooks, e-mail and calendars.",
    )
    job_duration_min: int = Field(
        default=120, ge=5, le=24 * 60, description="Length of a job in the iCalendar feed."
    )
    tune_interval_s: float = Field(
        default=86_400.0,
        ge=0,
        description="Refit the filter's noise levels to the fleet's history this often (0: never).",
    )

    stale_after_days: float = Field(
        default=30.0,
        gt=0,
        description="An axis whose last reading is older than this is shown as stale.",
    )
    stale_after_days_by_site: dict[str, float] = Field(
        default_factory=dict,
        description='Per-site reading intervals overriding stale_after_days, e.g. {"Torino": 60}.',
    )

    def stale_after_days_for(self, site: str | None) -> float:
        """The site's reading interval: its override, else ``stale_after_days``."""
        return self.stale_after_days_by_site.get(site or "", self.stale_after_days)

    # --- alerts: rule thresholds (docs/alerts.md) ------------------------------------------
    compensation_warn_share: float = Field(
        default=0.6,
        gt=0,
        le=1,
        description="The compensation answer warns above this share of the limit (a worn mesh).",
    )
    worm_set_lead_time_days: float = Field(
        default=84.0,
        ge=0,
        description="Replacement lead time of a worm set (12 weeks): worm_set_end_of_life fires "
        "when the P10 end of the adjustment range is within it plus the plan horizon "
        "(alerts_planned_lead_days); the spares' latest order date is the need minus it.",
    )
    shim_pack_lead_time_days: float = Field(
        default=14.0, ge=0, description="Lead time of a shim pack, for the spares' order date."
    )
    alerts_due_lead_days: float = Field(
        default=14.0, description="adjustment_due fires when the P50 due date is this close."
    )
    alerts_due_lead_days_by_site: dict[str, float] = Field(
        default_factory=dict,
        description='Per-site lead times overriding alerts_due_lead_days, e.g. {"Augsburg": 21}.',
    )
    alerts_planned_lead_days: float = Field(
        default=30.0, description="adjustment_planned fires when the P10 due date is this close."
    )
    alerts_jump_resolve_days: float = Field(
        default=14.0,
        description="abnormal_jump resolves this long after the step (or on an adjustment).",
    )
    alerts_over_preload_share: float = Field(
        default=0.15, description="over_preload fires when friction current rose by more than this."
    )
    alerts_friction_window_days: float = Field(
        default=30.0, description="Days of friction compared before and after an adjustment."
    )
    alerts_stale_cadence_factor: float = Field(
        default=3.0, description="stale_data: allowed silence = factor × median reading interval."
    )
    alerts_stale_min_days: float = Field(
        default=21.0, description="stale_data never fires before this many days without a reading."
    )
    # --- alerts: background tasks and delivery ------------------------------------------------
    alerts_refresh_enabled: bool = True
    alerts_refresh_interval_s: float = Field(
        default=300.0, description="Re-evaluate every axis this often (time-based rules)."
    )
    alerts_worker_enabled: bool = True
    alerts_worker_count: int = Field(
        default=1, ge=1, description="Outbox workers in this process (PostgreSQL; SQLite uses 1)."
    )
    alerts_worker_batch: int = Field(default=100, ge=1, description="Deliveries claimed at once.")
    alerts_worker_poll_s: float = Field(
        default=1.0, description="How often an idle worker looks for due deliveries."
    )
    webhook_timeout_s: float = 10.0
    webhook_allowed_networks: Annotated[list[IPvAnyNetwork], NoDecode] = Field(
        default_factory=list,
        description="CIDRs (comma-separated) of private networks webhook targets may be in.",
    )
    webhook_concurrency: int = Field(default=8, ge=1, description="Parallel requests per worker.")
    webhook_retry_base_s: float = Field(default=5.0, description="Delay before the first retry.")
    webhook_retry_factor: float = Field(default=3.0, description="Each retry waits this × longer.")
    webhook_retry_max_delay_s: float = Field(
        default=7200.0, description="Longest wait between tries."
    )
    webhook_retry_window_s: float = Field(
        default=86_400.0, description="A delivery still failing this long after its event is dead."
    )
    events_ping_s: float = Field(default=15.0, description="SSE keep-alive comment interval.")
    # --- alerts: e-mail over SMTP (targets of kind "email") -------------------------------------
    smtp_host: str | None = Field(
        default=None, description="SMTP server for e-mail targets (None: e-mail targets refused)."
    )
    smtp_port: int = Field(default=587, ge=1, le=65535, description="587 with STARTTLS, or 25.")
    smtp_starttls: bool = Field(
        default=True, description="Upgrade the connection with STARTTLS before logging in."
    )
    smtp_from: str | None = Field(
        default=None, max_length=320, description="From address of alert e-mails."
    )
    smtp_user: str | None = Field(default=None, description="Login (optional).")
    smtp_password: SecretStr | None = Field(default=None, description="Password (optional).")
    smtp_timeout_s: float = Field(default=10.0, gt=0, description="Per SMTP conversation.")
    smtp_tls_ca_file: str | None = Field(
        default=None,
        description="CA bundle that verifies the SMTP server's certificate (None: the system's); "
        "for a plant's own CA.",
    )

    @property
    def smtp_ready(self) -> bool:
        """E-mail targets can be served: a server and a From address are set."""
        return bool(self.smtp_host and self.smtp_from)

    # --- machine connectors (docs/connectors.md) ----------------------------------------------
    sources_enabled: bool = Field(
        default=True, description="Run the sources' connectors inside `shimcast serve`."
    )
    sources_refresh_s: float = Field(
        default=5.0, gt=0, description="How often the runner looks for added or changed sources."
    )
    sources_backoff_max_s: float = Field(
        default=60.0, gt=0, description="Longest wait between tries of an unreachable machine."
    )
    sources_reversal_window_s: float = Field(
        default=3600.0, gt=0, description="Window a connector's reversal backlash reading spans."
    )
    sources_timeout_s: float = Field(default=10.0, gt=0, description="Per request to a machine.")
    source_allowed_networks: Annotated[list[IPvAnyNetwork], NoDecode] = Field(
        default_factory=list,
        description="CIDRs (comma-separated) of the private networks machine sources may be in "
        "(a plant's machine network, e.g. 10.20.0.0/16); loopback and private addresses outside "
        "them are refused, metadata addresses always.",
    )

    @field_validator("password_hash_memory_kib")
    @classmethod
    def _eight_kib_per_lane(cls, value: int, info: ValidationInfo) -> int:
        lanes = info.data.get("password_hash_parallelism", 1)
        if value < 8 * lanes:
            raise ValueError(f"argon2 needs at least 8 KiB per lane: {8 * lanes} for {lanes}")
        return value

    @field_validator("oidc_site_map", mode="before")
    @classmethod
    def _one_site_or_a_list(cls, value: Any) -> Any:
        if isinstance(value, dict):
            return {k: [v] if isinstance(v, str) else v for k, v in value.items()}
        return value

    @property
    def oidc_unmapped_sites_policy(self) -> str:
        """``oidc_unmapped_sites``, or its default: refuse once a site map is set."""
        if self.oidc_unmapped_sites is not None:
            return self.oidc_unmapped_sites
        return "refuse" if self.oidc_site_map else "all"

    @field_validator("webhook_allowed_networks", "source_allowed_networks", mode="before")
    @classmethod
    def _comma_separated(cls, value):
        if isinstance(value, str):
            return [part.strip() for part in value.split(",") if part.strip()]
        return value


@lru_cache
def get_settings() -> Settings:
    return Settings()


def app_settings(request: Request) -> Settings:
    """The settings of the app answering ``request`` (``create_app``'s, not the environment's)."""
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(app_settings)]
"""The app's settings: every router and dependency takes them from here."""

SETTINGS_INFO = "settings"
"""``Session.info`` key of the settings of the app whose sessionmaker made the session
(``database.make_sessionmaker(engine, settings)``, as ``create_app`` calls it)."""


def settings_of(session: "Session") -> Settings:
    """The settings of the app a session belongs to: what the pipeline and the outbox read,
    as routers read ``SettingsDep``. A session made outside any app (a script's) has the
    environment's."""
    settings = session.info.get(SETTINGS_INFO)
    return get_settings() if settings is None else settings
