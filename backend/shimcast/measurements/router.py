"""/api/v1/heads/{serial}/axes/{axis}/…: backlash, current, positioning, adjustments."""

import time
from typing import Annotated

import numpy as np
from fastapi import APIRouter, Depends, Query, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError
from sqlalchemy.orm import Session

from shimcast import pipeline
from shimcast.auth.dependencies import require_scope
from shimcast.auth.principal import Principal
from shimcast.config import SettingsDep
from shimcast.core.iso230 import PositioningInputError, parse_positioning_csv
from shimcast.database import SessionDep
from shimcast.errors import Unprocessable, problem
from shimcast.fleet.dependencies import AxisDep
from shimcast.fleet.service import named_axes
from shimcast.guard import body_limit
from shimcast.measurements import service
from shimcast.measurements.bulk import (
    MAX_ABS_ANGLE_DEG,
    MAX_ABS_CURRENT_A,
    parse_columns,
    parse_current_batch,
)
from shimcast.measurements.models import BacklashMeasurement, PositioningRun, ShimAdjustment
from shimcast.measurements.schemas import (
    MAX_BACKLASH_ROWS,
    AdjustmentIn,
    AdjustmentOut,
    BacklashAccepted,
    BacklashBatch,
    BacklashIn,
    BacklashOut,
    CurrentAccepted,
    CurrentBatchDoc,
    CurrentSampleOut,
    CurrentSeries,
    EncoderSamplesAccepted,
    EncoderSamplesDoc,
    FleetBacklashBatch,
    PositioningIn,
    PositioningOut,
    VoidIn,
    signed_by,
)
from shimcast.measurements.service import BacklashGroup
from shimcast.schemas import Id, Page, PastTime

router = APIRouter(prefix="/api/v1/heads/{serial}/axes/{axis}", tags=["measurements"])

WindowDep = Annotated[service.ListWindow, Depends(service.ListWindow)]
read = [Depends(require_scope("read"))]
ingest = [Depends(require_scope("ingest"))]
maintain = [Depends(require_scope("maintain"))]


# Byte caps checked before the body is read, sized for each route's row limit with room for
# pretty-printed JSON (an ISO time, four numbers and a 128-character key fit in 400 bytes).
BACKLASH_BYTES_PER_ROW = 800
CURRENT_BYTES_PER_SAMPLE = 200
ENCODER_BYTES_PER_SAMPLE = 200
POSITIONING_BODY_LIMIT = 8 * 1024 * 1024
"""1,000 targets × 2 × 100 runs of deviations at ~20 characters each fit in 8 MiB."""


def current_body_limit(settings) -> int:
    return settings.max_current_samples_per_request * CURRENT_BYTES_PER_SAMPLE


@router.post("/backlash", status_code=201, dependencies=ingest)
@body_limit(MAX_BACKLASH_ROWS * BACKLASH_BYTES_PER_ROW)
def post_backlash(
    axis: AxisDep, body: BacklashBatch, session: SessionDep, settings: SettingsDep
) -> BacklashAccepted:
    """Readings of one axis. One above ``implausible_limit_factor`` × the axis's limit is a 422
    (nothing stored) unless the batch says ``"confirm_implausible": true``."""
    service.check_plausible(
        [BacklashGroup(axis, body.measurements)],
        settings.implausible_limit_factor,
        body.confirm_implausible,
    )
    return BacklashAccepted(**pipeline.add_backlash(session, axis, body.measurements)._asdict())


fleet_router = APIRouter(prefix="/api/v1/backlash", tags=["measurements"])


@fleet_router.post("", status_code=201)
@body_limit(MAX_BACKLASH_ROWS * BACKLASH_BYTES_PER_ROW)
def post_fleet_backlash(
    body: FleetBacklashBatch,
    session: SessionDep,
    settings: SettingsDep,
    key: Annotated[Principal, Depends(require_scope("ingest"))],
) -> BacklashAccepted:
    """Readings of many axes in one batch (a plant's campaign, a gateway's day): stored,
    estimated and judged in one transaction, as ``POST …/axes/{axis}/backlash`` does for one
    axis. A row naming a head or axis that does not exist is a 422 and nothing is stored."""
    rows = body.measurements
    axes = named_axes(session, rows, "measurements", key.sites)
    # Per axis: its rows, their spreads (none: single readings) and positions in the batch.
    parts: dict[tuple[str, str], tuple[list[BacklashIn], list[float | None], list[int]]] = {}
    for i, row in enumerate(rows):
        axis_rows, spreads, batch_index = parts.setdefault((row.serial, row.axis), ([], [], []))
        axis_rows.append(BacklashIn.model_validate(row.model_dump(exclude={"serial", "axis"})))
        spreads.append(None)
        batch_index.append(i)
    groups_list = [BacklashGroup(axes[key], *part) for key, part in parts.items()]
    service.check_plausible(
        groups_list, settings.implausible_limit_factor, body.confirm_implausible
    )
    return BacklashAccepted(**pipeline.add_backlash_groups(session, groups_list)._asdict())


@router.get("/backlash", dependencies=read)
def get_backlash(axis: AxisDep, session: SessionDep, window: WindowDep) -> Page[BacklashOut]:
    return service.page(session, BacklashMeasurement, axis, window)


RowId = Id  # the tables' integer ids: larger ones are a 422, not a database error
MaintainKey = Annotated[Principal, Depends(require_scope("maintain"))]


@router.post("/backlash/{reading_id}/void")
def void_reading(
    axis: AxisDep, reading_id: RowId, body: VoidIn, session: SessionDep, key: MaintainKey
) -> BacklashOut:
    """Void a reading entered by mistake: it stays stored and listed (``void: true`` with the
    reason, who and when), audited, and the axis is re-estimated without it. 409 if void."""
    return pipeline.set_void(
        session, axis, "reading", reading_id, void=True, by=key.who, reason=body.reason
    )


@router.post("/backlash/{reading_id}/unvoid")
def unvoid_reading(
    axis: AxisDep, reading_id: RowId, session: SessionDep, key: MaintainKey
) -> BacklashOut:
    """Take a void back: the reading counts again (409 if it is not void, or if another reading
    has since taken its time and method or its key)."""
    return pipeline.set_void(session, axis, "reading", reading_id, void=False, by=key.who)


def _ingest_current(session: Session, axis, raw: bytes, settings) -> CurrentAccepted:
    batch = parse_current_batch(
        raw, max_samples=settings.max_current_samples_per_request, now_s=time.time()
    )
    accepted = pipeline.add_current(session, axis, batch)
    return CurrentAccepted(accepted=accepted, duplicates=len(batch) - accepted)


@router.post(
    "/current",
    status_code=201,
    dependencies=ingest,
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {"schema": CurrentBatchDoc.model_json_schema(by_alias=True)}
            },
        }
    },
)
@body_limit(current_body_limit)
async def post_current(
    axis: AxisDep, request: Request, session: SessionDep, settings: SettingsDep
) -> CurrentAccepted:
    """Columnar motor-current samples; parsed and written on the bulk path (see ``bulk``)."""
    raw = await request.body()
    return await run_in_threadpool(_ingest_current, session, axis, raw, settings)


@router.get("/current", dependencies=read)
def get_current(axis: AxisDep, session: SessionDep, window: WindowDep) -> Page[CurrentSampleOut]:
    """Stored samples as a list, newest first, like every list of the contract."""
    return service.current_page(session, axis, window)


@router.get("/current/series", dependencies=read)
def get_current_series(
    axis: AxisDep,
    session: SessionDep,
    since: Annotated[PastTime | None, Query()] = None,
    until: Annotated[PastTime | None, Query()] = None,
    max_points: Annotated[int, Query(ge=10, le=100_000)] = 5000,
) -> CurrentSeries:
    """The same samples columnar and oldest first for plotting, thinned to ``max_points``."""
    return CurrentSeries(**service.current_series(session, axis, since, until, max_points))


@router.post("/positioning", status_code=201, dependencies=ingest)
@body_limit(POSITIONING_BODY_LIMIT)
def post_positioning(axis: AxisDep, body: PositioningIn, session: SessionDep) -> PositioningOut:
    return PositioningOut.model_validate(pipeline.add_positioning(session, axis, body))


MAX_CSV_BYTES = 5_000_000


@router.post(
    "/positioning/csv",
    status_code=201,
    dependencies=ingest,
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {"text/csv": {"schema": {"type": "string"}}},
            "description": "Rows `target,run,direction,deviation` (degrees); header optional.",
        }
    },
)
@body_limit(MAX_CSV_BYTES)
async def post_positioning_csv(
    axis: AxisDep,
    request: Request,
    session: SessionDep,
    measured_at: Annotated[PastTime, Query()],
    temperature_c: Annotated[float | None, Query(ge=-40, le=150, allow_inf_nan=False)] = None,
) -> PositioningOut:
    """The same evaluation from the CSV export of calibrator software."""
    raw = await request.body()  # at most MAX_CSV_BYTES: the guard cut off anything longer
    try:
        targets, forward, backward = parse_positioning_csv(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise Unprocessable([problem(["body"], "not UTF-8 text", "csv")]) from None
    except PositioningInputError as error:
        loc = ["body", "csv"] if error.line is None else ["body", "csv", error.line]
        raise Unprocessable([problem(loc, error.message, "csv")]) from None
    try:
        body = PositioningIn(
            measured_at=measured_at,
            temperature_c=temperature_c,
            targets_deg=targets.tolist(),
            forward=forward.tolist(),
            backward=backward.tolist(),
        )
    except ValidationError as error:  # the CSV parsed, but breaks the run's limits
        problems = [
            problem(["body", "csv", *e["loc"]], e["msg"]) for e in error.errors(include_url=False)
        ]
        raise Unprocessable(problems) from None
    return await run_in_threadpool(post_positioning, axis, body, session)


MAX_ENCODER_SAMPLES = 500_000
ENCODER_BOUNDS = {
    "commanded_deg": MAX_ABS_ANGLE_DEG,
    "actual_deg": MAX_ABS_ANGLE_DEG,
    "motor_deg": MAX_ABS_ANGLE_DEG * 1000,
    "current_a": MAX_ABS_CURRENT_A,
}


def _ingest_encoder_samples(session, axis, raw, detector_options):
    columns = parse_columns(
        raw,
        ENCODER_BOUNDS,
        required=("commanded_deg", "actual_deg", "motor_deg"),
        max_samples=MAX_ENCODER_SAMPLES,
        now_s=time.time(),
    )
    repeated = np.diff(columns["t"]) <= 0
    if repeated.any():
        index = int(np.argmax(repeated)) + 1
        raise Unprocessable([problem(["body", "t", index], "times must increase")])
    given = [name for name, value in detector_options.items() if value is not None]
    if given and len(given) < 2:
        missing = ({"stiffness_nm_per_deg", "torque_per_amp_nm"} - set(given)).pop()
        raise Unprocessable([problem(["query", missing], "give both wind-up constants")])
    if given and "current_a" not in columns:
        msg = "the wind-up correction needs the motor current"
        raise Unprocessable([problem(["body", "current_a"], msg)])
    return pipeline.add_reversal_readings(session, axis, columns, detector_options)


@router.post(
    "/positioning/samples",
    status_code=201,
    dependencies=ingest,
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {"application/json": {"schema": EncoderSamplesDoc.model_json_schema()}},
        }
    },
)
@body_limit(MAX_ENCODER_SAMPLES * ENCODER_BYTES_PER_SAMPLE)
async def post_encoder_samples(
    axis: AxisDep,
    request: Request,
    session: SessionDep,
    stiffness_nm_per_deg: Annotated[float | None, Query(gt=0, allow_inf_nan=False)] = None,
    torque_per_amp_nm: Annotated[float | None, Query(gt=0, allow_inf_nan=False)] = None,
) -> EncoderSamplesAccepted:
    """Dual-encoder samples in routine motion: reversals become ``reversal_probe`` readings.

    With ``stiffness_nm_per_deg`` and ``torque_per_amp_nm`` (and ``current_a``) the elastic
    wind-up is subtracted; without them a reading is the lost motion (backlash + wind-up)."""
    raw = await request.body()
    options = {
        "stiffness_nm_per_deg": stiffness_nm_per_deg,
        "torque_per_amp_nm": torque_per_amp_nm,
    }
    result = await run_in_threadpool(_ingest_encoder_samples, session, axis, raw, options)
    return EncoderSamplesAccepted(**result)


@router.get("/positioning", dependencies=read)
def get_positioning_runs(
    axis: AxisDep, session: SessionDep, window: WindowDep
) -> Page[PositioningOut]:
    return service.page(session, PositioningRun, axis, window)


@router.post("/adjustments", status_code=201)
def post_adjustment(
    axis: AxisDep,
    body: AdjustmentIn,
    session: SessionDep,
    key: Annotated[Principal, Depends(require_scope("adjust"))],
) -> AdjustmentOut:
    """Record a shim adjustment; a signed-in person is recorded as its technician."""
    return AdjustmentOut.model_validate(
        pipeline.add_adjustment(session, axis, signed_by(body, key.user_login))
    )


@router.post("/adjustments/{adjustment_id}/void")
def void_adjustment(
    axis: AxisDep, adjustment_id: RowId, body: VoidIn, session: SessionDep, key: MaintainKey
) -> AdjustmentOut:
    """Void an adjustment entered by mistake: kept and listed, its shim change leaves the shim
    now in the worm, and the axis is re-estimated without it."""
    return pipeline.set_void(
        session, axis, "adjustment", adjustment_id, void=True, by=key.who, reason=body.reason
    )


@router.post("/adjustments/{adjustment_id}/unvoid")
def unvoid_adjustment(
    axis: AxisDep, adjustment_id: RowId, session: SessionDep, key: MaintainKey
) -> AdjustmentOut:
    return pipeline.set_void(session, axis, "adjustment", adjustment_id, void=False, by=key.who)


@router.get("/adjustments", dependencies=read)
def get_adjustments(axis: AxisDep, session: SessionDep, window: WindowDep) -> Page[AdjustmentOut]:
    return service.page(session, ShimAdjustment, axis, window)
