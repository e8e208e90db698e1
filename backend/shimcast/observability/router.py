"""GET /metrics: the Prometheus text exposition."""

from fastapi import APIRouter, Depends, Request, Response
from fastapi.concurrency import run_in_threadpool

from shimcast.auth.dependencies import require_scope
from shimcast.observability.metrics import exposition

router = APIRouter(tags=["meta"])


@router.get(
    "/metrics",
    dependencies=[Depends(require_scope("read"))],
    response_class=Response,
    responses={200: {"content": {"text/plain": {}}}},
)
async def metrics(request: Request) -> Response:
    """Every metric of every process (multiprocess mode) plus the outbox figures of the DB."""
    body, content_type = await run_in_threadpool(exposition, request.app.state.sessionmaker)
    return Response(body, media_type=content_type)
