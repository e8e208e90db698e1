"""A source's URL is checked again when the connector connects, on the address it connects to:
a source registered while its network was allowed (or a name that resolved elsewhere then) is
not polled once the address is no longer allowed; the agent sees no request."""

from connector_helpers import (  # noqa: F401 (fixtures are found by name)
    Driver,
    agent,
    create_source,
    devices_xml,
    drive,
    drive_loop,
    settings,
    status,
)

from shimcast.netguard import REFUSED


def _driver_without_allowance(app, source_id, drive_loop) -> Driver:
    """A worker of a process whose SHIMCAST_SOURCE_ALLOWED_NETWORKS no longer lists 127/8."""
    restricted = app.state.settings.model_copy(update={"source_allowed_networks": []})
    original, app.state.settings = app.state.settings, restricted
    try:
        return Driver(app, source_id, drive_loop)
    finally:
        app.state.settings = original


def test_mtconnect_refused_at_connection(app, client, auth, head, agent, drive_loop):
    source = create_source(client, auth, agent.url)
    driver = _driver_without_allowance(app, source["id"], drive_loop)
    try:
        assert driver.step() > 0.0  # backs off, like any unreachable machine
    finally:
        driver.close()
    state = status(client, auth, source["id"])
    assert state["state"] == "unreachable"
    assert REFUSED in state["last_error"]
    assert agent.requests == 0


def test_opcua_refused_at_connection(app, client, auth, head, drive_loop):
    # Nothing listens on port 9: allowed, the error would be a refused connection instead.
    axes = {"A": {"angle": "ns=2;s=a", "load": "ns=2;s=l"}}
    source = create_source(client, auth, "opc.tcp://127.0.0.1:9/", axes=axes)
    driver = _driver_without_allowance(app, source["id"], drive_loop)
    try:
        assert driver.step() > 0.0
    finally:
        driver.close()
    state = status(client, auth, source["id"])
    assert state["state"] == "unreachable"
    assert REFUSED in state["last_error"]


def test_opcua_allowed_address_is_tried(app, client, auth, head, drive, drive_loop):
    axes = {"A": {"angle": "ns=2;s=a", "load": "ns=2;s=l"}}
    source = create_source(client, auth, "opc.tcp://127.0.0.1:9/", axes=axes)
    driver = drive(source["id"])
    assert driver.step() > 0.0
    state = status(client, auth, source["id"])
    assert state["state"] == "unreachable"
    assert REFUSED not in state["last_error"]
