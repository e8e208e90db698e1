"""Pure ASGI middleware: a request id on every request and its latency by route template.

The id comes from the client's ``X-Request-ID`` when it is a sane token (at most 128 of
``A–Z a–z 0–9 . _ -``), else a new UUID; it is echoed in the response's ``X-Request-ID`` and
carried by every log line written while the request runs (a context variable, which anyio
copies into the thread that runs a sync route). Pure ASGI rather than ``BaseHTTPMiddleware``
so that streamed responses (SSE) pass through untouched.
"""

import logging
import re
import time
import uuid
from contextvars import ContextVar

from shimcast.observability.metrics import REQUEST_SECONDS

REQUEST_ID_HEADER = b"x-request-id"
_SANE_ID = re.compile(rb"^[A-Za-z0-9._-]{1,128}$")

request_id_var: ContextVar[str | None] = ContextVar("request_id", default=None)
access_log = logging.getLogger("shimcast.access")


def incoming_request_id(headers) -> str:
    for name, value in headers:
        if name == REQUEST_ID_HEADER and _SANE_ID.match(value):
            return value.decode()
    return uuid.uuid4().hex


def route_template(scope) -> str:
    """The matched route's path template (``/api/v1/heads/{serial}``); never the raw path, which
    would give every head its own time series."""
    route = scope.get("route")
    path = getattr(route, "path", None)
    if path is not None:
        return path
    return "unmatched"


class RequestContextMiddleware:
    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        request_id = incoming_request_id(scope.get("headers", ()))
        token = request_id_var.set(request_id)
        started = time.perf_counter()
        status = 500

        async def send_with_id(message):
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                headers = [h for h in message.get("headers", []) if h[0] != REQUEST_ID_HEADER]
                headers.append((REQUEST_ID_HEADER, request_id.encode()))
                message = {**message, "headers": headers}
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            elapsed_s = time.perf_counter() - started
            route = route_template(scope)
            REQUEST_SECONDS.labels(scope["method"], route, str(status)).observe(elapsed_s)
            access_log.info(
                "%s %s %d",
                scope["method"],
                scope.get("path", ""),
                status,
                extra={
                    "method": scope["method"],
                    "path": scope.get("path", ""),
                    "route": route,
                    "status": status,
                    "duration_ms": round(elapsed_s * 1000.0, 2),
                },
            )
            request_id_var.reset(token)
