"""The pytest-xdist load group of each test file (``tests/conftest.py`` marks the tests; a
module of its own so a test can import it: ``conftest`` names the nearest conftest module), and
the order the groups are handed out in."""

from pathlib import Path

TESTS = Path(__file__).resolve().parent

# The browser files in the second of two browser groups; every other browser file is in the
# first. Balanced by junit durations (c70aeef, -n 2): about 570 s each of 1,143 s.
BROWSER_GROUP_B = frozenset(
    {
        "test_workflow_ui.py",
        "test_fleet_pages.py",
        "test_sso_ui.py",
        "test_email_channel.py",
        "test_sources_ui.py",
    }
)

# The longest groups, longest first (``--durations=0`` of the whole suite, 1964c78, setup
# included): handed out first, so no worker starts a minute-long group when the others are
# nearly done (the longest group started last is the run's tail). ``make test`` passes
# ``--no-loadscope-reorder``, so xdist hands the groups out in collection order, which
# ``tests/conftest.py`` sorts by this list; the groups not named follow, most tests first
# (xdist's own order).
LONGEST_FIRST = (
    "browser-b",
    "browser-a",
    "api/test_cli.py",
    "unit/sim/test_wormset_replay.py",
    "api/test_fleet_paging.py",
    "api/test_fleet_backlash.py",
    "api/test_one_truth.py",
    "api/test_rolling_upgrade.py",
    "api/test_replicas.py",
    "unit/core/test_estimation_real_wear.py",
    "api/test_sites.py",
    "connectors/test_connect_cli.py",
    "api/test_memory_before_auth.py",
    "unit/core/test_wear_prior_fit.py",
    "api/test_slow_receivers.py",
    "connectors/test_opcua.py",
    "api/test_observability.py",
    "connectors/test_mtconnect.py",
    "api/test_write_conflicts.py",
    "api/test_idempotency.py",
)


def xdist_group_of(path: Path) -> str:
    """A browser file's group (one of two), else the file itself."""
    if path.parent.name != "browser":
        return str(path)
    return "browser-b" if path.name in BROWSER_GROUP_B else "browser-a"


def group_rank(group: str, n_tests: int) -> tuple[int, int]:
    """The sort key of a group: its place in ``LONGEST_FIRST``, else after them, most tests
    first."""
    name = group if group.startswith("browser-") else Path(group).relative_to(TESTS).as_posix()
    if name in LONGEST_FIRST:
        return (0, LONGEST_FIRST.index(name))
    return (1, -n_tests)
