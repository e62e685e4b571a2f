"""The worker's use case: claim one job, run it, and write its final state.

A flight job runs one prediction. A chunk job runs its share of a batch (an
ensemble's members or a study's points); the worker that finishes a batch's
last chunk settles the batch: it summarises the chunks (and, for an
ensemble, flies the nominal plan) and stores the batch's result in the same
transaction that marks it succeeded. A chunk that fails fails its batch.
"""

from __future__ import annotations

import threading
import traceback

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.errors import StratoplanError
from app.export.tables import json_safe
from app.schemas.ensemble import EnsembleSpec
from app.schemas.plan import LaunchPlan
from app.schemas.study import StudySpec
from app.service import ensemble as E
from app.service import predictions as svc
from app.service import studies as St
from app.store import queue
from app.store.models import ResultRow, SimulationRow

# How often a running job renews its lease and reports progress [s] (at most).
_BEAT_S = 1.0


class JobLost(StratoplanError):
    """The running job is no longer this worker's (cancelled, or reclaimed)."""


def work_one(session_factory, worker_id: str, lease_s: float, max_attempts: int) -> int | None:
    """Reclaim expired leases, settle batches left unsettled, claim one job
    and run it to its final state, renewing the lease (and reporting
    progress) from a second thread while it runs. Returns the job id, or None
    when the queue is empty."""
    with session_factory() as session:
        queue.reclaim_expired(session, max_attempts)
        # A batch whose chunks are all finished but which is still live: its
        # last worker died before settling it, or a chunk failed on reclaim.
        for parent_id in queue.stalled_batches(session):
            settle(session, parent_id)
        job = queue.claim(session, worker_id, lease_s)
        if job is None:
            return None
        stop, lost = threading.Event(), threading.Event()
        progress = {"value": None}

        def beat():
            with session_factory() as s2:
                while not stop.wait(min(lease_s / 3.0, _BEAT_S)):
                    if not queue.heartbeat(s2, job.id, worker_id, lease_s, progress["value"]):
                        lost.set()
                        return

        def report(fraction: float) -> None:
            if lost.is_set():  # cancelled or reclaimed: stop flying members nobody will keep
                raise JobLost(f"job {job.id} is no longer {worker_id}'s")
            progress["value"] = float(fraction)

        t = threading.Thread(target=beat, daemon=True)
        t.start()
        try:
            result = run_chunk(session, job, report) if job.kind == "chunk" else svc.run(session, job)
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
        if job.parent_id is not None:
            settle(session, job.parent_id)
        return job.id


def run_chunk(session: Session, job: SimulationRow, progress=None) -> ResultRow:
    """Run a chunk's items; its result row holds them under ``summary.items``."""
    parent = svc.get(session, SimulationRow, job.parent_id)
    plan = LaunchPlan.model_validate(job.plan)
    env, _warnings = svc.job_environment(session, job, plan)
    start, stop = job.spec["start"], job.spec["stop"]
    if parent.kind == "ensemble":
        spec = EnsembleSpec.model_validate(parent.spec["ensemble"])
        ctx = E.context(plan, spec, env, job.thermal)
        items = E.run_members(ctx, spec, start, stop, progress)
    else:
        spec = StudySpec.model_validate(parent.spec["study"])
        ctx = St.context(plan, spec, env, parent.spec.get("thermal"))
        items = St.run_points(ctx, spec, start, stop, progress)
    return ResultRow(simulation_id=job.id, metrics={}, warnings=[], events=[], verdict={}, trajectory=b"",
                     summary={"items": json_safe(items)})


def settle(session: Session, parent_id: int) -> bool:
    """Finish a batch whose chunks are all done: summarise and store it, or
    fail it with its failed chunk's reason. True when this call settled it."""
    parent = queue.lock_parent(session, parent_id)
    if parent.status not in ("queued", "running"):
        session.rollback()
        return False
    states = queue.chunk_states(session, parent_id)
    if states.get("failed"):
        err = session.execute(select(SimulationRow.spec, SimulationRow.error).where(
            SimulationRow.parent_id == parent_id, SimulationRow.status == "failed").limit(1)).first()
        return queue.finish_batch(session, parent_id, None, f"chunk {err[0].get('index')} failed: {err[1]}")
    if states.get("succeeded", 0) != sum(states.values()):
        session.rollback()
        return False
    chunk_ids = session.execute(select(SimulationRow.id).where(SimulationRow.parent_id == parent_id)).scalars().all()
    items = [it for cid in chunk_ids for it in session.get(ResultRow, cid).summary["items"]]
    try:
        result = _summarise(session, parent, items)
    except StratoplanError as exc:
        session.rollback()
        return queue.finish_batch(session, parent_id, None, f"summary failed: {exc}")
    except Exception as exc:  # a bug must fail the batch with its reason, not the worker
        session.rollback()
        return queue.finish_batch(session, parent_id, None,
                                  f"summary failed: {type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}")
    return queue.finish_batch(session, parent_id, result)


def _summarise(session: Session, parent: SimulationRow, items: list[dict]) -> ResultRow:
    plan = LaunchPlan.model_validate(parent.plan)
    if parent.kind == "ensemble":
        spec = EnsembleSpec.model_validate(parent.spec["ensemble"])
        nominal = svc.run(session, parent)  # the unperturbed flight: its trajectory, metrics, verdict
        nominal.summary = json_safe(E.summarise(items, spec, (plan.launch_site.longitude_deg, plan.launch_site.latitude_deg)))
        return nominal
    spec = StudySpec.model_validate(parent.spec["study"])
    return ResultRow(simulation_id=parent.id, metrics={}, warnings=[], events=[], verdict={}, trajectory=b"",
                     summary=json_safe(St.table(spec, items)))
