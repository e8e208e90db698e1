"""The dashboard's static files, compressed once and cached by the browser.

Every file under ``frontend/static`` is read, hashed (SHA-256) and compressed (brotli and gzip)
the first time it is asked for, and kept in memory until its modification time or size changes:
a request is answered from memory, with the encoding the browser accepts (``br`` before
``gzip``, identity otherwise), an ``ETag`` per encoding and ``Vary: Accept-Encoding``.

Versioned addresses: the HTML pages are sent with every ``/static/…`` address rewritten to
``…?v=<hash>`` and an import map that does the same for the ES modules' relative imports, so a
request whose ``v`` is the file's current hash may be cached for a year (``immutable``); any
other request for a static file is answered ``no-cache`` (revalidated with ``If-None-Match``,
a 304 when unchanged). Files under ``static/vendor/`` carry their version in the file name
and are always immutable.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import mimetypes
import re
import threading
from dataclasses import dataclass
from pathlib import Path

import brotli

VERSION_PARAM = "v"
IMMUTABLE = "public, max-age=31536000, immutable"
REVALIDATE = "no-cache"
COMPRESSIBLE = {".js", ".mjs", ".css", ".html", ".json", ".svg", ".txt", ".md", ".map"}
BROTLI_QUALITY = 9
"""Brotli quality: 9 compresses plotly.js (1.2 MB) to 357 kB in 0.2 s; 11 saves another 8 %
for 30 times the time (6.7 s on this machine), which the first request would wait for."""
GZIP_LEVEL = 9
MEDIA_TYPES = {".js": "text/javascript", ".mjs": "text/javascript", ".css": "text/css"}


@dataclass(frozen=True)
class Asset:
    """One file's bytes as sent: identity, brotli and gzip (None when not smaller), its hash."""

    body: bytes
    br: bytes | None
    gzip: bytes | None
    digest: str
    media_type: str
    stamp: tuple[int, int]  # (mtime_ns, size) of the file these bytes came from

    def encoded(self, accept_encoding: str) -> tuple[bytes, str | None]:
        """The smallest body the ``Accept-Encoding`` header allows, and its encoding."""
        accepted = _accepted_encodings(accept_encoding)
        if self.br is not None and "br" in accepted:
            return self.br, "br"
        if self.gzip is not None and "gzip" in accepted:
            return self.gzip, "gzip"
        return self.body, None


def _accepted_encodings(header: str) -> set[str]:
    """Codings named in ``Accept-Encoding`` without ``q=0``."""
    accepted = set()
    for part in header.split(","):
        name, _, params = part.strip().partition(";")
        q = params.strip().removeprefix("q=").strip() if params.strip().startswith("q=") else "1"
        try:
            weight = float(q)
        except ValueError:
            weight = 1.0
        if name and weight > 0:
            accepted.add(name.strip().lower())
    return accepted


def _media_type(path: Path) -> str:
    kind = MEDIA_TYPES.get(path.suffix) or mimetypes.guess_type(path.name)[0]
    kind = kind or "application/octet-stream"
    return f"{kind}; charset=utf-8" if kind.startswith("text/") else kind


def make_asset(body: bytes, path: Path, stamp: tuple[int, int]) -> Asset:
    """Hash and compress ``body`` (the content of ``path``)."""
    br = gz = None
    if path.suffix in COMPRESSIBLE and len(body) > 256:
        br = brotli.compress(body, quality=BROTLI_QUALITY)
        gz = gzip.compress(body, compresslevel=GZIP_LEVEL, mtime=0)
        br = br if len(br) < len(body) else None
        gz = gz if len(gz) < len(body) else None
    digest = hashlib.sha256(body).hexdigest()[:12]
    return Asset(body, br, gz, digest, _media_type(path), stamp)


class AssetCache:
    """The files of one directory, compressed once per version of each (thread-safe)."""

    def __init__(self, root: Path):
        self.root = root.resolve()
        self._assets: dict[Path, Asset] = {}
        self._lock = threading.Lock()

    def resolve(self, relative: str) -> Path | None:
        """The file at ``relative`` under the root, or None (absent, a directory, outside)."""
        path = (self.root / relative).resolve()
        if not path.is_relative_to(self.root) or not path.is_file():
            return None
        return path

    def get(self, path: Path) -> Asset:
        stat = path.stat()
        stamp = (stat.st_mtime_ns, stat.st_size)
        asset = self._assets.get(path)
        if asset is not None and asset.stamp == stamp:
            return asset
        with self._lock:
            asset = self._assets.get(path)
            if asset is None or asset.stamp != stamp:
                asset = make_asset(path.read_bytes(), path, stamp)
                self._assets[path] = asset
        return asset

    def versioned(self, url_path: str, used: set[Path] | None = None) -> str:
        """``/static/x`` with ``?v=<hash of x>``; unchanged when x is not a file here. The file
        is added to ``used`` (the files a page's text depends on)."""
        path = self.resolve(url_path.removeprefix("/static/"))
        if path is None:
            return url_path
        if used is not None:
            used.add(path)
        return f"{url_path}?{VERSION_PARAM}={self.get(path).digest}"

    def cache_control(self, relative: str, version: str | None, asset: Asset) -> str:
        if relative.startswith("vendor/") or version == asset.digest:
            return IMMUTABLE
        return REVALIDATE

    def modules(self) -> list[str]:
        """Addresses of the ES modules (``/static/js/*.js``), for the import map."""
        js = self.root / "js"
        return sorted(f"/static/js/{p.name}" for p in js.glob("*.js")) if js.is_dir() else []


_STATIC_URL = re.compile(r'((?:src|href)=")(/static/[^"?#]+)(")')
_INLINE_SCRIPT = re.compile(r'<script src="/static/([^"?#]+\.js)" data-inline([^>]*)></script>')


def _inlined(match: re.Match, cache: AssetCache, used: set[Path]) -> str:
    """A classic script marked ``data-inline``, its source written into the page: the reads it
    starts (prefetch.js) leave with the page instead of one request later. Left as it is when
    the file is absent or holds ``</script``."""
    path = cache.resolve(match[1])
    if path is None:
        return match[0]
    used.add(path)
    source = cache.get(path).body.decode("utf-8")
    if "</script" in source.lower():
        return match[0]
    return f"<script{match[2]}>{source}</script>"


def json_script(element_id: str, value: object) -> str:
    """``value`` as a JSON data block (``<script type="application/json">``), safe in HTML: no
    ``<`` in it can close the element."""
    text = json.dumps(value, separators=(",", ":")).replace("<", "\\u003c")
    return f'<script type="application/json" id="{element_id}">{text}</script>\n  '


def versioned_html(
    html: str, cache: AssetCache, used: set[Path] | None = None, data: str = ""
) -> str:
    """The page with its ``data-inline`` scripts written into it, its ``/static/`` addresses
    versioned and an import map for its modules, placed before its first script (an import map
    must precede the modules it maps), followed by ``data`` (e.g. ``json_script`` blocks the
    inlined scripts read). The static files the text depends on are added to ``used``."""
    used = set() if used is None else used
    html = _INLINE_SCRIPT.sub(lambda m: _inlined(m, cache, used), html)
    html = _STATIC_URL.sub(lambda m: m[1] + cache.versioned(m[2], used) + m[3], html)
    imports = {module: cache.versioned(module, used) for module in cache.modules()}
    importmap = f'<script type="importmap">{json.dumps({"imports": imports})}</script>\n  '
    first_script = html.find("<script")
    if first_script < 0:
        return html
    return html[:first_script] + importmap + data + html[first_script:]
