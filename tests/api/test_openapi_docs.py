"""/docs and /redoc need no internet; OpenAPI names each route's scope; error hints."""

import re
from pathlib import Path

import pytest


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_docs_pages_load_only_local_assets(client, page):
    response = client.get(page)
    assert response.status_code == 200
    urls = re.findall(r"""(?:src|href|url)\s*[=:]\s*['"]([^'"]+)['"]""", response.text)
    assert urls, response.text
    for url in urls:
        assert url.startswith("/"), f"{page} loads {url} from elsewhere"
        assert client.get(url).status_code == 200, url


def test_docs_assets_are_the_package_files(client):
    js = client.get("/vendor/docs/swagger-ui-bundle.js")
    assert js.status_code == 200 and js.headers["content-type"].startswith("text/javascript")
    assert b"SwaggerUIBundle" in js.content[:2000]
    assert client.get("/vendor/docs/../config.py").status_code == 404
    assert client.get("/vendor/docs/nothing.js").status_code == 404


def test_every_route_states_its_scope(client):
    spec = client.get("/openapi.json").json()
    assert spec["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"
    scopes = {}
    for path, operations in spec["paths"].items():
        for method, operation in operations.items():
            needs = [s.get("bearer") for s in operation.get("security", [])]
            scopes[f"{method.upper()} {path}"] = needs
    assert scopes["POST /api/v1/heads/{serial}/axes/{axis}/jobs"] == [["maintain"]]
    assert scopes["POST /api/v1/heads/{serial}/axes/{axis}/backlash"] == [["ingest"]]
    assert scopes["GET /api/v1/jobs"] == [["read"]]
    assert scopes["POST /api/v1/heads"] == [["admin"]]
    assert scopes["POST /api/v1/calc/worm"] == []
    axis = next(
        p
        for p in spec["paths"]["/api/v1/heads/{serial}/axes/{axis}"]["get"]["parameters"]
        if p["name"] == "axis"
    )
    assert axis["schema"]["enum"] == ["A", "C"]


def test_a_key_without_bearer_says_how_to_send_it(client, keys, head):
    raw = keys["read"]
    response = client.get("/api/v1/heads", headers={"Authorization": raw})
    assert response.status_code == 401
    assert "Authorization: Bearer <key>" in response.json()["detail"]
    assert (
        client.get("/api/v1/heads", headers={"Authorization": f"Bearer {raw}"}).status_code == 200
    )
    assert "Bearer" in client.get("/api/v1/heads").json()["detail"]


def test_an_axis_the_head_lacks_is_still_a_404(client, auth, head):
    assert client.get("/api/v1/heads/DSH-0001/axes/B", headers=auth["read"]).status_code == 404


def test_backlash_in_arcseconds_gets_a_hint(client, auth, head):
    body = {
        "measurements": [
            {
                "measured_at": "2026-01-05T08:00:00Z",
                "backlash_deg": 18.4,
                "method": "dial_indicator",
            }
        ]
    }
    response = client.post(
        "/api/v1/heads/DSH-0001/axes/A/backlash", json=body, headers=auth["ingest"]
    )
    assert response.status_code == 422
    error = response.json()["detail"][0]
    assert error["loc"] == ["body", "measurements", 0, "backlash_deg"]
    assert "looks like arc-seconds" in error["msg"] and "0.00511111" in error["msg"]


def test_an_unknown_column_lists_the_allowed_ones(client, auth, head):
    response = client.post(
        "/api/v1/heads/DSH-0001/axes/A/current",
        json={"t": [1.7e9], "current_a": [1.0], "curent": [2.0]},
        headers=auth["ingest"],
    )
    assert response.status_code == 422
    error = response.json()["detail"][0]
    assert error["loc"][-1] == "curent"
    assert "current_a" in error["msg"] and "position_deg" in error["msg"]


README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_scope_table_is_the_apps(client):
    """Every route with its scope in the README, as OpenAPI states it; no route left out."""
    documented = dict(re.findall(r"^\| `(\w+ /\S+)` \| (\w+) \|$", README.read_text(), re.M))
    spec = client.get("/openapi.json").json()
    actual = {}
    for path, operations in spec["paths"].items():
        for method, operation in operations.items():
            needs = [s.get("bearer") for s in operation.get("security", [])]
            actual[f"{method.upper()} {path}"] = needs[0][0] if needs and needs[0] else "none"
    assert documented == actual
