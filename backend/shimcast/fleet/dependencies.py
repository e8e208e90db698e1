"""``AxisDep``: the axis named by the path, resolved before the body is validated.

FastAPI solves dependencies before it validates the body, so an unknown head or axis is a 404
even when the body is bad too, as the contract asks (an axis the head does not have is a 404,
not a 422).
"""

from typing import Annotated

from fastapi import Depends

from shimcast.database import SessionDep
from shimcast.fleet.models import Axis
from shimcast.fleet.service import get_axis


def axis_from_path(serial: str, axis: str, session: SessionDep) -> Axis:
    return get_axis(session, serial, axis)


AxisDep = Annotated[Axis, Depends(axis_from_path)]
