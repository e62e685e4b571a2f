"""What a person opens in a browser: the launch page at ``/``, its settings,
and the API docs (Swagger UI at /docs, ReDoc at /redoc), all from files the
package ships (app/api/static): nothing comes from another host."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse

from app.api.deps import SettingsDep
from app.export.world import WORLD_PATH

STATIC = Path(__file__).resolve().parents[1] / "static"
VENDOR = "/static/vendor"
FAVICON = f"{VENDOR}/swagger-ui/favicon-32x32.png"

router = APIRouter(include_in_schema=False)


@router.get("/")
def launch_page() -> FileResponse:
    return FileResponse(STATIC / "index.html", media_type="text/html")


@router.get("/ui/config.json")
def page_config(settings: SettingsDep) -> dict:
    """What the page needs to know of the service: whether /v1 wants a key,
    and the online map tiles, when an operator configured some."""
    return {
        "keys_required": bool(settings.keys),
        "tile_url": settings.tile_url or None,
        "tile_attribution": settings.tile_attribution,
    }


@router.get("/ui/world.json")
def world_layer() -> FileResponse:
    """Natural Earth 1:50m coastlines and borders: the map without tiles."""
    return FileResponse(WORLD_PATH, media_type="application/geo+json", headers={"Cache-Control": "max-age=86400"})


@router.get("/docs")
def swagger_ui() -> HTMLResponse:
    return get_swagger_ui_html(
        openapi_url="/openapi.json",
        title="stratoplan API: Swagger UI",
        swagger_js_url=f"{VENDOR}/swagger-ui/swagger-ui-bundle.js",
        swagger_css_url=f"{VENDOR}/swagger-ui/swagger-ui.css",
        swagger_favicon_url=FAVICON,
        # A key entered under "Authorize" survives a reload of the page.
        swagger_ui_parameters={"persistAuthorization": True, "tryItOutEnabled": True},
    )


@router.get("/redoc")
def redoc() -> HTMLResponse:
    return get_redoc_html(
        openapi_url="/openapi.json",
        title="stratoplan API: ReDoc",
        redoc_js_url=f"{VENDOR}/redoc/redoc.standalone.js",
        redoc_favicon_url=FAVICON,
        with_google_fonts=False,
    )
