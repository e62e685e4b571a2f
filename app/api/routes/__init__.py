"""One router per resource; ``ROUTERS`` in the order they are tried (the
hot POST /v1/simulations first: FastAPI tries routes in order, ~5 us each)."""

from app.api.routes import health, inflation, plans, scenarios, schedules, simulations, soundings, studies, tawhiri, web

V1_ROUTERS = (
    simulations.router,
    soundings.router,
    plans.router,
    scenarios.router,
    inflation.router,
    studies.router,
    schedules.router,
)
ROOT_ROUTERS = (health.router, tawhiri.router, web.router)
