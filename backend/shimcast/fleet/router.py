"""/api/v1/heads: the fleet."""

from typing import Annotated

from fastapi import APIRouter, Depends, Query

from shimcast import pipeline
from shimcast.auth.dependencies import require_scope
from shimcast.config import SettingsDep
from shimcast.database import SessionDep
from shimcast.fleet import service
from shimcast.fleet.dependencies import AxisDep, SerialPath
from shimcast.fleet.schemas import (
    AxisOut,
    AxisStatus,
    DriveIn,
    HeadCreate,
    HeadOut,
    HeadPatch,
)
from shimcast.schemas import Offset, Page

router = APIRouter(prefix="/api/v1/heads", tags=["fleet"])

Limit = Annotated[int, Query(ge=1, le=5000)]


@router.post("", status_code=201, dependencies=[Depends(require_scope("admin"))])
def create_head(body: HeadCreate, session: SessionDep, settings: SettingsDep) -> HeadOut:
    head = service.create_head(session, body)
    return service.head_view(session, head, settings)


@router.get("", dependencies=[Depends(require_scope("read"))])
def list_heads(
    session: SessionDep,
    settings: SettingsDep,
    site: str | None = None,
    status: AxisStatus | None = None,
    stale: Annotated[
        bool | None, Query(description="Only heads with (true) or without (false) a stale axis.")
    ] = None,
    q: Annotated[str | None, Query(max_length=100)] = None,
    limit: Limit = 100,
    offset: Offset = 0,
) -> Page[HeadOut]:
    return service.list_heads(
        session,
        site=site,
        status_filter=status,
        stale=stale,
        q=q,
        limit=limit,
        offset=offset,
        settings=settings,
    )


@router.get("/{serial}", dependencies=[Depends(require_scope("read"))])
def get_head(serial: SerialPath, session: SessionDep, settings: SettingsDep) -> HeadOut:
    return service.head_view(session, service.get_head(session, serial), settings)


@router.patch("/{serial}", dependencies=[Depends(require_scope("admin"))])
def patch_head(
    serial: SerialPath, body: HeadPatch, session: SessionDep, settings: SettingsDep
) -> HeadOut:
    return service.head_view(session, service.patch_head(session, serial, body), settings)


@router.get("/{serial}/axes/{axis}", dependencies=[Depends(require_scope("read"))])
def get_axis(axis: AxisDep, session: SessionDep, settings: SettingsDep) -> AxisOut:
    return service.axis_view(session, axis, settings)


@router.put("/{serial}/axes/{axis}/drive", dependencies=[Depends(require_scope("maintain"))])
def replace_drive(
    axis: AxisDep, body: DriveIn, session: SessionDep, settings: SettingsDep
) -> AxisOut:
    return service.axis_view(session, pipeline.replace_drive(session, axis, body), settings)
