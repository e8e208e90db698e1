"""Maintenance jobs: a shim adjustment planned for an axis, from plan to work done."""

from datetime import datetime

from sqlalchemy import JSON, ForeignKey, Index, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from shimcast.database import Base, utcnow

JOB_STATUSES = ("open", "done", "cancelled")


class MaintenanceJob(Base):
    """One planned adjustment. ``recommendation`` is the shim recommendation when it was made:
    the technician works from what the planner saw, even after newer readings moved it."""

    __tablename__ = "maintenance_jobs"
    __table_args__ = (Index("ix_maintenance_jobs_status_planned", "status", "planned_for"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    axis_id: Mapped[int] = mapped_column(ForeignKey("axes.id", ondelete="CASCADE"), index=True)
    status: Mapped[str] = mapped_column(String(16), default="open")
    planned_for: Mapped[datetime]
    assignee: Mapped[str | None] = mapped_column(String(200), nullable=True)
    note: Mapped[str | None] = mapped_column(Text, nullable=True)
    recommendation: Mapped[dict] = mapped_column(JSON)
    alert_id: Mapped[int | None] = mapped_column(
        ForeignKey("alerts.id", ondelete="SET NULL"), nullable=True
    )
    adjustment_id: Mapped[int | None] = mapped_column(
        ForeignKey("shim_adjustments.id", ondelete="SET NULL"), nullable=True
    )
    created_by: Mapped[str | None] = mapped_column(String(200), nullable=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)
    completed_at: Mapped[datetime | None] = mapped_column(nullable=True)
    cancelled_at: Mapped[datetime | None] = mapped_column(nullable=True)
    sequence: Mapped[int] = mapped_column(
        Integer, default=0, doc="iCalendar SEQUENCE: bumped on every change a planner sees"
    )
