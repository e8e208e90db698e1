"""Idempotency records: one per (owner, key), holding the first answer to replay it."""

from datetime import datetime

from sqlalchemy import JSON, Integer, LargeBinary, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from shimcast.database import Base, utcnow


class IdempotencyRecord(Base):
    """``status`` is None while the first request runs; then its status, headers and body.

    ``owner`` scopes keys per API key (``key:<id>``; ``public`` for keyless routes), so two
    clients choosing the same key never see each other's answers. ``claim_token`` names the
    request that holds the key; its write transactions set ``committed_at`` (only while they
    still hold it), so a key whose answer was never recorded tells "stored, answer lost" from
    "never stored" (``shimcast.idempotency.service``).
    """

    __tablename__ = "idempotency_keys"
    __table_args__ = (UniqueConstraint("owner", "key", name="uq_idempotency_keys_owner_key"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    owner: Mapped[str] = mapped_column(String(40))
    key: Mapped[str] = mapped_column(String(255))
    fingerprint: Mapped[str] = mapped_column(String(64), doc="SHA-256 of method, path and body")
    status: Mapped[int | None] = mapped_column(Integer, nullable=True)
    headers: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    body: Mapped[bytes | None] = mapped_column(LargeBinary, nullable=True)
    path: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow, index=True)
    completed_at: Mapped[datetime | None] = mapped_column(nullable=True)
    claim_token: Mapped[str | None] = mapped_column(String(32), nullable=True)
    committed_at: Mapped[datetime | None] = mapped_column(nullable=True)
