"""The static dashboard, served by the API process: its pages, and its static files compressed
and versioned (shimcast.static_files), plotly.js among them as a partial bundle vendored in
``frontend/static/vendor`` (see its VENDOR.md)."""

import functools
import json
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import fastapi_offline
from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, Response

from shimcast.config import Settings, SettingsDep
from shimcast.errors import NotFound
from shimcast.static_files import (
    REVALIDATE,
    VERSION_PARAM,
    Asset,
    AssetCache,
    json_script,
    make_asset,
    versioned_html,
)

router = APIRouter(include_in_schema=False)
DOCS_ASSETS_DIR = Path(fastapi_offline.__file__).parent / "static"
"""Swagger UI and ReDoc as the fastapi-offline package ships them: /docs works without internet."""
DOCS_ASSETS = {
    "swagger-ui-bundle.js": "text/javascript",
    "swagger-ui.css": "text/css",
    "redoc.standalone.js": "text/javascript",
    "favicon.png": "image/png",
}
DEFAULT_FRONTEND_DIR = Path(__file__).resolve().parents[2] / "frontend"


def dashboard_url(base_url: str, serial: str, axis: str) -> str:
    """Absolute URL of an axis page: ``SHIMCAST_PUBLIC_BASE_URL`` + /heads/{serial}/axes/{axis}."""
    return f"{base_url.rstrip('/')}/heads/{quote(serial)}/axes/{quote(axis)}"


def frontend_dir(settings: Settings) -> Path:
    """The dashboard's files: ``SHIMCAST_FRONTEND_DIR`` of the app's settings, else the repo's."""
    return Path(settings.frontend_dir or DEFAULT_FRONTEND_DIR)


@functools.cache
def _static_cache(directory: Path) -> AssetCache:
    return AssetCache(directory)


def static_cache(settings: Settings) -> AssetCache:
    """The compressed static files of the configured frontend (one cache per directory)."""
    return _static_cache(frontend_dir(settings) / "static")


def _send(request: Request, asset: Asset, cache_control: str) -> Response:
    """``asset`` in the best encoding the request accepts, or 304 when its ETag matches."""
    body, encoding = asset.encoded(request.headers.get("accept-encoding", ""))
    etag = f'"{asset.digest}{"-" + encoding if encoding else ""}"'
    headers = {"ETag": etag, "Cache-Control": cache_control, "Vary": "Accept-Encoding"}
    if encoding:
        headers["Content-Encoding"] = encoding
    matches = request.headers.get("if-none-match", "")
    if etag in {tag.strip().removeprefix("W/") for tag in matches.split(",")} or matches == "*":
        return Response(status_code=304, headers=headers)
    if request.method == "HEAD":
        headers["Content-Length"] = str(len(body))
        return Response(status_code=200, headers=headers, media_type=asset.media_type)
    return Response(body, headers=headers, media_type=asset.media_type)


def _stamp(path: Path) -> tuple[int, int] | None:
    try:
        stat = path.stat()
    except OSError:
        return None
    return (stat.st_mtime_ns, stat.st_size)


@dataclass(frozen=True)
class _Page:
    asset: Asset
    depends: tuple[tuple[Path, tuple[int, int] | None], ...]
    """The page file, the static files its text names or inlines, and the modules' directory
    (a module added or removed changes the import map), each with the stamp it had."""

    def current(self) -> bool:
        return all(_stamp(path) == stamp for path, stamp in self.depends)


_pages: dict[tuple, _Page] = {}
FEATURES_ELEMENT = "shimcast-features"
"""The id of the JSON block every page carries with ``GET /dashboard/features.json``'s answer
(prefetch.js and api.js read it instead of asking)."""


def _page(request: Request, settings: Settings, name: str) -> Response:
    """An HTML page with its static addresses versioned (static_files.versioned_html) and this
    server's features written into it; built once per version of the files it depends on (a
    request only compares their stamps)."""
    path = frontend_dir(settings) / name
    cache = static_cache(settings)
    available = features_of(request.app)
    key = (path, cache.root, json.dumps(available, sort_keys=True))
    page = _pages.get(key)
    if page is None or not page.current():
        stamp = _stamp(path)
        if stamp is None or not path.is_file():
            raise NotFound(f"page {name} is not installed")
        used: set[Path] = set()
        html = versioned_html(
            path.read_text(encoding="utf-8"),
            cache,
            used,
            data=json_script(FEATURES_ELEMENT, available),
        )
        depends = [(path, stamp), (cache.root / "js", _stamp(cache.root / "js"))]
        depends += [(p, cache.get(p).stamp) for p in sorted(used)]
        page = _Page(make_asset(html.encode(), path, stamp), tuple(depends))
        if len(_pages) > 64:
            _pages.clear()
        _pages[key] = page
    return _send(request, page.asset, REVALIDATE)


@router.get("/")
def fleet_page(request: Request, settings: SettingsDep) -> Response:
    return _page(request, settings, "index.html")


@router.get("/alerts")
def alerts_page(request: Request, settings: SettingsDep) -> Response:
    return _page(request, settings, "alerts.html")


@router.get("/jobs")
def jobs_page(request: Request, settings: SettingsDep) -> Response:
    return _page(request, settings, "jobs.html")


@router.get("/sources")
def sources_page(request: Request, settings: SettingsDep) -> Response:
    return _page(request, settings, "sources.html")


@router.get("/users")
def users_page(request: Request, settings: SettingsDep) -> Response:
    return _page(request, settings, "users.html")


@router.get("/heads/{serial}")
def head_page(request: Request, serial: str, settings: SettingsDep) -> Response:
    return _page(request, settings, "head.html")


@router.get("/heads/{serial}/axes/{axis}")
def axis_page(request: Request, serial: str, axis: str, settings: SettingsDep) -> Response:
    return _page(request, settings, "axis.html")


@router.api_route("/static/{relative:path}", methods=["GET", "HEAD"])
def static_file(request: Request, relative: str, settings: SettingsDep) -> Response:
    """A file under ``frontend/static``, compressed, with an ETag; immutable when asked for by
    its versioned address (``?v=<hash>``) or under ``vendor/`` (versions in the file names)."""
    cache = static_cache(settings)
    path = cache.resolve(relative)
    if path is None:
        raise NotFound(f"no static file {relative!r}")
    asset = cache.get(path)
    version = request.query_params.get(VERSION_PARAM)
    return _send(request, asset, cache.cache_control(relative, version, asset))


@router.get("/docs")
def swagger_ui(request: Request) -> HTMLResponse:
    return get_swagger_ui_html(
        openapi_url=request.app.openapi_url,
        title=f"{request.app.title} API",
        swagger_js_url="/vendor/docs/swagger-ui-bundle.js",
        swagger_css_url="/vendor/docs/swagger-ui.css",
        swagger_favicon_url="/vendor/docs/favicon.png",
    )


@router.get("/redoc")
def redoc(request: Request) -> HTMLResponse:
    return get_redoc_html(
        openapi_url=request.app.openapi_url,
        title=f"{request.app.title} API",
        redoc_js_url="/vendor/docs/redoc.standalone.js",
        redoc_favicon_url="/vendor/docs/favicon.png",
        with_google_fonts=False,
    )


@router.get("/vendor/docs/{name}")
def docs_asset(name: str) -> FileResponse:
    if name not in DOCS_ASSETS:
        raise NotFound(f"no documentation asset {name!r}")
    return FileResponse(
        DOCS_ASSETS_DIR / name,
        media_type=DOCS_ASSETS[name],
        headers={"Cache-Control": "public, max-age=86400"},
    )


@router.get("/dashboard/features.json")
def dashboard_features(request: Request) -> dict[str, bool]:
    """Which optional API parts this server has, so the pages never call an absent endpoint.
    Every page carries the same answer (``_page``), so the pages ask for it only when that is
    absent."""
    return features_of(request.app)


def features_of(app: FastAPI) -> dict[str, bool]:
    """The answer of ``GET /dashboard/features.json`` for ``app``."""
    # The OpenAPI document is built once and cached by FastAPI; it lists every public route.
    paths = app.openapi().get("paths", {})
    list_params = paths.get("/api/v1/heads", {}).get("get", {}).get("parameters", [])
    return {
        "alerts": "/api/v1/alerts" in paths,
        "alert_ack": "/api/v1/alerts/{alert_id}/ack" in paths,
        "alert_ack_many": "/api/v1/alerts/ack" in paths,
        "silences": "/api/v1/silences" in paths,
        "events": "/api/v1/events" in paths,
        "jobs": "/api/v1/jobs" in paths,
        "csv": any(p.get("name") == "format" for p in list_params),
        "reports": "/api/v1/heads/{serial}/report.pdf" in paths,
        # People (v1.2): local accounts, single sign-on where a provider is configured.
        "accounts": "/auth/login" in paths,
        "sso": getattr(app.state, "oidc", None) is not None,
        "users": "/api/v1/users" in paths,
        # Voiding a reading (v1.2): POST …/backlash/{id}/void and …/unvoid.
        "reading_void": any(
            p.startswith("/api/v1/heads/") and "/backlash/" in p and p.endswith("/void")
            for p in paths
        ),
    }
