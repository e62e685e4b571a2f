"""Problem details (RFC 9457): the ``problem`` answer and the exception
handlers. Which status and title a domain error gets is decided in one place,
:data:`app.errors.ERROR_TABLE`; this module only writes the document."""

from __future__ import annotations

from http import HTTPStatus

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from app.errors import StratoplanError, error_attributes, error_info

PROBLEM = "application/problem+json"


def problem(status: int, title: str, detail: str, **extra) -> JSONResponse:
    """A problem-details answer; ``extra`` adds members (``field``, ``line``, ...)."""
    return JSONResponse(
        {"type": "about:blank", "title": title, "status": status, "detail": detail, **extra},
        status_code=status,
        media_type=PROBLEM,
    )


async def invalid_request(_request: Request, exc: RequestValidationError) -> JSONResponse:
    """A request FastAPI could not parse: the first error names the field, all are listed."""
    err = exc.errors()[0]
    loc = ".".join(str(x) for x in err["loc"] if x != "body") or "body"
    return problem(
        422,
        "Invalid request",
        f"{loc}: {err['msg']}",
        field=loc,
        errors=[{"field": ".".join(str(x) for x in e["loc"]), "message": e["msg"]} for e in exc.errors()],
    )


async def stratoplan_error(_request: Request, exc: StratoplanError) -> JSONResponse:
    """Any error of the project, answered as :func:`app.errors.error_info` says,
    naming what is at fault (:func:`app.errors.error_attributes`)."""
    info = error_info(exc)
    return problem(info.status, info.title, str(exc), code=info.code, **error_attributes(exc))


async def http_error(_request: Request, exc: HTTPException) -> JSONResponse:
    """What the HTTP layer refuses before a route (an unknown path, a method
    the path lacks, a body that is not text) as problem details too, with its
    headers; no ``code``: no project error says why."""
    try:
        title = HTTPStatus(exc.status_code).phrase
    except ValueError:
        title = "Error"
    response = problem(exc.status_code, title, str(exc.detail))
    response.headers.update(exc.headers or {})
    return response


def add_handlers(app: FastAPI) -> None:
    """Register the handlers: the HTTP layer's errors, request validation,
    and every project error."""
    # The decorator form: add_exception_handler's annotation takes only
    # handlers of any Exception, not of the class they are registered for.
    app.exception_handler(HTTPException)(http_error)
    app.exception_handler(RequestValidationError)(invalid_request)
    app.exception_handler(StratoplanError)(stratoplan_error)
