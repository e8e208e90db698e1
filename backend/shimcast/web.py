"""The static dashboard, served by the API process, with plotly.js from the Python package."""

from pathlib import Path

import plotly
from fastapi import APIRouter, Request
from fastapi.responses import FileResponse

from shimcast.config import get_settings
from shimcast.errors import NotFound

router = APIRouter(include_in_schema=False)

PLOTLY_JS = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
DEFAULT_FRONTEND_DIR = Path(__file__).resolve().parents[2] / "frontend"


def frontend_dir() -> Path:
    return Path(get_settings().frontend_dir or DEFAULT_FRONTEND_DIR)


def _page(name: str) -> FileResponse:
    path = frontend_dir() / name
    if not path.is_file():
        raise NotFound(f"page {name} is not installed")
    return FileResponse(path, media_type="text/html", headers={"Cache-Control": "no-cache"})


@router.get("/")
def fleet_page() -> FileResponse:
    return _page("index.html")


@router.get("/heads/{serial}")
def head_page(serial: str) -> FileResponse:
    return _page("head.html")


@router.get("/heads/{serial}/axes/{axis}")
def axis_page(serial: str, axis: str) -> FileResponse:
    return _page("axis.html")


@router.get("/vendor/plotly.min.js")
def plotly_js() -> FileResponse:
    """The plotly.js bundled with the installed plotly package: the version its figures expect."""
    return FileResponse(
        PLOTLY_JS,
        media_type="text/javascript",
        headers={"Cache-Control": "public, max-age=86400"},
    )


@router.get("/dashboard/features.json")
def dashboard_features(request: Request) -> dict[str, bool]:
    """Which optional API parts this server has, so the pages never call an absent endpoint."""
    # The OpenAPI document is built once and cached by FastAPI; it lists every public route.
    paths = request.app.openapi().get("paths", {})
    list_params = paths.get("/api/v1/heads", {}).get("get", {}).get("parameters", [])
    return {
        "alerts": "/api/v1/alerts" in paths,
        "alert_ack": "/api/v1/alerts/{alert_id}/ack" in paths,
        "events": "/api/v1/events" in paths,
        "jobs": "/api/v1/jobs" in paths,
        "csv": any(p.get("name") == "format" for p in list_params),
        "reports": "/api/v1/heads/{serial}/report.pdf" in paths,
    }
