"""Run Alembic migrations from code (the CLI, the tests and ``make run`` all go through here)."""

from pathlib import Path

from alembic import command
from alembic.config import Config

from shimcast.measurements.partitions import is_partition

REPO_ROOT = Path(__file__).resolve().parents[2]


def alembic_config(database_url: str) -> Config:
    config = Config(str(REPO_ROOT / "alembic.ini"))
    config.set_main_option("script_location", str(REPO_ROOT / "migrations"))
    config.attributes["database_url"] = database_url
    return config


def upgrade(database_url: str, revision: str = "head") -> None:
    command.upgrade(alembic_config(database_url), revision)


def include_name(name: str | None, type_: str, _parent_names) -> bool:
    """What Alembic compares: every table but the partitions of a partitioned table."""
    return not (type_ == "table" and name is not None and is_partition(name))
