"""The database: soundings, plans, simulations (the job queue) and results.

Trajectories are stored as one compressed blob per simulation (numpy .npz of
the sampled columns per body, with a schema version), not a row per step.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Literal, get_args

from sqlalchemy import JSON, Boolean, DateTime, Float, ForeignKey, Index, Integer, LargeBinary, String, Text
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

JobState = Literal["queued", "running", "succeeded", "failed", "cancelled"]
JOB_STATES: tuple[str, ...] = get_args(JobState)
# flight: one prediction; ensemble / study: a batch the API shows, run as
# chunk rows (kind "chunk", parent_id set) that workers claim.
JOB_KINDS = ("flight", "ensemble", "study", "chunk")
CLAIMABLE_KINDS = ("flight", "chunk")


def utcnow() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    pass


def owner_column() -> Mapped[str]:
    """Who created a row: a configured API key's owner id (its name or a hash
    prefix, never the key); empty when the service runs without keys."""
    return mapped_column(String(64), default="", server_default="", index=True)


class SoundingRow(Base):
    __tablename__ = "soundings"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    owner: Mapped[str] = owner_column()
    format: Mapped[str] = mapped_column(String(32))
    station: Mapped[str | None] = mapped_column(String(64), nullable=True)
    observed_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    summary: Mapped[dict] = mapped_column(JSON)
    levels: Mapped[bytes] = mapped_column(LargeBinary)  # compressed npz of the SI arrays


class PlanRow(Base):
    __tablename__ = "plans"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    owner: Mapped[str] = owner_column()
    name: Mapped[str] = mapped_column(String(100))
    body: Mapped[dict] = mapped_column(JSON)


class SimulationRow(Base):
    """A prediction request and its job state."""

    __tablename__ = "simulations"
    # An Idempotency-Key is unique per owner: two keys' callers may use the same one.
    __table_args__ = (Index("uq_simulations_owner_idempotency_key", "owner", "idempotency_key", unique=True),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow, index=True)
    status: Mapped[str] = mapped_column(String(16), default="queued", index=True)
    plan: Mapped[dict] = mapped_column(JSON)
    sounding_id: Mapped[int | None] = mapped_column(ForeignKey("soundings.id"), nullable=True)
    thermal: Mapped[bool] = mapped_column(Boolean, default=True)
    owner: Mapped[str] = owner_column()
    idempotency_key: Mapped[str | None] = mapped_column(String(200), nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    worker_id: Mapped[str | None] = mapped_column(String(100), nullable=True)
    lease_until: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True, index=True)
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)  # for the user: no traceback, no server path
    error_code: Mapped[str | None] = mapped_column(String(32), nullable=True)  # app.errors.ERROR_CODES
    kind: Mapped[str] = mapped_column(String(16), default="flight", server_default="flight", index=True)
    parent_id: Mapped[int | None] = mapped_column(ForeignKey("simulations.id"), nullable=True, index=True)
    spec: Mapped[dict | None] = mapped_column(JSON, nullable=True)  # ensemble/study request; a chunk's item range
    pruned_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)  # result removed


class ResultRow(Base):
    __tablename__ = "results"

    simulation_id: Mapped[int] = mapped_column(ForeignKey("simulations.id"), primary_key=True)
    metrics: Mapped[dict] = mapped_column(JSON)
    warnings: Mapped[list] = mapped_column(JSON)
    events: Mapped[list] = mapped_column(JSON)
    verdict: Mapped[dict] = mapped_column(JSON)
    trajectory: Mapped[bytes] = mapped_column(LargeBinary)
    schema_version: Mapped[int] = mapped_column(Integer, default=1)
    summary: Mapped[dict | None] = mapped_column(JSON, nullable=True)  # ensemble statistics, study table, chunk items


class WorkerRow(Base):
    """Workers seen recently (for /health)."""

    __tablename__ = "workers"

    id: Mapped[str] = mapped_column(String(100), primary_key=True)
    seen_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
