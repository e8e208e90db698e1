"""The API's drive bodies and the axis columns are derived from the drive spec."""

import pytest
from pydantic import ValidationError

from shimcast.core.drive import DRIVE, DRIVE_FIELDS
from shimcast.fleet.models import Axis
from shimcast.fleet.schemas import DriveIn, DriveOut


def test_drive_in_bounds_are_the_specs():
    properties = DriveIn.model_json_schema()["properties"]
    assert list(properties) == list(DRIVE_FIELDS)
    for field in DRIVE:
        (number, _none) = properties[field.name]["anyOf"]
        if field.choices:
            assert number["enum"] == list(field.choices)
            continue
        assert (number["minimum"], number["maximum"]) == (field.minimum, field.maximum)
        assert field.doc in properties[field.name]["description"]


@pytest.mark.parametrize("field", [f for f in DRIVE if not f.choices], ids=lambda f: f.name)
def test_drive_in_refuses_what_the_mechanics_refuse(field):
    DriveIn(**{field.name: field.minimum})
    DriveIn(**{field.name: field.maximum})
    with pytest.raises(ValidationError):
        DriveIn(**{field.name: field.maximum * 2 + 1})
    with pytest.raises(ValidationError):
        DriveIn(**{field.name: field.minimum - max(abs(field.minimum) * 0.5, 1)})


def test_columns_and_drive_out_follow_the_spec():
    for field in DRIVE:
        column = Axis.__table__.c[field.name]
        assert column.nullable is field.optional, field.name
        assert column.default is None or column.default.arg == field.default, field.name
    assert [name for name in DriveOut.model_fields if name in DRIVE_FIELDS] == list(DRIVE_FIELDS)
