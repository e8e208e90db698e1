"""POST /api/v1/calc/worm: the seed article's formulas, stateless and open to all."""

from typing import Annotated

from fastapi import APIRouter
from pydantic import Field

from shimcast.core.mechanics import WormCalculation, WormDrive, evaluate_worm
from shimcast.errors import Unprocessable
from shimcast.fleet.schemas import DriveIn
from shimcast.fleet.service import geometry_problems
from shimcast.schemas import BacklashDeg, FiniteFloat

router = APIRouter(prefix="/api/v1/calc", tags=["calc"])


class WormCalcIn(DriveIn):
    backlash_deg: BacklashDeg
    torque_nm: Annotated[FiniteFloat, Field(ge=0, le=1e7)] | None = None
    temperature_rise_k: Annotated[FiniteFloat, Field(ge=-200, le=500)] | None = None


@router.post("/worm")
def calc_worm(body: WormCalcIn) -> WormCalculation:
    given = body.model_dump(
        exclude_none=True, exclude={"backlash_deg", "torque_nm", "temperature_rise_k"}
    )
    drive = WormDrive(**given)
    problems = geometry_problems(drive)
    if problems:
        raise Unprocessable(problems)
    return evaluate_worm(drive, body.backlash_deg, body.torque_nm, body.temperature_rise_k)
