"""Use cases of the service: store soundings and plans, submit a prediction
(enqueued in the same transaction), run a claimed job, read results."""

from __future__ import annotations

import functools
import io
import json
import traceback

import numpy as np
from sqlalchemy import insert, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.errors import PlanError, StratoplanError
from app.export.tables import json_safe as _clean
from app.export.tables import pack_tables, trajectory_tables
from app.scenarios import bundled_plan_json
from app.schemas.plan import LaunchPlan
from app.service import plans as P
from app.service.verdict import evaluate
from app.soundings import Sounding, read_sounding
from app.store import queue
from app.store.db import write_lock
from app.store.models import PlanRow, ResultRow, SimulationRow, SoundingRow, utcnow

_SOUNDING_ARRAYS = ("height_m", "pressure_Pa", "temperature_K", "dewpoint_K", "wind_speed_m_s", "wind_direction_deg",
                    "wind_u_m_s", "wind_v_m_s")


class NotFound(StratoplanError):
    """No such record."""


def store_sounding(session: Session, data: bytes | str, fmt: str | None = None, source: str = "upload") -> SoundingRow:
    """Parse and store a sounding (raises SoundingError naming the line)."""
    s = read_sounding(data, fmt, source)
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: getattr(s, k) for k in _SOUNDING_ARRAYS})
    row = SoundingRow(format=s.format, station=s.station, observed_at=s.observed_at, summary=s.summary(), levels=buf.getvalue())
    session.add(row)
    session.commit()
    return row


def load_sounding(row: SoundingRow) -> Sounding:
    from datetime import datetime

    with np.load(io.BytesIO(row.levels)) as z:
        arrays = {k: z[k] for k in _SOUNDING_ARRAYS}
    sm = row.summary
    observed = datetime.fromisoformat(sm["observed_at"].replace("Z", "+00:00")) if sm.get("observed_at") else None
    return Sounding(sm["format"], sm["station"], observed, sm["latitude_deg"], sm["longitude_deg"], sm["elevation_m"],
                    arrays["height_m"], "geometric", arrays["pressure_Pa"], arrays["temperature_K"], arrays["dewpoint_K"],
                    arrays["wind_speed_m_s"], arrays["wind_direction_deg"], arrays["wind_u_m_s"], arrays["wind_v_m_s"],
                    tuple(sm.get("warnings", [])))


def get(session: Session, model, ident):
    row = session.get(model, ident)
    if row is None:
        raise NotFound(f"{model.__tablename__[:-1]} {ident} not found")
    return row


def create_plan(session: Session, plan: LaunchPlan) -> PlanRow:
    row = PlanRow(name=plan.name, body=json.loads(plan.model_dump_json()))
    session.add(row)
    session.commit()
    return row


# Core insert with bound parameters: compiled once, cached, no ORM unit of work.
_INSERT_SIMULATION = insert(SimulationRow.__table__).returning(SimulationRow.__table__.c.id)


def submit(session: Session, *, plan: LaunchPlan | None = None, plan_id: int | None = None, scenario: str | None = None,
           sounding_id: int | None = None, thermal: bool | None = None, idempotency_key: str | None = None) -> tuple[SimulationRow, bool]:
    """Store the request and enqueue it in one transaction. Returns (row, created);
    a repeated Idempotency-Key returns the first job. ``scenario`` names a
    bundled plan only (never a path)."""
    if idempotency_key:
        existing = session.execute(select(SimulationRow).where(SimulationRow.idempotency_key == idempotency_key)).scalar_one_or_none()
        if existing is not None:
            return existing, False
    given = [x is not None for x in (plan, plan_id, scenario)]
    if sum(given) != 1:
        raise PlanError("plan", "give exactly one of plan, plan_id, scenario")
    if plan_id is not None:
        body = LaunchPlan.model_validate(get(session, PlanRow, plan_id).body).model_dump_json()
    elif scenario is not None:
        body = bundled_plan_json(scenario)
    else:
        body = plan.model_dump_json()
    if sounding_id is not None:
        get(session, SoundingRow, sounding_id)
    check_buildable(body)  # fail now, with the field, not later in the worker
    plan_data = json.loads(body)
    values = {"plan": plan_data, "sounding_id": sounding_id, "idempotency_key": idempotency_key, "status": "queued",
              "thermal": plan_data["options"]["thermal"] if thermal is None else thermal, "created_at": utcnow(),
              "attempts": 0, "progress": 0.0}
    try:
        with write_lock(session):
            new_id = session.connection().execute(_INSERT_SIMULATION, values).scalar_one()
            session.commit()
    except IntegrityError:  # a concurrent request with the same key won
        session.rollback()
        return session.execute(select(SimulationRow).where(SimulationRow.idempotency_key == idempotency_key)).scalar_one(), False
    return SimulationRow(id=new_id, **values), True


@functools.lru_cache(maxsize=512)
def check_buildable(plan_json: str) -> None:
    """Build the physics system of a plan (its fills solved) and raise the
    PlanError naming the field if it cannot be built. A pure function of the
    plan, so a plan resubmitted every morning is checked once per process
    (an exception is not cached: a bad plan is checked again each time)."""
    plan = LaunchPlan.model_validate_json(plan_json)
    P.build_system(plan, P.build_environment(plan))


def run(session: Session, job: SimulationRow) -> ResultRow:
    """Run a claimed job's prediction and build its result row (not stored)."""
    plan = LaunchPlan.model_validate(job.plan)
    warnings = []
    env = None
    if job.sounding_id is not None:
        env, extra = P.environment_from_sounding(plan, load_sounding(get(session, SoundingRow, job.sounding_id)))
        warnings += extra
    else:
        warnings.append(f"no sounding given: flying the plan's atmosphere ({plan.atmosphere.model}"
                        + (", measured levels" if plan.atmosphere.levels else "")
                        + (", its wind levels" if plan.atmosphere.wind else ", no wind") + ")")
    pred = P.run_plan(plan, thermal=job.thermal, environment=env)
    metrics = {k: v for k, v in pred.metrics.items() if not k.startswith("_")}
    warnings += list(pred.result.warnings) + list(pred.metrics["_warnings"])
    events = [
        {"kind": e.kind, "time_s": e.time_s, "body": e.body, "component": e.component, "altitude_m": e.altitude_m,
         "latitude_deg": e.latitude_deg, "longitude_deg": e.longitude_deg, "vertical_speed_m_s": e.vertical_speed_m_s}
        for e in pred.result.events
    ]
    measured_top = env.measured_top_m if env is not None else None
    verdict = evaluate(metrics, plan, pred.result.lifted_off, pred.result, measured_top)
    return ResultRow(simulation_id=job.id, metrics=_clean(metrics), warnings=warnings, events=_clean(events),
                     verdict=_clean(verdict), trajectory=pack_tables(trajectory_tables(pred.result)))


def work_one(session_factory, worker_id: str, lease_s: float, max_attempts: int) -> int | None:
    """Reclaim expired leases, claim one job and run it to its final state,
    renewing the lease from a second thread while it runs. Returns the job id,
    or None when the queue is empty."""
    import threading

    with session_factory() as session:
        queue.reclaim_expired(session, max_attempts)
        job = queue.claim(session, worker_id, lease_s)
        if job is None:
            return None
        stop = threading.Event()

        def beat():
            with session_factory() as s2:
                while not stop.wait(lease_s / 3.0):
                    if not queue.heartbeat(s2, job.id, worker_id, lease_s):
                        return

        t = threading.Thread(target=beat, daemon=True)
        t.start()
        try:
            result = run(session, job)
        except StratoplanError as exc:
            outcome = ("fail", str(exc))
        except Exception as exc:  # a bug must fail the job with its reason, never lose it
            outcome = ("fail", f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}")
        else:
            outcome = ("ok", result)
        finally:
            stop.set()
            t.join()
        if outcome[0] == "ok":
            queue.complete(session, job.id, worker_id, outcome[1])
        else:
            queue.fail(session, job.id, worker_id, outcome[1])
        return job.id
