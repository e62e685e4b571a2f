"""Retention: results and trajectories of jobs finished long ago are deleted;
the jobs' rows stay (state, times, plan, error), marked ``pruned_at``."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from sqlalchemy import delete, select, update
from sqlalchemy.orm import Session

from .models import ResultRow, SimulationRow

SETTLED = ("succeeded", "failed", "cancelled")


def prune(session: Session, older_than: timedelta, now: datetime | None = None, batch: int = 500) -> int:
    """Delete the results of jobs (chunks included) settled before
    ``now - older_than`` and mark them pruned, ``batch`` jobs per transaction
    so no write lock is held for long. Returns how many jobs were pruned."""
    cutoff = (now or datetime.now(UTC)) - older_than
    pruned_at = now or datetime.now(UTC)
    total = 0
    while True:
        ids = list(
            session.execute(
                select(SimulationRow.id)
                .where(
                    SimulationRow.status.in_(SETTLED),
                    SimulationRow.finished_at < cutoff,
                    SimulationRow.pruned_at.is_(None),
                )
                .order_by(SimulationRow.id)
                .limit(batch)
            ).scalars()
        )
        if not ids:
            session.rollback()
            return total
        session.execute(delete(ResultRow).where(ResultRow.simulation_id.in_(ids)))
        session.execute(update(SimulationRow).where(SimulationRow.id.in_(ids)).values(pruned_at=pruned_at))
        session.commit()
        total += len(ids)
