"""Schemathesis hooks for .ci/fuzz.py (loaded through SCHEMATHESIS_HOOKS).

Webhook and source URLs with a host name would make the server resolve that name at
registration, i.e. send DNS queries for invented names off this machine. The fuzzer keeps
scheme, port and path but points such URLs at 127.0.0.1 (IP literals are left alone): no
lookup, no traffic, and the fuzz server allows 127.0.0.0/8 for both with its delivery workers
and connectors switched off.
"""

import ipaddress
from urllib.parse import urlsplit, urlunsplit

import schemathesis


def _no_names(url: str) -> str:
    try:
        parts = urlsplit(url)
        host = parts.hostname
        port = parts.port
    except ValueError:
        return url
    if not host:
        return url
    try:
        ipaddress.ip_address(host)
        return url
    except ValueError:
        pass
    netloc = "127.0.0.1" + (f":{port}" if port else "")
    return urlunsplit((parts.scheme, netloc, parts.path, parts.query, parts.fragment))


URL_PATCH = "/api/v1/sources/{source_id}"


@schemathesis.hook
def before_call(ctx, case, **kwargs):
    body = case.body
    posts_url = case.operation.path in ("/api/v1/webhooks", "/api/v1/sources", URL_PATCH)
    if posts_url and isinstance(body, dict):
        url = body.get("url")
        if isinstance(url, str):
            body["url"] = _no_names(url)
