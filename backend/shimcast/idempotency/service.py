"""Claim, complete, release and expire idempotency records (sync; the middleware runs these on
the thread pool). The database decides who owns a key: ``INSERT … ON CONFLICT DO NOTHING`` on
(owner, key), committed before the request runs, so concurrent retries cannot both run."""

import hashlib
from dataclasses import dataclass
from datetime import timedelta

from sqlalchemy import delete, select, update
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session

from shimcast.database import utcnow
from shimcast.idempotency.models import IdempotencyRecord


def fingerprint(method: str, path: str, query: bytes, body: bytes) -> str:
    digest = hashlib.sha256()
    for part in (method.encode(), path.encode(), query, body):
        digest.update(len(part).to_bytes(8, "big"))
        digest.update(part)
    return digest.hexdigest()


@dataclass(frozen=True)
class Claim:
    """``record_id`` set: this request owns the key and runs. Else ``stored`` is the record."""

    record_id: int | None
    stored: IdempotencyRecord | None = None


def _insert(session: Session):
    dialect = postgresql if session.get_bind().dialect.name == "postgresql" else sqlite
    return dialect.insert(IdempotencyRecord)


def claim(session: Session, owner: str, key: str, print_: str, path: str) -> Claim:
    statement = (
        _insert(session)
        .values(owner=owner, key=key, fingerprint=print_, path=path, created_at=utcnow())
        .on_conflict_do_nothing(index_elements=["owner", "key"])
        .returning(IdempotencyRecord.id)
    )
    record_id = session.scalar(statement)
    session.commit()
    if record_id is not None:
        return Claim(record_id)
    stored = session.scalar(
        select(IdempotencyRecord).where(
            IdempotencyRecord.owner == owner, IdempotencyRecord.key == key
        )
    )
    if stored is None:  # expired and pruned between the two statements: claim again
        return claim(session, owner, key, print_, path)
    return Claim(None, stored)


def complete(session: Session, record_id: int, status: int, headers: dict, body: bytes) -> None:
    session.execute(
        update(IdempotencyRecord)
        .where(IdempotencyRecord.id == record_id)
        .values(status=status, headers=headers, body=body, completed_at=utcnow())
    )
    session.commit()


def release(session: Session, record_id: int) -> None:
    """Forget a key whose request stored nothing (4xx/5xx): a retry may run it again."""
    session.execute(delete(IdempotencyRecord).where(IdempotencyRecord.id == record_id))
    session.commit()


def expire(session: Session, retention_s: float) -> int:
    cutoff = utcnow() - timedelta(seconds=retention_s)
    result = session.execute(delete(IdempotencyRecord).where(IdempotencyRecord.created_at < cutoff))
    session.commit()
    return result.rowcount or 0
