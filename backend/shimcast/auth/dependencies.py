"""``require_scope``: the FastAPI dependency every route declares.

The scope is declared through ``Security`` so OpenAPI lists it in each operation's ``security``
(OpenAPI 3.1 allows role names for bearer schemes). Ranked scopes: ``auth.service.grants``.
"""

from collections.abc import Callable

from fastapi import Request, Security
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer, SecurityScopes
from sqlalchemy.orm import Session

from shimcast.auth.models import ApiKey
from shimcast.auth.service import find_key, grants
from shimcast.database import SessionDep
from shimcast.errors import Forbidden, Unauthorized

bearer = HTTPBearer(
    auto_error=False,
    scheme_name="bearer",
    description="`Authorization: Bearer <key>`; keys come from `shimcast keys create`.",
)
READ_CREDENTIALS = Security(bearer, scopes=["read"])
"""The bearer credentials of a route that checks the read scope itself (a stream, a calendar
feed); declared with the scope so OpenAPI names it."""
HOW_TO_SEND = "send the key as 'Authorization: Bearer <key>'"


def authorise(request: Request, raw_key: str | None, scope: str, session: Session) -> ApiKey | None:
    """The key of the request if it grants ``scope``; None for public read. 401/403 otherwise."""
    if raw_key is None:
        if scope == "read" and request.app.state.settings.public_read:
            return None
        header = request.headers.get("authorization")
        detail = "missing API key; " + HOW_TO_SEND
        if header:  # a key without the scheme, or another scheme: say how it is sent
            detail = "the Authorization header is not a bearer token; " + HOW_TO_SEND
        raise Unauthorized(detail)
    key = find_key(session, raw_key)
    if key is None:
        raise Unauthorized("unknown API key")
    if not grants(key.scope, scope):
        raise Forbidden(f"this key's scope {key.scope!r} lacks {scope!r}")
    return key


def _checked(
    request: Request,
    security_scopes: SecurityScopes,
    session: SessionDep,
    credentials: HTTPAuthorizationCredentials | None = Security(bearer),
) -> ApiKey | None:
    (scope,) = security_scopes.scopes
    raw_key = credentials.credentials if credentials is not None else None
    return authorise(request, raw_key, scope, session)


def require_scope(scope: str) -> Callable[..., ApiKey | None]:
    """A dependency granting ``scope``: ``Depends(require_scope("maintain"))``."""

    def dependency(key: ApiKey | None = Security(_checked, scopes=[scope])) -> ApiKey | None:
        return key

    dependency.__name__ = f"require_{scope}"
    return dependency
