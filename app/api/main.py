"""The HTTP API (FastAPI). Routes parse, call one use case, and answer; every
error is RFC 9457 problem details naming the field or input line at fault.

Run with ``make run`` (API and a worker) or ``uvicorn app.api.main:app``.
"""


import asyncio
import contextlib
import gc
import json
from datetime import datetime, timedelta, timezone
from typing import Annotated, Any

from fastapi import APIRouter, Depends, FastAPI, Header, Path, Query, Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, PlainTextResponse
from pydantic import BaseModel, Field, ValidationError
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app import scenarios
from app.errors import PlanError, ScenarioNotFound, StratoplanError, plan_error_from
from app.export.kml import kml_text
from app.physics.equilibrium import EquilibriumError
from app.export.plot import plot_png
from app.export.tables import csv_text, geojson, unpack_tables
from app.schemas.ensemble import EnsembleSpec
from app.schemas.ids import MAX_ROW_ID, RowId
from app.schemas.plan import LaunchPlan
from app.schemas.study import StudyParameter, StudySpec
from app.schemas.inflation import InflationRequest
from app.service import inflation, studies
from app.service import predictions as svc
from app.settings import Settings
from app.soundings import SoundingError
from app.store import queue
from app.store.db import make_engine, make_sessionmaker
from app.store.migrate import require_current
from app.store.models import PlanRow, ResultRow, SimulationRow, SoundingRow, WorkerRow
from app.store.writer import GroupWriter

PROBLEM = "application/problem+json"
PathId = Annotated[int, Path(ge=1, le=MAX_ROW_ID, description="The resource's id")]
SIMULATION_KINDS = ("flight", "ensemble")


class Conflict(StratoplanError):
    """The resource is not in a state that has this (e.g. no result yet)."""


def problem(status: int, title: str, detail: str, **extra) -> JSONResponse:
    return JSONResponse({"type": "about:blank", "title": title, "status": status, "detail": detail, **extra},
                        status_code=status, media_type=PROBLEM)


class StudySpecFields(BaseModel):
    """The optional spec fields of a study request (a preset fills them)."""

    parameters: list[StudyParameter] | None = Field(None, description="One or two swept inputs (paths into the plan)")
    metrics: list[str] | None = Field(None, description="Metrics per point", examples=[["time_to_float_s"]])
    mode: str | None = Field(None, description="flight (a full flight per point) or equilibrium (float solver only)",
                             examples=["flight"])


class Guard:
    """Pure ASGI middleware (cheaper per request than ``@app.middleware``):
    413 for a declared body over the limit, 401 for a /v1 call without a key."""

    def __init__(self, app, max_body_bytes: int, keys: frozenset[str]):
        self.app, self.max_body_bytes, self.keys = app, max_body_bytes, keys

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = {k: v for k, v in scope["headers"] if k in (b"content-length", b"authorization", b"x-api-key")}
        size = headers.get(b"content-length", b"").decode("latin-1")
        if size.isdigit() and int(size) > self.max_body_bytes:
            response = problem(413, "Payload Too Large", f"the body is {size} bytes; the limit is {self.max_body_bytes}")
            return await response(scope, receive, send)
        if self.keys and scope["path"].startswith("/v1"):
            auth = headers.get(b"authorization", b"").decode("latin-1")
            key = auth[7:] if auth.lower().startswith("bearer ") else headers.get(b"x-api-key", b"").decode("latin-1")
            if key not in self.keys:
                response = problem(401, "Unauthorized", "an API key is required (Authorization: Bearer KEY or X-API-Key)")
                return await response(scope, receive, send)
        if not size and dict(scope["headers"]).get(b"transfer-encoding", b"").lower() == b"chunked":
            receive = await self._buffered(receive)
            if receive is None:
                response = problem(413, "Payload Too Large", f"the chunked body exceeds the limit of {self.max_body_bytes} bytes")
                return await response(scope, receive, send)
        return await self.app(scope, receive, send)

    async def _buffered(self, receive):
        """Read a chunked body up to the limit; a replaying receive, or None when over it."""
        chunks, total, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] != "http.request":
                return None
            chunks.append(message.get("body", b""))
            total += len(chunks[-1])
            if total > self.max_body_bytes:
                return None
            more = message.get("more_body", False)
        body, sent = b"".join(chunks), False

        async def replay():
            nonlocal sent
            if sent:
                return await receive()
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}

        return replay


class SimulationCreate(BaseModel):
    """A prediction request: one of plan, plan_id, scenario; optionally a stored
    sounding; optionally a Monte Carlo ensemble around the plan."""

    plan: LaunchPlan | None = Field(None, description="An inline launch plan")
    plan_id: RowId | None = Field(None, description="A stored plan's id", examples=[1])
    scenario: str | None = Field(None, description="A bundled scenario's name", examples=["paper-exp1-dual"])
    sounding_id: RowId | None = Field(None, description="A stored sounding to fly through; none: the plan's atmosphere",
                                    examples=[1])
    thermal: bool | None = Field(None, description="Thermal model on/off; default: the plan's option", examples=[True])
    ensemble: EnsembleSpec | None = Field(None, description="Run a Monte Carlo ensemble of the plan (its members "
                                          "and spreads); the result gains an 'ensemble' object")

    model_config = {"extra": "forbid", "json_schema_extra": {"examples": [
        {"scenario": "paper-exp1-dual", "thermal": True},
        {"scenario": "weather-balloon-totex-1200", "thermal": False, "ensemble": {"members": 50, "seed": 1}},
    ]}}


class StudyCreate(StudySpecFields):
    """A parameter study: a preset, or a base plan (one of plan, plan_id,
    scenario) with its parameters and metrics."""

    preset: str | None = Field(None, description="A named preset (GET /v1/studies/presets); its plan, parameters "
                               "and metrics unless given here", examples=["paper-fig21-22-tow-ratio"])
    plan: LaunchPlan | None = Field(None, description="An inline base plan")
    plan_id: RowId | None = Field(None, description="A stored plan's id", examples=[1])
    scenario: str | None = Field(None, description="A bundled scenario's name", examples=["paper-exp1-dual"])
    sounding_id: RowId | None = Field(None, description="A stored sounding to fly through", examples=[1])
    thermal: bool | None = Field(None, description="Thermal model on/off; default: the preset's or the plan's",
                                 examples=[False])

    model_config = {"extra": "forbid", "json_schema_extra": {"examples": [
        {"preset": "paper-fig21-22-tow-ratio"},
        {"scenario": "paper-exp1-dual", "thermal": False, "mode": "flight",
         "parameters": [{"path": "stack.payload.mass_kg", "values": [0.5, 1.0, 1.5]}],
         "metrics": ["time_to_float_s", "float_altitude_m"]},
    ]}}

    def spec(self) -> StudySpec | None:
        """The request's spec, field by field over its preset's; None when
        neither gives one."""
        base = studies.preset(self.preset)[1] if self.preset else None
        if base is None and self.parameters is None and self.metrics is None and self.mode is None:
            return None
        try:
            return StudySpec(parameters=self.parameters if self.parameters is not None else (base.parameters if base else []),
                             metrics=self.metrics if self.metrics is not None else (base.metrics if base else []),
                             mode=self.mode or (base.mode if base else "flight"))
        except ValidationError as exc:
            raise plan_error_from(exc, "parameters") from None


# The raw body of POST /v1/soundings is read by hand (any text format), so its
# schema and a runnable example are declared here for /docs.
_EXAMPLE_SOUNDING = (  # a synthetic mid-latitude summer profile, 18 levels to 26 km
    "height_m,pressure_hPa,temperature_C,dewpoint_C,wind_speed_m_s,wind_direction_deg\n"
    "357,971.1,20.7,11.8,5.1,201\n1000,898.8,16.5,6.0,5.2,205\n2000,795.0,10.0,-3.0,5.5,210\n3000,701.2,3.5,-12.0,6.0,215\n"
    "4000,616.6,-3.0,-21.0,6.9,220\n5000,540.5,-9.5,-30.0,8.5,225\n6500,440.8,-19.2,-43.5,12.5,232\n8000,356.5,-28.9,-56.9,18.2,240\n"
    "9500,285.8,-38.7,-70.4,24.5,247\n11000,227.0,-48.4,-83.9,29.0,255\n12500,179.3,-48.5,-87.8,29.8,260\n14000,141.7,-48.5,-91.5,26.3,260\n"
    "16000,103.5,-48.5,-96.5,18.2,260\n18000,75.7,-48.5,-96.5,10.9,90\n20000,55.3,-48.5,-96.5,6.9,90\n22000,40.5,-46.6,-94.6,5.5,90\n"
    "24000,29.7,-44.6,-92.6,5.1,90\n26000,21.9,-42.6,-90.6,5.0,90\n"
)
SOUNDING_BODY = {"requestBody": {"required": True, "content": {
    "text/plain": {"schema": {"type": "string"}, "example": _EXAMPLE_SOUNDING},
    "text/csv": {"schema": {"type": "string"}, "example": _EXAMPLE_SOUNDING},
    "application/json": {"schema": {"type": "object", "description": "JSON levels, as the json reader takes them"}},
    "multipart/form-data": {"schema": {"type": "object", "properties": {"file": {"type": "string", "format": "binary"}},
                                       "required": ["file"]}},
}}}


def _ts(t):
    return t.astimezone(timezone.utc).isoformat().replace("+00:00", "Z") if t else None


def _job_json(row: SimulationRow, progress: float | None = None) -> dict:
    return {
        "id": row.id, "kind": row.kind, "status": row.status, "progress": row.progress if progress is None else progress,
        "created_at": _ts(row.created_at), "started_at": _ts(row.started_at), "finished_at": _ts(row.finished_at),
        "attempts": row.attempts, "error": row.error, "plan_name": row.plan.get("name"), "sounding_id": row.sounding_id,
        "thermal": row.thermal,
    }


def _simulation_json(row: SimulationRow, result: ResultRow | None, progress: float | None = None) -> dict:
    out = _job_json(row, progress)
    out["links"] = {"self": f"/v1/simulations/{row.id}", "trajectory": f"/v1/simulations/{row.id}/trajectory",
                    "plot": f"/v1/simulations/{row.id}/plot.png"}
    if row.kind == "ensemble":
        spec = (row.spec or {}).get("ensemble", {})
        out["ensemble"] = (result.summary if result is not None and result.summary is not None else
                           {"members": spec.get("members"), "seed": spec.get("seed"), "chunks": (row.spec or {}).get("chunks")})
    if result is not None:
        out.update(metrics=result.metrics, verdict=result.verdict, warnings=result.warnings, events=result.events)
    return out


def _study_json(row: SimulationRow, result: ResultRow | None, progress: float | None = None) -> dict:
    out = _job_json(row, progress)
    spec = row.spec or {}
    out.update(preset=spec.get("preset"), study=spec.get("study"), chunks=spec.get("chunks"),
               links={"self": f"/v1/studies/{row.id}", "table": f"/v1/studies/{row.id}/table",
                      "csv": f"/v1/studies/{row.id}/table?format=csv", "plot": f"/v1/studies/{row.id}/plot.png"})
    if result is not None and result.summary is not None:
        out["result"] = result.summary
    return out


def create_app(settings: Settings | None = None) -> FastAPI:
    """The application; the engine is created here, not at import time."""
    settings = settings or Settings()
    engine = make_engine(settings.database_url)
    require_current(engine)
    factory = make_sessionmaker(engine)
    # POST /v1/simulations reads (a key, a plan_id, a sounding) through an
    # engine of its own. On SQLite it reads on the event loop: WAL readers
    # never wait for a lock, and the loop holds at most one of this engine's
    # connections at a time (never across an await), so a checkout never
    # waits either, however busy the thread pool keeps the main engine. A
    # worker thread per read cost 1.3 ms of CPU per submission under load.
    # On PostgreSQL a read can wait for a lock (a migration, LOCK TABLE), so
    # the route's reads go to worker threads there.
    loop_engine = make_engine(settings.database_url)
    loop_factory = make_sessionmaker(loop_engine)
    read = svc.read_in_place if loop_engine.dialect.name == "sqlite" else asyncio.to_thread
    writer = GroupWriter(engine)

    @contextlib.asynccontextmanager
    async def lifespan(_app):
        svc.warm_up()
        # Move the ~230k long-lived objects of the imports (numba's type system
        # above all) out of the collector's view: each full collection scanned
        # them, a 120 ms pause for every request in flight (make bench's p99).
        gc.collect()
        gc.freeze()
        try:
            yield
        finally:
            await asyncio.to_thread(writer.close)  # every accepted submission is written before the process exits
            engine.dispose()
            loop_engine.dispose()
            gc.unfreeze()  # an app started and stopped in a longer process (tests) can be collected again

    app = FastAPI(title="stratoplan", version="0.1.0", lifespan=lifespan,
                  description="Flight predictions for high-altitude balloon launches: soundings, plans, simulations, GO/NO-GO.")
    app.state.settings = settings
    app.state.engine = engine
    app.state.writer = writer
    app.state.loop_engine = loop_engine

    async def db():
        # async so FastAPI does not hop to the thread pool twice per request; a
        # Session connects lazily, inside the (threaded) endpoint that uses it.
        with factory() as s:
            yield s

    DB = Annotated[Session, Depends(db)]
    IdempotencyKey = Annotated[str | None, Header(alias="Idempotency-Key", min_length=1, max_length=200,
                                                    description="Retrying a POST with the same key returns the first job",
                                                    examples=["launch-2026-12-15-exp1"])]

    app.add_middleware(Guard, max_body_bytes=settings.max_body_bytes, keys=frozenset(settings.keys))

    @app.exception_handler(RequestValidationError)
    async def invalid(_request, exc: RequestValidationError):
        err = exc.errors()[0]
        loc = ".".join(str(x) for x in err["loc"] if x != "body") or "body"
        return problem(422, "Invalid request", f"{loc}: {err['msg']}", field=loc,
                       errors=[{"field": ".".join(str(x) for x in e["loc"]), "message": e["msg"]} for e in exc.errors()])

    @app.exception_handler(PlanError)
    async def plan_error(_request, exc: PlanError):
        return problem(422, "Invalid plan", str(exc), field=exc.field)

    @app.exception_handler(SoundingError)
    async def sounding_error(_request, exc: SoundingError):
        return problem(422, "Unreadable sounding", str(exc), line=exc.line)

    @app.exception_handler(Conflict)
    @app.exception_handler(svc.IdempotencyConflict)
    async def conflict(_request, exc):
        return problem(409, "Conflict", str(exc))

    @app.exception_handler(svc.NotFound)
    async def not_found(_request, exc):
        return problem(404, "Not Found", str(exc))

    @app.exception_handler(ScenarioNotFound)
    async def no_scenario(_request, exc):
        return problem(404, "Not Found", str(exc))

    @app.exception_handler(EquilibriumError)
    async def no_equilibrium(_request, exc):
        return problem(422, "Unprocessable", f"no equilibrium: {exc}")

    @app.exception_handler(StratoplanError)
    async def domain_error(_request, exc):
        return problem(422, "Unprocessable", str(exc))

    v1 = APIRouter(prefix="/v1")

    @v1.post("/simulations", status_code=202, summary="Queue a prediction")
    async def post_simulation(body: SimulationCreate, idempotency_key: IdempotencyKey = None):
        # First of the routes: FastAPI tries them in order, at ~5 us each.
        # On the event loop, not the thread pool: the checks are cached and
        # cheap, and the insert goes to the group-commit writer, which shares
        # one transaction (one fsync) among the submissions arriving together.
        # Its reads go through loop_engine, run by ``read`` (see create_app).
        with loop_factory() as session:
            sub = await read(svc.prepare, session, plan=body.plan, plan_id=body.plan_id, scenario=body.scenario,
                             sounding_id=body.sounding_id, thermal=body.thermal, idempotency_key=idempotency_key,
                             ensemble=body.ensemble)
            row, created = await svc.enqueue_grouped(session, sub, writer, read)
            result = None if created else await read(session.get, ResultRow, row.id)
            return JSONResponse(_simulation_json(row, result), status_code=202 if created else 200,
                                headers={"Location": f"/v1/simulations/{row.id}"})

    @v1.post("/soundings", status_code=201, summary="Store a sounding file as it comes", openapi_extra=SOUNDING_BODY)
    async def post_sounding(request: Request, session: DB, format: str | None = Query(None, description="Format; detected if omitted")):
        ctype = request.headers.get("content-type", "")
        if ctype.startswith("multipart/form-data"):
            form = await request.form()
            upload = form.get("file")
            if upload is None or isinstance(upload, str):
                return problem(422, "Invalid request", "multipart body needs a 'file' field", field="file")
            data = await upload.read()
            source = upload.filename or "upload"
        else:
            data = await request.body()
            source = "body"
        row = svc.store_sounding(session, data, format, source)
        return {"id": row.id, **row.summary}

    @v1.get("/soundings", summary="Stored soundings")
    def list_soundings(session: DB, limit: int = Query(50, ge=1, le=500), offset: int = Query(0, ge=0)):
        rows = session.execute(select(SoundingRow).order_by(SoundingRow.id.desc()).limit(limit).offset(offset)).scalars()
        return {"items": [{"id": r.id, **r.summary} for r in rows]}

    @v1.get("/soundings/{sounding_id}", summary="A sounding: summary and levels (SI)")
    def get_sounding(sounding_id: PathId, session: DB):
        row = svc.get(session, SoundingRow, sounding_id)
        return {"id": row.id, **svc.load_sounding(row).summary(levels=True), "warnings": row.summary.get("warnings", [])}

    @v1.post("/plans", status_code=201, summary="Store a launch plan")
    def post_plan(plan: LaunchPlan, session: DB):
        row = svc.create_plan(session, plan)
        return {"id": row.id, "name": row.name, "plan": row.body}

    @v1.get("/plans", summary="Stored plans")
    def list_plans(session: DB, limit: int = Query(50, ge=1, le=500), offset: int = Query(0, ge=0)):
        rows = session.execute(select(PlanRow).order_by(PlanRow.id.desc()).limit(limit).offset(offset)).scalars()
        return {"items": [{"id": r.id, "name": r.name} for r in rows]}

    @v1.get("/plans/{plan_id}", summary="A stored plan")
    def get_plan(plan_id: PathId, session: DB):
        row = svc.get(session, PlanRow, plan_id)
        return {"id": row.id, "name": row.name, "plan": row.body}

    @v1.get("/scenarios", summary="Bundled plans, usable as templates")
    def list_scenarios():
        return {"items": [{"name": n, "description": scenarios.load_plan(n).description} for n in scenarios.bundled_names()]}

    @v1.get("/scenarios/{name}", summary="A bundled plan")
    def get_scenario(name: str):
        if name not in scenarios.bundled_names():
            raise ScenarioNotFound(f"no bundled scenario {name!r}")
        return json.loads(scenarios.load_plan(name).model_dump_json())

    def job(session: Session, job_id: int, kinds: tuple[str, ...], noun: str) -> SimulationRow:
        row = session.get(SimulationRow, job_id)
        if row is None or row.kind not in kinds:
            raise svc.NotFound(f"{noun} {job_id} not found")
        return row

    def live_progress(session: Session, row: SimulationRow) -> float | None:
        """A running batch's progress is its chunks' mean."""
        return queue.chunk_progress(session, row.id) if row.kind in ("ensemble", "study") and row.status == "running" else None

    def newest(session: Session, kinds: tuple[str, ...], status: str | None, limit: int, offset: int) -> list[SimulationRow]:
        q = select(SimulationRow).where(SimulationRow.kind.in_(kinds)).order_by(SimulationRow.id.desc())
        if status:
            q = q.where(SimulationRow.status == status)
        return session.execute(q.limit(limit).offset(offset)).scalars().all()

    def cancel(session: Session, row: SimulationRow, noun: str) -> SimulationRow:
        if not queue.cancel(session, row.id):
            raise Conflict(f"{noun} {row.id} is {row.status}; only queued or running work can be cancelled")
        session.refresh(row)
        return row

    @v1.get("/simulations", summary="Predictions and ensembles, newest first")
    def list_simulations(session: DB, status: str | None = Query(None, description="Filter by job state"),
                         limit: int = Query(50, ge=1, le=500), offset: int = Query(0, ge=0)):
        return {"items": [_simulation_json(r, None, live_progress(session, r))
                          for r in newest(session, SIMULATION_KINDS, status, limit, offset)]}

    @v1.get("/simulations/{sim_id}", summary="A prediction: state, progress, metrics, verdict, warnings (and its ensemble)")
    def get_simulation(sim_id: PathId, session: DB,
                       points: bool = Query(True, description="Include an ensemble's member points (GeoJSON); "
                                            "false keeps a poll small")):
        row = job(session, sim_id, SIMULATION_KINDS, "simulation")
        out = _simulation_json(row, session.get(ResultRow, sim_id), live_progress(session, row))
        if not points and isinstance(out.get("ensemble"), dict) and "points" in out["ensemble"]:
            out["ensemble"] = {k: v for k, v in out["ensemble"].items() if k != "points"}
        return out

    @v1.delete("/simulations/{sim_id}", summary="Cancel queued or running work (an ensemble with its chunks)")
    def delete_simulation(sim_id: PathId, session: DB):
        return _simulation_json(cancel(session, job(session, sim_id, SIMULATION_KINDS, "simulation"), "simulation"), None)

    @v1.get("/simulations/{sim_id}/trajectory", summary="The predicted trajectory as JSON, CSV, GeoJSON or KML")
    def get_trajectory(sim_id: PathId, session: DB, format: str = Query("json", pattern="^(json|csv|geojson|kml)$")):
        row = job(session, sim_id, SIMULATION_KINDS, "simulation")
        result = session.get(ResultRow, sim_id)
        if result is None:
            return problem(409, "Conflict", f"simulation {sim_id} is {row.status}; no trajectory yet")
        tables = unpack_tables(result.trajectory)
        if format == "csv":
            return PlainTextResponse(csv_text(tables), media_type="text/csv")
        if format == "geojson":
            return JSONResponse(svc._clean(geojson(tables, result.events)), media_type="application/geo+json")
        if format == "kml":
            return Response(kml_text(tables, result.events, row.plan.get("name", "prediction")),
                            media_type="application/vnd.google-earth.kml+xml")
        return svc._clean({b: {c: a.tolist() for c, a in cols.items()} for b, cols in tables.items()})

    @v1.get("/simulations/{sim_id}/plot.png", summary="Altitude, climb rate and distance against time")
    def get_plot(sim_id: PathId, session: DB):
        row = job(session, sim_id, SIMULATION_KINDS, "simulation")
        result = session.get(ResultRow, sim_id)
        if result is None:
            return problem(409, "Conflict", f"simulation {sim_id} is {row.status}; no trajectory yet")
        return Response(plot_png(unpack_tables(result.trajectory), result.events, row.plan.get("name", "")), media_type="image/png")

    @v1.post("/inflation", summary="What to fill each balloon to, for float, ascent-rate, free-lift, time-to-float or burst targets")
    def post_inflation(body: InflationRequest, session: DB):
        plan = LaunchPlan.model_validate_json(svc.resolve_plan_json(session, body.plan, body.plan_id, body.scenario))
        return inflation.inflation_response(plan, body.targets)

    @v1.get("/studies/presets", summary="Named parameter studies (the paper's Figs. 21-23)")
    def list_presets():
        out = []
        for name in studies.PRESETS:
            plan, spec, thermal = studies.preset(name)
            out.append({"name": name, "plan": plan.name, "thermal": thermal, **json.loads(spec.model_dump_json())})
        return {"items": out}

    @v1.post("/studies", status_code=202, summary="Queue a parameter study (split into chunks across workers)")
    def post_study(body: StudyCreate, session: DB, idempotency_key: IdempotencyKey = None):
        row, created = svc.submit_study(session, body.spec(), plan=body.plan, plan_id=body.plan_id, scenario=body.scenario,
                                        preset=body.preset, sounding_id=body.sounding_id, thermal=body.thermal,
                                        idempotency_key=idempotency_key)
        return JSONResponse(_study_json(row, None if created else session.get(ResultRow, row.id)),
                            status_code=202 if created else 200, headers={"Location": f"/v1/studies/{row.id}"})

    @v1.get("/studies", summary="Parameter studies, newest first")
    def list_studies(session: DB, status: str | None = Query(None, description="Filter by job state"),
                     limit: int = Query(50, ge=1, le=500), offset: int = Query(0, ge=0)):
        return {"items": [_study_json(r, None, live_progress(session, r))
                          for r in newest(session, ("study",), status, limit, offset)]}

    @v1.get("/studies/{study_id}", summary="A study: state, progress and, when done, its table")
    def get_study(study_id: PathId, session: DB):
        row = job(session, study_id, ("study",), "study")
        return _study_json(row, session.get(ResultRow, study_id), live_progress(session, row))

    @v1.delete("/studies/{study_id}", summary="Cancel a queued or running study")
    def delete_study(study_id: PathId, session: DB):
        return _study_json(cancel(session, job(session, study_id, ("study",), "study"), "study"), None)

    def study_table(session: Session, study_id: int) -> tuple[SimulationRow, dict]:
        row = job(session, study_id, ("study",), "study")
        result = session.get(ResultRow, study_id)
        if result is None:
            raise Conflict(f"study {study_id} is {row.status}; no table yet")
        return row, result.summary

    @v1.get("/studies/{study_id}/table", summary="The study's table as JSON or CSV (one row per point)")
    def get_study_table(study_id: PathId, session: DB, format: str = Query("json", pattern="^(json|csv)$")):
        _row, tab = study_table(session, study_id)
        if format == "csv":
            return PlainTextResponse(studies.csv_text(tab), media_type="text/csv")
        return tab

    @v1.get("/studies/{study_id}/plot.png", summary="Each metric against the first parameter")
    def get_study_plot(study_id: PathId, session: DB):
        row, tab = study_table(session, study_id)
        title = (row.spec or {}).get("preset") or row.plan.get("name", "")
        return Response(studies.plot_png(tab, title), media_type="image/png")

    app.include_router(v1)

    @app.get("/health", summary="Database and recently seen workers")
    def health(session: DB):
        recent = datetime.now(timezone.utc) - timedelta(minutes=2)
        workers = session.execute(select(func.count()).select_from(WorkerRow).where(WorkerRow.seen_at >= recent)).scalar()
        queued = session.execute(select(func.count()).select_from(SimulationRow).where(SimulationRow.status == "queued")).scalar()
        return {"database": "ok", "workers_seen_recently": int(workers), "queued": int(queued)}

    return app


def __getattr__(name: str) -> Any:  # ``uvicorn app.api.main:app`` builds the app on first use, not at import
    if name == "app":
        return create_app()
    raise AttributeError(name)
