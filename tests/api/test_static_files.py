"""The dashboard's static files: compressed (brotli, gzip), ETags and 304s, versioned addresses
cached for a year, and the vendored plotly.js bundle of the Python plotly package's major."""

import json
import re
from pathlib import Path

import plotly
import pytest
from fastapi.testclient import TestClient

from shimcast.config import Settings
from shimcast.main import create_app
from shimcast.static_files import _accepted_encodings

REPO = Path(__file__).resolve().parents[2]
STATIC = REPO / "frontend" / "static"
PLOTLY_PATH = re.search(r'plotlyPath: "([^"]+)"', (STATIC / "js" / "prefetch.js").read_text())[1]


@pytest.fixture(scope="module")
def web(tmp_path_factory):
    url = f"sqlite:///{tmp_path_factory.mktemp('static') / 'db.sqlite'}"
    app = create_app(Settings(database_url=url, public_read=True))
    with TestClient(app) as client:
        yield client
    app.state.engine.dispose()


def test_plotly_is_sent_brotli_compressed_under_a_third_of_its_size(web):
    raw = (REPO / "frontend" / PLOTLY_PATH.lstrip("/")).read_bytes()
    r = web.get(PLOTLY_PATH, headers={"Accept-Encoding": "gzip, deflate, br"})
    assert r.status_code == 200
    assert r.headers["content-encoding"] == "br"
    assert r.headers["vary"] == "Accept-Encoding"
    assert r.headers["cache-control"] == "public, max-age=31536000, immutable"
    assert r.headers["content-type"].startswith("text/javascript")
    assert int(r.headers["content-length"]) < len(raw) / 3
    assert r.content == raw  # httpx decodes brotli


def test_gzip_when_brotli_is_not_accepted_identity_when_nothing_is(web):
    path = "/static/js/messages.js"
    raw = (STATIC / "js" / "messages.js").read_bytes()
    r = web.get(path, headers={"Accept-Encoding": "gzip, br;q=0"})
    assert r.headers["content-encoding"] == "gzip"
    assert r.content == raw
    plain = web.get(path, headers={"Accept-Encoding": "identity"})
    assert "content-encoding" not in plain.headers
    assert plain.content == raw


def test_etag_per_encoding_and_304(web):
    path = "/static/css/shimcast.css"
    br = web.get(path, headers={"Accept-Encoding": "br"})
    gz = web.get(path, headers={"Accept-Encoding": "gzip"})
    assert br.headers["etag"] != gz.headers["etag"]
    assert br.headers["cache-control"] == "no-cache"  # unversioned address: revalidate
    again = web.get(path, headers={"Accept-Encoding": "br", "If-None-Match": br.headers["etag"]})
    assert again.status_code == 304
    assert again.content == b""
    other = web.get(path, headers={"Accept-Encoding": "gzip", "If-None-Match": br.headers["etag"]})
    assert other.status_code == 200


def test_pages_version_every_static_address_and_map_the_modules(web):
    r = web.get("/heads/X/axes/A", headers={"Accept-Encoding": "br"})
    assert r.status_code == 200
    assert r.headers["content-encoding"] == "br"
    assert r.headers["cache-control"] == "no-cache"
    page = r.text
    addresses = re.findall(r'(?:src|href)="(/static/[^"]+)"', page)
    assert addresses and all(re.search(r"\?v=[0-9a-f]{12}$", a) for a in addresses), addresses
    importmap = json.loads(re.search(r'<script type="importmap">(.*?)</script>', page)[1])
    modules = sorted(f"/static/js/{p.name}" for p in (STATIC / "js").glob("*.js"))
    assert sorted(importmap["imports"]) == modules
    # The import map comes first: before the inlined prefetch script and every module.
    assert page.index("<script") == page.index('<script type="importmap">')
    # A versioned address is immutable; the same file under another version is not.
    versioned = importmap["imports"]["/static/js/axis.js"]
    assert web.get(versioned).headers["cache-control"] == "public, max-age=31536000, immutable"
    stale = web.get("/static/js/axis.js?v=000000000000")
    assert stale.headers["cache-control"] == "no-cache"
    assert stale.content == (STATIC / "js" / "axis.js").read_bytes()


@pytest.mark.parametrize(
    "path", ["/", "/alerts", "/jobs", "/sources", "/users", "/heads/X", "/heads/X/axes/A"]
)
def test_pages_carry_prefetch_js_inline_so_their_first_reads_leave_with_the_page(web, path):
    # Its reads would otherwise start one request later (docs/benchmarks-dashboard.md).
    page = web.get(path).text
    source = (STATIC / "js" / "prefetch.js").read_text()
    assert 'src="/static/js/prefetch.js' not in page
    inline = re.search(r'<script data-page="([a-z]+)">(.*?)</script>', page, re.S)
    assert inline and inline[2] == source
    assert inline[1] == re.search(r'<body data-page="([a-z]+)"', page)[1]


def test_a_changed_file_gets_a_new_version(tmp_path, monkeypatch):
    front = tmp_path / "frontend"
    (front / "static" / "js").mkdir(parents=True)
    (front / "index.html").write_text('<html><head><script src="/static/js/a.js"></script>')
    module = front / "static" / "js" / "a.js"
    module.write_text("export const a = 1;\n" * 50)
    monkeypatch.setenv("SHIMCAST_FRONTEND_DIR", str(front))
    from shimcast.config import get_settings

    get_settings.cache_clear()
    try:
        app = create_app(Settings(database_url=f"sqlite:///{tmp_path / 'db'}", public_read=True))
        with TestClient(app) as client:
            first = re.search(r"a\.js\?v=(\w+)", client.get("/").text)[1]
            module.write_text("export const a = 2;\n" * 51)
            second = re.search(r"a\.js\?v=(\w+)", client.get("/").text)[1]
            assert first != second
            r = client.get(f"/static/js/a.js?v={second}", headers={"Accept-Encoding": "br"})
            assert r.headers["content-encoding"] == "br"
            assert r.text.startswith("export const a = 2")
        app.state.engine.dispose()
    finally:
        get_settings.cache_clear()


def test_no_file_outside_the_static_directory(web):
    for path in ("/static/../pyproject.toml", "/static/%2e%2e/%2e%2e/pyproject.toml", "/static/js"):
        assert web.get(path).status_code == 404, path
    assert web.get("/static/js/nope.js").json()["detail"] == "no static file 'js/nope.js'"


def test_accept_encoding_parsing():
    assert _accepted_encodings("gzip, deflate, br") == {"gzip", "deflate", "br"}
    assert _accepted_encodings("br;q=0, gzip;q=0.5") == {"gzip"}
    assert _accepted_encodings("") == set()


def test_vendored_plotly_is_the_python_packages_major_and_recorded():
    bundle = (REPO / "frontend" / PLOTLY_PATH.lstrip("/")).read_text()
    version = re.search(r"plotly\.js \(basic - minified\) v(\d+)\.(\d+)\.(\d+)", bundle[:300])
    assert version, "the vendored file is not plotly.js's basic bundle"
    shipped = (Path(plotly.__file__).parent / "package_data" / "plotly.min.js").read_text()[:300]
    python_major = re.search(r"plotly\.js v(\d+)\.", shipped)[1]
    assert version[1] == python_major
    assert ".".join(version.groups()) in PLOTLY_PATH
    record = (STATIC / "vendor" / "README.md").read_text()
    assert Path(PLOTLY_PATH).name in record and "MIT" in record


def test_the_pages_use_no_trace_type_outside_the_bundle():
    # The basic bundle has scatter, bar and pie; scattergl & co. would fail at draw time.
    trace = re.compile(r'type: "(scatter\w*|bar|pie|heatmap\w*|box|histogram\w*)"')
    used = set()
    for js in (STATIC / "js").glob("*.js"):
        used |= set(trace.findall(js.read_text()))
    assert used <= {"scatter", "bar", "pie"}, used


@pytest.mark.parametrize("path", ["/", "/heads/X/axes/A", "/alerts"])
def test_pages_carry_the_features_and_start_their_reads_before_the_stylesheet(web, path):
    page = web.get(path).text
    block = re.search(
        r'<script type="application/json" id="shimcast-features">(.*?)</script>', page
    )
    assert block and json.loads(block[1]) == web.get("/dashboard/features.json").json()
    # The JSON block precedes the inlined prefetch.js, which precedes the stylesheet: a
    # script after a stylesheet waits for it, and the reads it starts with it.
    inline = page.index("<script data-page=")
    assert block.start() < inline < page.index('<link rel="stylesheet"')


def test_a_page_is_built_once_per_version_of_the_files_it_depends_on(tmp_path, monkeypatch):
    import shimcast.web

    front = tmp_path / "frontend"
    (front / "static" / "js").mkdir(parents=True)
    page = front / "index.html"
    page.write_text('<html><head><script type="module" src="/static/js/a.js"></script>')
    (front / "static" / "js" / "a.js").write_text("export const a = 1;\n")
    monkeypatch.setenv("SHIMCAST_FRONTEND_DIR", str(front))
    built = []
    original = shimcast.web.versioned_html
    monkeypatch.setattr(
        shimcast.web, "versioned_html", lambda *a, **k: built.append(1) or original(*a, **k)
    )
    from shimcast.config import get_settings

    get_settings.cache_clear()
    try:
        app = create_app(Settings(database_url=f"sqlite:///{tmp_path / 'db'}", public_read=True))
        with TestClient(app) as client:
            first = client.get("/")
            assert client.get("/").text == first.text
            again = client.get("/", headers={"If-None-Match": first.headers["etag"]})
            assert again.status_code == 304
            assert len(built) == 1  # the later requests only compare the files' stamps
            (front / "static" / "js" / "b.js").write_text("export const b = 1;\n")
            assert "/static/js/b.js?v=" in client.get("/").text  # a new module: a new import map
            page.write_text(page.read_text() + "<title>changed</title>")
            assert "<title>changed</title>" in client.get("/").text
            assert len(built) == 3
        app.state.engine.dispose()
    finally:
        get_settings.cache_clear()
