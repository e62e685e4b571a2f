"""Webhook notices of finished schedule runs, signed, and retried by the workers.

When a run of a schedule with a ``webhook_url`` finishes, a delivery row is
made with the notice's exact body (every attempt sends, and signs, the same
bytes). The worker that finishes the run makes it at once; a sweep makes the
ones a crash, a reclaim or a cancel left (:func:`sweep`). Workers claim due
deliveries (:func:`app.store.schedules.claim_delivery`) and POST them:

- ``X-Stratoplan-Signature: sha256=<hex>``: HMAC-SHA256 of the body with
  ``STRATOPLAN_WEBHOOK_SECRET`` (absent when no secret is set; the delivery
  says ``signed: false``);
- ``X-Stratoplan-Timestamp: <unix s>`` and ``X-Stratoplan-Signature-Timestamped:
  sha256=<hex>``, the HMAC of ``<timestamp>.`` and the body: a receiver that
  refuses an old timestamp refuses a replayed notice (with a secret only);
- ``X-Stratoplan-Delivery: <id>``: the same on every attempt of one notice.

Any 2xx answer delivers it; otherwise it is tried again after 10 s, 30 s,
90 s, ... (each three times the last) until ``webhook_max_attempts``.
An attempt has ``webhook_timeout_s`` for the whole exchange; redirects send
the same POST again, to http and https URLs only (:mod:`app.service.outbound`).
"""

from __future__ import annotations

import hashlib
import hmac
import json
import time
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import exists, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.export.tables import json_safe
from app.logs import get_logger
from app.service import outbound
from app.store import ids
from app.store import schedules as store
from app.store.db import write_lock
from app.store.models import DeliveryRow, ResultRow, ScheduleRow, SimulationRow

log = get_logger(__name__)

SIGNATURE_HEADER = "X-Stratoplan-Signature"
TIMESTAMP_HEADER = "X-Stratoplan-Timestamp"
TIMESTAMPED_SIGNATURE_HEADER = "X-Stratoplan-Signature-Timestamped"
DELIVERY_HEADER = "X-Stratoplan-Delivery"
#: A run in one of these states is notified (cancelled only under notify=always).
NOTIFIED = ("succeeded", "failed", "cancelled")
#: What notify=verdict_change compares with: the previous run that finished with or without a verdict.
FINISHED = ("succeeded", "failed")
#: The metrics a notice carries (the run has them all).
MAIN_METRICS = (
    "launch_time_utc",
    "burst_altitude_m",
    "burst_time_utc",
    "float_altitude_m",
    "max_altitude_m",
    "payload_landing_latitude_deg",
    "payload_landing_longitude_deg",
    "payload_landing_time_utc",
    "payload_landing_distance_m",
)
#: The first retry's wait [s], and the factor of each next one.
RETRY_FIRST_S, RETRY_FACTOR = 10.0, 3.0
#: How long a claimed attempt may take beyond its timeout before another worker tries again [s].
CLAIM_MARGIN_S = 30.0
#: How far back the sweep looks for finished runs without a delivery.
SWEEP_WINDOW = timedelta(days=1)


def _now() -> datetime:
    return datetime.now(UTC)


def _iso(t: datetime | None) -> str | None:
    t = store.aware(t)
    return None if t is None else t.astimezone(UTC).isoformat().replace("+00:00", "Z")


def signature(secret: str, body: bytes) -> str:
    """The ``X-Stratoplan-Signature`` value of ``body``: ``sha256=`` and the hex HMAC."""
    return "sha256=" + hmac.new(secret.encode(), body, hashlib.sha256).hexdigest()


def timestamped_signature(secret: str, timestamp: int, body: bytes) -> str:
    """The ``X-Stratoplan-Signature-Timestamped`` value: the HMAC of
    ``<timestamp>.`` followed by the body (the timestamp in unix seconds)."""
    return signature(secret, f"{timestamp}.".encode() + body)


def retry_delay_s(attempt: int) -> float:
    """The wait after failed attempt number ``attempt`` (1-based) [s]: 10, 30, 90, ..."""
    return RETRY_FIRST_S * RETRY_FACTOR ** (attempt - 1)


def verdict_of(result: ResultRow | None) -> str | None:
    """GO, NO-GO, or None (no result: failed, cancelled or pruned)."""
    return None if result is None else (result.verdict or {}).get("verdict")


def notice(run: SimulationRow, result: ResultRow | None) -> dict[str, Any]:
    """The JSON a webhook receives for a finished run (without a result, a
    failed run's metrics still say when it was to launch)."""
    metrics = {} if result is None else result.metrics or {}
    if metrics.get("launch_time_utc") is None:
        metrics = {**metrics, "launch_time_utc": (run.plan or {}).get("launch_time_utc")}
    return json_safe(
        {
            "event": "schedule.run.finished",
            "simulation_id": run.id,
            "schedule_id": run.schedule_id,
            "slot_at": _iso(run.slot_at),
            "status": run.status,
            "verdict": verdict_of(result),
            "failed_criteria": [] if result is None else (result.verdict or {}).get("failed", []),
            "error": run.error,
            "error_code": run.error_code,
            "metrics": {k: metrics.get(k) for k in MAIN_METRICS},
            "links": {
                "simulation": f"/v1/simulations/{run.id}",
                "schedule": f"/v1/schedules/{run.schedule_id}",
                "runs": f"/v1/schedules/{run.schedule_id}/runs",
            },
        }
    )


def _previous_verdict(session: Session, run: SimulationRow) -> tuple[bool, str | None]:
    """(whether an earlier finished run exists, its verdict)."""
    prev = session.execute(
        select(SimulationRow.id)
        .where(
            SimulationRow.schedule_id == run.schedule_id,
            SimulationRow.status.in_(FINISHED),
            SimulationRow.slot_at < run.slot_at,
        )
        .order_by(SimulationRow.slot_at.desc())
        .limit(1)
    ).scalar_one_or_none()
    if prev is None:
        return False, None
    return True, verdict_of(session.get(ResultRow, prev))


def record_finished(session: Session, run_id: int, now: datetime | None = None) -> DeliveryRow | None:
    """Make the delivery of a finished run's notice, if its schedule has a
    webhook (skipped under notify=verdict_change when the verdict is the
    previous finished run's). None when there is nothing to notify, or it
    was made already. Commits."""
    now = now or _now()
    run = session.get(SimulationRow, run_id, populate_existing=True)
    schedule = None if run is None or run.schedule_id is None else session.get(ScheduleRow, run.schedule_id)
    if run is None or schedule is None or not schedule.webhook_url or run.status not in NOTIFIED:
        session.rollback()
        return None
    result = session.get(ResultRow, run_id)
    state = "pending"
    if schedule.notify == "verdict_change":
        had, before = _previous_verdict(session, run)
        if run.status == "cancelled" or (had and before == verdict_of(result)):
            state = "skipped"
    body = json.dumps(notice(run, result), separators=(",", ":"), sort_keys=True, allow_nan=False)
    row = DeliveryRow(
        owner=run.owner,
        schedule_id=schedule.id,
        simulation_id=run.id,
        url=schedule.webhook_url,
        body=body,
        signed=False,
        state=state,
        attempts=0,
        next_attempt_at=now if state == "pending" else None,
        created_at=now,
        log=[],
    )
    try:
        with write_lock(session):
            ids.assign(session, row, "webhook_deliveries")
            session.add(row)
            session.commit()
    except IntegrityError:  # another worker made it (one delivery per run)
        session.rollback()
        return None
    log.info("run %d of schedule %d: notice %s (delivery %d)", run.id, schedule.id, state, row.id)
    return row


def record_if_scheduled(session: Session, run_id: int) -> None:
    """``record_finished`` for a run that may belong to a schedule; a failure
    is logged (the sweep makes the delivery later), never raised."""
    try:
        row = session.get(SimulationRow, run_id)
        if row is not None and row.schedule_id is not None:
            record_finished(session, run_id)
    except Exception:
        session.rollback()
        log.warning("could not record the webhook notice of run %d; the sweep will", run_id, exc_info=True)


def sweep(session: Session, now: datetime | None = None, limit: int = 100) -> int:
    """Make the deliveries of runs that finished in the last day without
    one (their worker died after finishing them, they were cancelled or
    abandoned). Returns how many were made."""
    now = now or _now()
    has_delivery = exists().where(DeliveryRow.simulation_id == SimulationRow.id)
    ids = list(
        session.execute(
            select(SimulationRow.id)
            .join(ScheduleRow, ScheduleRow.id == SimulationRow.schedule_id)
            .where(
                ScheduleRow.webhook_url.is_not(None),
                SimulationRow.status.in_(NOTIFIED),
                SimulationRow.finished_at >= now - SWEEP_WINDOW,
                ~has_delivery,
            )
            .order_by(SimulationRow.id)
            .limit(limit)
        ).scalars()
    )
    session.rollback()
    return sum(record_finished(session, i, now) is not None for i in ids)


def post(url: str, body: bytes, headers: dict[str, str], timeout_s: float) -> tuple[int | None, str | None]:
    """POST ``body`` within ``timeout_s`` in all: (HTTP status or None, error or None for a 2xx)."""
    answer = outbound.request("POST", url, body, headers, timeout_s)
    return answer.status, answer.error


def deliver_one(
    session: Session, secret: str, timeout_s: float, max_attempts: int, now: datetime | None = None
) -> DeliveryRow | None:
    """Claim one due delivery and make one attempt; the delivery (as it was
    claimed), or None when none is due."""
    delivery = store.claim_delivery(session, timeout_s + CLAIM_MARGIN_S, now, max_attempts)
    if delivery is None:
        return None
    # Read now: the row may be gone (its schedule deleted) by the time the attempt ends.
    delivery_id, run_id, attempt = delivery.id, delivery.simulation_id, delivery.attempts
    body = delivery.body.encode()
    headers = {
        "Content-Type": "application/json",
        "User-Agent": "stratoplan-webhook/1",
        DELIVERY_HEADER: str(delivery_id),
    }
    if secret:
        headers[SIGNATURE_HEADER] = signature(secret, body)
        sent = int((now or _now()).timestamp())
        headers[TIMESTAMP_HEADER] = str(sent)
        headers[TIMESTAMPED_SIGNATURE_HEADER] = timestamped_signature(secret, sent, body)
    t0 = time.monotonic()
    status, error = post(delivery.url, body, headers, timeout_s)
    at = now or _now()
    entry = {
        "attempt": attempt,
        "at": _iso(at),
        "status": status,
        "error": error,
        "duration_s": round(time.monotonic() - t0, 3),
        "signed": bool(secret),
    }
    ok = error is None
    retry_at = None if ok or attempt >= max_attempts else at + timedelta(seconds=retry_delay_s(attempt))
    recorded = store.finish_attempt(session, delivery_id, attempt, entry, ok, retry_at, bool(secret), at)
    if not recorded:
        log.warning(
            "delivery %d (run %d): attempt %d ended (%s) after its claim had lapsed or the notice was removed; "
            "not recorded",
            delivery_id,
            run_id,
            attempt,
            f"HTTP {status}" if ok else error,
        )
    elif ok:
        log.info("delivery %d (run %d): delivered, HTTP %s", delivery_id, run_id, status)
    else:
        log.warning(
            "delivery %d (run %d): attempt %d failed (%s); %s",
            delivery_id,
            run_id,
            attempt,
            error,
            f"again at {_iso(retry_at)}" if retry_at else "given up",
        )
    return delivery
