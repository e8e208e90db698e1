"""Single sign-on against a real OpenID Provider: npm's ``oidc-provider`` (OpenID Certified) run
by Node from ``tests/oidc/provider.mjs``, configured here with two clients, two people and
their groups. The browser's part (following redirects, posting the provider's form) is done by
an HTTP client with a cookie jar; the dashboard's part by the app's test client."""

import base64
import json
from urllib.parse import urlsplit

import httpx
import pytest
from factories import create_head, create_user
from fastapi.testclient import TestClient
from joserfc import jwt
from oidc_helpers import SECRET, RunningProvider, private_key, require_provider
from sqlalchemy import select

from shimcast.auth.models import User, WebSession
from shimcast.auth.oidc import LEEWAY_S, Provider, SignInRefused
from shimcast.auth.users import find_user
from shimcast.config import Settings
from shimcast.main import create_app

APP_BASE = "http://testserver"
require_provider()


@pytest.fixture(scope="module")
def idp(tmp_path_factory):
    """One provider for the module (a Node process and a 2048-bit key cost about a second a
    test): the tests only sign in through it, each with a cookie jar of its own, so none sees
    another's session; the rotation test restarts a provider of its own (``own_idp``)."""
    provider = RunningProvider(tmp_path_factory.mktemp("idp"), APP_BASE)
    provider.start(private_key("first"))
    yield provider
    provider.stop()


@pytest.fixture
def own_idp(tmp_path):
    """A provider for one test that changes it (restarts it with other keys)."""
    provider = RunningProvider(tmp_path, APP_BASE)
    provider.start(private_key("first"))
    yield provider
    provider.stop()


def sso_settings(db_url: str, idp: RunningProvider, **overrides) -> Settings:
    return Settings(
        database_url=db_url,
        public_base_url=APP_BASE,
        oidc_issuer=idp.issuer,
        oidc_client_id="shimcast",
        oidc_client_secret=SECRET,
        oidc_scopes="openid profile email groups",
        **overrides,
    )


@pytest.fixture
def sso_app(db_url, idp):
    app = create_app(sso_settings(db_url, idp))
    yield app
    app.state.engine.dispose()


def through_provider(client: TestClient, login: str) -> httpx.Response:
    """/auth/login → the provider (its form posted as ``login``) → /auth/callback: the app's
    answer to the callback."""
    start = client.get("/auth/login", follow_redirects=False)
    assert start.status_code == 302, start.text
    url = start.headers["location"]
    with httpx.Client() as browser:
        answer = browser.get(url, follow_redirects=True)
        assert answer.status_code == 200 and "<form" in answer.text, answer.text
        url = str(answer.url)
        answer = browser.post(url, data={"login": login})
        while answer.is_redirect:
            url = str(httpx.URL(url).join(answer.headers["location"]))
            if url.startswith(APP_BASE):
                break
            answer = browser.get(url)
    assert url.startswith(f"{APP_BASE}/auth/callback?"), (url, answer.text)
    parts = urlsplit(url)
    return client.get(f"{parts.path}?{parts.query}", follow_redirects=False)


def claims_of(id_token: str) -> dict:
    payload = id_token.split(".")[1]
    return json.loads(base64.urlsafe_b64decode(payload + "=" * (-len(payload) % 4)))


def test_sign_in_through_the_provider_takes_the_role_from_the_groups(sso_app):
    with TestClient(sso_app, base_url=APP_BASE) as client:
        done = through_provider(client, "erika")
        assert done.status_code == 302 and done.headers["location"] == f"{APP_BASE}/"
        me = client.get("/auth/me").json()
        assert (me["kind"], me["login"], me["role"], me["display_name"]) == (
            "user",
            "erika",
            "engineer",
            "Erika Engineer",
        )
        drive = {"shim_thickness_mm": 3.5}
        csrf = {"X-CSRF-Token": me["csrf_token"]}
        # An engineer may write; without the CSRF token the same write is refused.
        heads = client.get("/api/v1/heads").status_code
        assert heads == 200
        assert client.put("/api/v1/heads/NONE/axes/A/drive", json=drive).status_code == 403
        assert (
            client.put("/api/v1/heads/NONE/axes/A/drive", json=drive, headers=csrf).status_code
            == 404
        )
        out = client.post("/auth/logout", headers=csrf).json()
        end = out["end_session_url"]
        assert end.startswith(f"{sso_app.state.settings.oidc_issuer}/session/end")
        assert "id_token_hint=" in end and "post_logout_redirect_uri=" in end
        assert client.get("/api/v1/heads").status_code == 401
    with sso_app.state.sessionmaker() as session:
        user = session.scalar(select(User).where(User.login == "erika"))
        assert user.oidc_subject == f"{sso_app.state.settings.oidc_issuer} erika"
        assert user.password_hash is None


def test_no_mapped_group_is_a_viewer_never_more(sso_app):
    with TestClient(sso_app, base_url=APP_BASE) as client:
        assert through_provider(client, "tom").status_code == 302
        assert client.get("/auth/me").json()["role"] == "viewer"


def test_no_mapped_group_may_be_refused(db_url, idp):
    app = create_app(sso_settings(db_url, idp, oidc_missing_role="refuse"))
    with TestClient(app, base_url=APP_BASE) as client:
        refused = through_provider(client, "tom")
        assert refused.status_code == 400 and "no Shimcast role" in refused.text
        assert refused.headers["content-type"].startswith("text/plain")
        assert "shimcast_session" not in client.cookies
    app.state.engine.dispose()


def test_a_wrong_state_is_a_400_with_a_plain_message(sso_app):
    with TestClient(sso_app, base_url=APP_BASE) as client:
        client.get("/auth/login", follow_redirects=False)
        wrong = client.get("/auth/callback?state=forged&code=anything", follow_redirects=False)
        assert wrong.status_code == 400 and "state does not match" in wrong.text
        client.cookies.clear()
        none = client.get("/auth/callback?state=forged&code=anything", follow_redirects=False)
        assert none.status_code == 400
        assert "shimcast_session" not in client.cookies


def _signed_in_token(app) -> str:
    with TestClient(app, base_url=APP_BASE) as client:
        assert through_provider(client, "erika").status_code == 302
    with app.state.sessionmaker() as session:
        return session.scalars(select(WebSession.id_token)).one()


def test_id_tokens_that_must_be_refused(sso_app, idp):
    token = _signed_in_token(sso_app)
    claims = claims_of(token)
    provider = Provider(sso_app.state.settings)
    assert provider.verify(token, claims["nonce"])["sub"] == "erika"  # the control
    refusals = {
        "wrong nonce": lambda: provider.verify(token, "another-nonce"),
        "expired": lambda: provider.verify(
            token, claims["nonce"], now=claims["exp"] + LEEWAY_S + 1
        ),
        "wrong audience": lambda: Provider(
            sso_app.state.settings.model_copy(update={"oidc_client_id": "other-app"})
        ).verify(token, claims["nonce"]),
        "key not in the JWKS": lambda: provider.verify(
            jwt.encode({"alg": "RS256", "kid": "rogue"}, claims, private_key("rogue")),
            claims["nonce"],
        ),
        "tampered payload": lambda: provider.verify(
            ".".join(
                [
                    token.split(".")[0],
                    base64.urlsafe_b64encode(json.dumps({**claims, "sub": "tom"}).encode())
                    .decode()
                    .rstrip("="),
                    token.split(".")[2],
                ]
            ),
            claims["nonce"],
        ),
    }
    for what, check in refusals.items():
        with pytest.raises(SignInRefused):
            check()
            pytest.fail(f"{what}: accepted")


def test_a_rotated_signing_key_is_fetched_again(db_url, own_idp):
    app = create_app(sso_settings(db_url, own_idp))
    _signed_in_token(app)  # the app now keeps the first key set
    own_idp.restart(private_key("second"))
    with TestClient(app, base_url=APP_BASE) as client:
        assert through_provider(client, "erika").status_code == 302
        assert client.get("/auth/me").json()["role"] == "engineer"
    app.state.engine.dispose()


SITE_MAP = {"site-turin": "Turin", "site-augsburg": "Augsburg", "shimcast-engineers": "*"}


def sites_app(db_url, idp, site_map=SITE_MAP, **overrides):
    """An app mapping groups to sites, with a head at Turin and one at Augsburg."""
    app = create_app(sso_settings(db_url, idp, oidc_site_map=site_map, **overrides))
    with app.state.sessionmaker() as session:
        create_head(session, "DSH-TUR", site="Turin")
        create_head(session, "DSH-AUG", site="Augsburg")
    return app


def heads_seen(client: TestClient) -> set[str]:
    return {head["serial"] for head in client.get("/api/v1/heads").json()["items"]}


def test_site_groups_give_a_first_time_person_their_sites_only(db_url, idp):
    app = sites_app(db_url, idp)
    with TestClient(app, base_url=APP_BASE) as client:
        assert through_provider(client, "carla").status_code == 302
        me = client.get("/auth/me").json()
        assert (me["role"], me["sites"]) == ("technician", ["Turin"])
        assert heads_seen(client) == {"DSH-TUR"}
        assert client.get("/api/v1/heads/DSH-AUG").status_code == 404
    with TestClient(app, base_url=APP_BASE) as client:  # a group mapped to '*': every site
        assert through_provider(client, "erika").status_code == 302
        assert client.get("/auth/me").json()["sites"] == []
        assert heads_seen(client) == {"DSH-TUR", "DSH-AUG"}
    app.state.engine.dispose()


def test_the_sites_follow_the_groups_at_every_sign_in(db_url, idp):
    app = sites_app(db_url, idp)
    with TestClient(app, base_url=APP_BASE) as client:
        assert through_provider(client, "carla").status_code == 302
    with app.state.sessionmaker() as session:  # stale sites from an earlier map
        find_user(session, "carla").sites = ["Augsburg"]
        session.commit()
    with TestClient(app, base_url=APP_BASE) as client:
        assert through_provider(client, "carla").status_code == 302
        assert client.get("/auth/me").json()["sites"] == ["Turin"]
        assert heads_seen(client) == {"DSH-TUR"}
    app.state.engine.dispose()


def test_no_site_group_is_refused_never_every_site(db_url, idp):
    app = sites_app(db_url, idp)  # oidc_unmapped_sites unset: refuse, as a site map is set
    assert app.state.settings.oidc_unmapped_sites_policy == "refuse"
    with TestClient(app, base_url=APP_BASE) as client:
        refused = through_provider(client, "tom")
        assert refused.status_code == 403 and "no Shimcast site" in refused.text
        assert refused.headers["content-type"].startswith("text/plain")
        assert "shimcast_session" not in client.cookies
    with app.state.sessionmaker() as session:
        assert find_user(session, "tom") is None
    app.state.engine.dispose()


def test_a_person_whose_sites_came_from_groups_is_refused_once_they_are_gone(db_url, idp):
    app = sites_app(db_url, idp)
    with TestClient(app, base_url=APP_BASE) as client:
        assert through_provider(client, "carla").status_code == 302
    app.state.engine.dispose()
    # The provider no longer puts carla's site group in the map (as if she left the group).
    app = create_app(sso_settings(db_url, idp, oidc_site_map={"site-augsburg": "Augsburg"}))
    with TestClient(app, base_url=APP_BASE) as client:
        refused = through_provider(client, "carla")
        assert refused.status_code == 403 and "no Shimcast site" in refused.text
    with app.state.sessionmaker() as session:
        assert find_user(session, "carla").sites == ["Turin"]  # nothing of the refusal stored
    app.state.engine.dispose()


def test_sites_an_admin_gave_are_kept_without_a_site_group(db_url, idp):
    app = sites_app(db_url, idp)
    with app.state.sessionmaker() as session:
        create_user(session, "tom", "viewer", sites=("Augsburg",), password=None)  # --sso
    with TestClient(app, base_url=APP_BASE) as client:
        assert through_provider(client, "tom").status_code == 302
        assert client.get("/auth/me").json()["sites"] == ["Augsburg"]
        assert heads_seen(client) == {"DSH-AUG"}
    app.state.engine.dispose()


def test_unmapped_sites_all_gives_every_site(db_url, idp):
    app = sites_app(db_url, idp, oidc_unmapped_sites="all")
    with TestClient(app, base_url=APP_BASE) as client:
        assert through_provider(client, "tom").status_code == 302
        assert client.get("/auth/me").json()["sites"] == []
        assert heads_seen(client) == {"DSH-TUR", "DSH-AUG"}
    app.state.engine.dispose()


def test_without_a_site_map_a_first_time_person_has_every_site(sso_app):
    assert sso_app.state.settings.oidc_unmapped_sites_policy == "all"
    with TestClient(sso_app, base_url=APP_BASE) as client:
        assert through_provider(client, "carla").status_code == 302
        assert client.get("/auth/me").json()["sites"] == []


def test_a_site_map_naming_an_unknown_site_refuses_the_sign_in(db_url, idp):
    app = sites_app(db_url, idp, site_map={"site-turin": "Turni"})
    with TestClient(app, base_url=APP_BASE) as client:
        refused = through_provider(client, "carla")
        assert refused.status_code == 403
        assert "SHIMCAST_OIDC_SITE_MAP" in refused.text and "'Turni'" in refused.text
        assert "shimcast_session" not in client.cookies
    with app.state.sessionmaker() as session:
        assert find_user(session, "carla") is None
    app.state.engine.dispose()


def test_the_site_map_reads_one_site_or_a_list_from_the_environment(monkeypatch):
    monkeypatch.setenv(
        "SHIMCAST_OIDC_SITE_MAP", '{"site-turin": "Turin", "south": ["Turin", "Bari"]}'
    )
    settings = Settings(database_url="sqlite://")
    assert settings.oidc_site_map == {"site-turin": ["Turin"], "south": ["Turin", "Bari"]}
