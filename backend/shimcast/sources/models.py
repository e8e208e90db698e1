"""Machine data sources (MTConnect agents, OPC UA servers) and the gaps their streams had."""

from datetime import datetime

from sqlalchemy import JSON, BigInteger, Boolean, Float, ForeignKey, Index, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from shimcast.database import Base, utcnow


class Source(Base):
    """A connection to a machine and what it maps to a head's axes, with its live status.

    ``axes`` is the mapping as posted: ``{"A": {"angle": id, "angle_motor"?: id, "load"?: id,
    "current"?: id, "rated_current_a"?: A}, ...}``. ``watermarks`` keeps per data item the
    newest stored observation time (epoch s): a snapshot after an agent restart that repeats
    an observation already stored is skipped by it. ``last_sequence`` is stored in the same
    transaction as the samples it covers, so a restart resumes exactly after them.
    """

    __tablename__ = "sources"

    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(String(16))
    url: Mapped[str] = mapped_column(String(2000))
    head_id: Mapped[int] = mapped_column(ForeignKey("heads.id", ondelete="CASCADE"), index=True)
    device: Mapped[str | None] = mapped_column(String(200), nullable=True)
    axes: Mapped[dict] = mapped_column(JSON)
    interval_s: Mapped[float] = mapped_column(Float, default=1.0)
    enabled: Mapped[bool] = mapped_column(Boolean, default=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, doc="last change by an admin")

    state: Mapped[str] = mapped_column(String(16), default="idle")
    last_sequence: Mapped[int | None] = mapped_column(BigInteger, nullable=True)
    instance_id: Mapped[str | None] = mapped_column(String(64), nullable=True)
    samples: Mapped[int] = mapped_column(BigInteger, default=0)
    gaps: Mapped[int] = mapped_column(Integer, default=0)
    restarts: Mapped[int] = mapped_column(Integer, default=0)
    last_error: Mapped[str | None] = mapped_column(Text, nullable=True)
    last_seen_at: Mapped[datetime | None] = mapped_column(nullable=True)
    watermarks: Mapped[dict] = mapped_column(JSON, default=dict)


class SourceGap(Base):
    """Observations a source could not deliver: the poller fell behind the agent's buffer
    (``out_of_range``, sequences ``from_sequence``..``to_sequence`` lost) or the agent restarted
    (``restart``: whatever it held after ``from_sequence`` is gone with its old instance)."""

    __tablename__ = "source_gaps"
    __table_args__ = (Index("ix_source_gaps_source_time", "source_id", "detected_at"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    source_id: Mapped[int] = mapped_column(ForeignKey("sources.id", ondelete="CASCADE"))
    detected_at: Mapped[datetime] = mapped_column(default=utcnow)
    kind: Mapped[str] = mapped_column(String(16))
    from_sequence: Mapped[int | None] = mapped_column(BigInteger, nullable=True)
    to_sequence: Mapped[int | None] = mapped_column(BigInteger, nullable=True)
    lost: Mapped[int | None] = mapped_column(BigInteger, nullable=True)
    message: Mapped[str] = mapped_column(Text, default="")
