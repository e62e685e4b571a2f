"""/v1/inflation: what to fill each balloon to, for a target."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import DB, Who
from app.schemas.inflation import InflationRequest
from app.schemas.plan import LaunchPlan
from app.service import inflation
from app.service import predictions as svc

router = APIRouter(tags=["inflation"])


@router.post(
    "/inflation",
    summary="What to fill each balloon to, for float, ascent-rate, free-lift, time-to-float or burst targets",
)
def post_inflation(body: InflationRequest, session: DB, who: Who):
    plan = LaunchPlan.model_validate_json(
        svc.resolve_plan_json(session, body.plan, body.plan_id, body.scenario, who.scope)
    )
    return inflation.inflation_response(plan, body.targets)
