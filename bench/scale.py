"""The scale run (issue 13): 10,000 distinct heads × 2 axes with a year of weekly history on
PostgreSQL, then one day's campaign of 20,000 new readings (one per axis) posted in batches by
concurrent HTTP clients to two real ``shimcast serve`` processes.

    nice -n 10 .venv/bin/python bench/scale.py [--heads 10000] [--batch 200] [--clients 8]
        [--database shimcast_bench_scale] [--reseed] [--keep] [--campaign-usage]

``--campaign-usage``: the campaign also posts one usage day per axis (the nightly job's other
half), the same day in phases, each timed and its CPU counted apart: one ``POST
…/axes/{axis}/usage`` an axis (on ``--usage-sample`` axes; first by replicas running
``--baseline-tree``'s code if given, e.g. a ``git archive`` of main), then the whole fleet's days
in batches of ``--batch`` axes (``POST /api/v1/usage``, the nightly job's path); ``campaign_s``
is then the readings and the fleet batch together. ``--usage-history N`` gives every axis N
usage days before the campaign first (stored and re-run in-process by the fleet path's
pipeline), so the campaign's day finds the fleet on a usage clock.

The seeded fleet is kept: it is seeded once into a template database
(``shimcast_bench_scale_seed``; ``shimcast_bench_scale_seed_<n>`` for another head count, e.g.
``_50`` for the small fleet) whose comment records the seed parameters and the Alembic revision
it was migrated to, and every run starts from ``CREATE DATABASE <--database> TEMPLATE …``
(seconds instead of the 14–25 minutes of seeding). The template is seeded again only when the
parameters differ or with ``--reseed``; a template at an older schema revision is migrated forward
in place, one at a revision this code does not know (a newer branch's) stops the run (rebase).
``--database`` names the run's copy (and ``<name>_small`` the small fleet's), so two runs can go
side by side; the copies are dropped at the end unless ``--keep``. An advisory lock serialises
seeding and copying.

Seeding (``bench/fleetgen.py``, ``bulk=True``): heads and axes by Core inserts, readings and
adjustments by COPY, then every axis's estimate row computed for real from the rows in memory by
the service's own functions (``estimates.service.replay``, the filter over the whole history as
``rerun_axis`` runs it, and ``estimate_values``, what ``rerun_axis`` stores), in one process per
core, written by COPY, and every axis judged on it (``pipeline.judge_stored``). The script then
re-runs ``rerun_axis`` on a sample of axes inside a rolled-back transaction and checks that the
stored filter state is identical.

Goals, each printed as a measured figure beside its target:
- the campaign stored and re-estimated in < 60 s: each ``POST /api/v1/backlash`` commits the
  readings, the filter updates, the new summaries and the alert judgement in one transaction, so
  when the last 201 is back every summary and alert is current (the script counts the summaries);
- ``GET /api/v1/heads?limit=200`` p50 on the 10,000-head fleet within 1.5× of the same call on
  a 50-head fleet in the same run (alternated, after warm-ups);
- the fleet page with 10,000 heads ready in Chromium < 2 s: its table and status counts painted
  (``document.body.dataset.tableReady``); the due-date chart drawn after them (``ready``, once
  plotly.js is loaded and compiled) is printed beside it;
- server RSS < 1 GiB (peak resident set, VmHWM, of each replica at the end).

Also printed: the replicas' CPU seconds over the campaign per reading (a figure that does not
depend on how loaded the shared machine is) and the load average at each phase.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import random
import re
import statistics
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime, timedelta
from functools import partial
from pathlib import Path

import httpx
import orjson
import psycopg
from psycopg import sql
from sqlalchemy import func, select

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _server import PG_ADMIN_DSN, create_key, free_port, pg_url, serving  # noqa: E402
from fleetgen import generate_fleet  # noqa: E402

from shimcast.database import make_engine, make_sessionmaker  # noqa: E402
from shimcast.estimates import service as estimates  # noqa: E402
from shimcast.estimates.adapters import current_params  # noqa: E402
from shimcast.estimates.models import AxisEstimate  # noqa: E402
from shimcast.fleet.models import Axis, Head  # noqa: E402
from shimcast.migrate import REPO_ROOT, alembic_config, upgrade  # noqa: E402
from shimcast.usage.models import AxisUsageDay  # noqa: E402

GOALS = {"campaign_s": 60.0, "list_ratio": 1.5, "fleet_page_ms": 2000.0, "rss_mib": 1024.0}
SHIMCAST = Path(sys.executable).with_name("shimcast")


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load {one:.1f}/{five:.1f}"


def peak_rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmHWM for {pid}")


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (/proc/<pid>/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@contextlib.contextmanager
def shimcast_serve(
    database_url: str, info: dict, timeout_s: float = 120.0, tree: Path | None = None
):
    """``shimcast serve`` (migrate, then uvicorn) on a free port; ``info`` gets its pid. With
    ``tree``, that source tree's ``backend`` comes first on the path (a baseline's code)."""
    port = free_port()
    env = {
        **os.environ,
        "SHIMCAST_DATABASE_URL": database_url,
        "SHIMCAST_PUBLIC_READ": "true",
        # At 20,000 axes a refresh pass is a forecast per axis (minutes of CPU): an hour, as
        # docs/benchmarks-scale.md advises for a fleet this size, keeps it out of the campaign.
        "SHIMCAST_ALERTS_REFRESH_INTERVAL_S": "3600",
        "SHIMCAST_LOG_LEVEL": "warning",
    }
    if tree is not None:
        env["PYTHONPATH"] = str(tree / "backend")
    process = subprocess.Popen(
        [str(SHIMCAST), "serve", "--host", "127.0.0.1", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    info["pid"] = process.pid
    base_url = f"http://127.0.0.1:{port}"
    with serving(process, base_url, timeout_s, "/api/v1/ready"):
        yield base_url


SEED_TEMPLATE = "shimcast_bench_scale_seed"
FLEET_SEED = 0  # fleetgen's random seed
FLEET_YEARS = 1.0
SEED_FORMAT = 1  # raise when fleetgen writes other rows for the same parameters
ESTIMATE_CODE = ("backend/shimcast/core/estimation", "backend/shimcast/estimates")


def template_name(n_heads: int) -> str:
    return SEED_TEMPLATE if n_heads == 10_000 else f"{SEED_TEMPLATE}_{n_heads}"


def head_revision() -> str:
    from alembic.script import ScriptDirectory

    return ScriptDirectory.from_config(alembic_config("")).get_current_head()


def estimate_code_digest() -> str:
    """A digest of the code that computes the seeded estimate rows (filter, forecast, summary)."""
    digest = hashlib.sha256()
    for root in ESTIMATE_CODE:
        for path in sorted((REPO_ROOT / root).rglob("*.py")):
            digest.update(path.relative_to(REPO_ROOT).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def read_marker(admin: psycopg.Connection, dbname: str) -> dict | None:
    """The seed marker (the database's comment, JSON) of ``dbname``; None if absent."""
    row = admin.execute(
        "SELECT shobj_description(oid, 'pg_database') FROM pg_database WHERE datname = %s",
        (dbname,),
    ).fetchone()
    if row is None or row[0] is None:
        return None
    with contextlib.suppress(ValueError):
        return json.loads(row[0])
    return None


def write_marker(admin: psycopg.Connection, dbname: str, marker: dict) -> None:
    admin.execute(
        sql.SQL("COMMENT ON DATABASE {} IS {}").format(
            sql.Identifier(dbname), sql.Literal(json.dumps(marker))
        )
    )


def migratable(seeded: dict, wanted: dict) -> bool:
    """Same seed parameters, and the template's revision an ancestor of this code's head."""
    from alembic.script import ScriptDirectory

    others = {k: v for k, v in seeded.items() if k != "alembic"}
    if others != {k: v for k, v in wanted.items() if k != "alembic"}:
        return False
    if seeded.get("alembic") == wanted["alembic"]:
        return False
    script = ScriptDirectory.from_config(alembic_config(""))
    return any(r.revision == seeded.get("alembic") for r in script.walk_revisions())


def newer_schema(seeded: dict, wanted: dict) -> bool:
    """The template's revision is not one of this code's: a newer branch migrated it."""
    from alembic.script import ScriptDirectory

    script = ScriptDirectory.from_config(alembic_config(""))
    return seeded.get("alembic") not in {r.revision for r in script.walk_revisions()}


@contextlib.contextmanager
def seeded_copy(
    database: str | None, n_heads: int, *, reseed: bool, keep: bool, verbose: bool = True
):
    """A database ``database`` holding the seeded ``n_heads`` fleet, copied from its template
    (seeded first if missing, made with other parameters or another schema revision, or if
    ``reseed``). Yields ``(url, marker)``; the copy is dropped afterwards unless ``keep``.
    ``database`` None: the template only (yields its url; nothing may stay connected to it)."""
    template = template_name(n_heads)
    wanted = {
        "heads": n_heads,
        "years": FLEET_YEARS,
        "seed": FLEET_SEED,
        "format": SEED_FORMAT,
        "alembic": head_revision(),
    }
    with psycopg.connect(PG_ADMIN_DSN, autocommit=True) as admin:
        # One run at a time seeds or copies a template (CREATE DATABASE … TEMPLATE needs it idle).
        admin.execute("SELECT pg_advisory_lock(hashtext(%s))", (template,))
        try:
            marker = read_marker(admin, template)
            if not reseed and marker is not None and newer_schema(marker["params"], wanted):
                raise SystemExit(
                    f"template {template} is at schema revision {marker['params']['alembic']}, "
                    f"which this code does not know (its head: {wanted['alembic']}): rebase "
                    "onto main, or --reseed to seed it again at this code's revision"
                )
            if not reseed and marker is not None and migratable(marker["params"], wanted):
                # Migrated forward in place, as a deployment would be: no reseed for a new index.
                print(f"migrating template {template} {marker['params']['alembic']} → head")
                upgrade(pg_url(template))
                marker["params"]["alembic"] = wanted["alembic"]
                write_marker(admin, template, marker)
            if reseed or marker is None or marker.get("params") != wanted:
                why = "--reseed" if reseed else ("no marker" if marker is None else "changed")
                print(f"seeding template {template} ({why}): {wanted}; {load()}", flush=True)
                admin.execute(
                    sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(
                        sql.Identifier(template)
                    )
                )
                admin.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(template)))
                now = datetime.now(UTC).replace(microsecond=0)
                history_end = now - timedelta(days=1)
                timings: dict = {}
                generate_fleet(
                    pg_url(template),
                    n_heads=n_heads,
                    years=FLEET_YEARS,
                    seed=FLEET_SEED,
                    end=history_end,
                    timings=timings,
                    bulk=True,
                    verbose=verbose,
                )
                marker = {
                    "params": wanted,
                    "history_end": history_end.isoformat(),
                    "seeded_at": datetime.now(UTC).replace(microsecond=0).isoformat(),
                    "seed_s": round(timings["total_s"], 1),
                    "estimate_code": estimate_code_digest(),
                }
                # Written last: a seed interrupted half-way leaves no marker, so it is redone.
                write_marker(admin, template, marker)
                print(f"seeded {n_heads} heads in {timings['total_s']:.0f} s; {load()}")
            else:
                print(f"template {template}: seeded {marker['seeded_at']}, {wanted}")
                if marker.get("estimate_code") != estimate_code_digest():
                    print(
                        "  note: the estimation code changed since: the seeded summaries are "
                        "those of the older code (the filter state is checked below; "
                        "--reseed to redo them)"
                    )
            if database is None:
                yield pg_url(template), marker
                return
            clock = time.perf_counter()
            admin.execute(
                sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(sql.Identifier(database))
            )
            admin.execute(
                sql.SQL("CREATE DATABASE {} TEMPLATE {}").format(
                    sql.Identifier(database), sql.Identifier(template)
                )
            )
            print(f"copied {template} to {database} in {time.perf_counter() - clock:.1f} s")
        finally:
            admin.execute("SELECT pg_advisory_unlock(hashtext(%s))", (template,))
    try:
        yield pg_url(database), marker
    finally:
        if not keep:
            with psycopg.connect(PG_ADMIN_DSN, autocommit=True) as admin:
                admin.execute(
                    sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(
                        sql.Identifier(database)
                    )
                )


def postgres_cpu_s(dbname: str) -> dict[int, float]:
    """CPU seconds so far of each PostgreSQL backend connected to ``dbname`` (by pid)."""
    with psycopg.connect(PG_ADMIN_DSN, autocommit=True) as admin:
        pids = [
            row[0]
            for row in admin.execute(
                "SELECT pid FROM pg_stat_activity WHERE datname = %s", (dbname,)
            )
        ]
    out = {}
    for pid in pids:
        with contextlib.suppress(OSError):
            out[pid] = cpu_s(pid)
    return out


def fleet_serials(url: str) -> list[str]:
    engine = make_engine(url)
    with engine.connect() as connection:
        serials = connection.scalars(select(Head.serial).order_by(Head.serial)).all()
    engine.dispose()
    return list(serials)


def database_name(text: str) -> str:
    if not re.fullmatch(r"[a-z_][a-z0-9_]{0,50}", text) or text.startswith(SEED_TEMPLATE):
        raise argparse.ArgumentTypeError(
            f"{text!r}: lower-case letters, digits and _ (not a {SEED_TEMPLATE}… template name)"
        )
    return text


def verify_seed(url: str, sample: int, seed: int = 1) -> tuple[int, int]:
    """Re-run ``estimates.rerun_axis`` on ``sample`` random axes in a transaction that is rolled
    back; count those whose stored filter state (and the state-derived summary fields) is
    identical to what it computes."""
    engine = make_engine(url)
    same = 0
    with make_sessionmaker(engine)() as session:
        ids = session.scalars(select(Axis.id)).all()
        picked = random.Random(seed).sample(list(ids), min(sample, len(ids)))
        params = current_params(session)
        fields = ("n_readings", "last_measured_at", "last_step_at", "n_suspects")
        for axis_id in picked:
            row = session.get(AxisEstimate, axis_id)
            stored = (json.loads(json.dumps(row.filter_state)), [getattr(row, f) for f in fields])
            estimates.rerun_axis(session, session.get(Axis, axis_id), params)
            rerun = (json.loads(json.dumps(row.filter_state)), [getattr(row, f) for f in fields])
            same += stored == rerun
            session.rollback()
    engine.dispose()
    return same, len(picked)


def list_p50_ms(big_url: str, small_url: str, runs: int, params: dict) -> tuple[float, float]:
    """Alternate the two fleets' ``GET /api/v1/heads?…``; median wall ms of each."""
    times: dict[str, list[float]] = {"big": [], "small": []}
    with httpx.Client(timeout=60) as http:
        for i in range(runs + 3):
            for name, base in (("big", big_url), ("small", small_url)):
                started = time.perf_counter()
                response = http.get(f"{base}/api/v1/heads", params=params)
                elapsed_ms = (time.perf_counter() - started) * 1000.0
                response.raise_for_status()
                page = response.json()
                assert len(page["items"]) == min(params["limit"], page["total"])
                if i >= 3:
                    times[name].append(elapsed_ms)
    return statistics.median(times["big"]), statistics.median(times["small"])


def campaign_rows(serials: list[str], when: datetime, key_prefix: str | None = None) -> list[dict]:
    """The campaign's readings: one per axis (``serials`` × A, C), measured on the day ``when``
    (keys ``<key_prefix>-<serial>-<axis>``, the prefix ``campaign-<day>`` by default)."""
    key_prefix = key_prefix or f"campaign-{when:%Y%m%d}"
    return [
        {
            "serial": serial,
            "axis": axis,
            "measured_at": (when + timedelta(seconds=i % 3600)).isoformat(),
            "backlash_deg": 0.0025 + (i % 97) * 1e-5,
            "method": "laser_interferometer",
            "temperature_c": 21.0,
            "key": f"{key_prefix}-{serial}-{axis}",
        }
        for i, (serial, axis) in enumerate((s, a) for s in serials for a in ("A", "C"))
    ]


def usage_days(serials: list[str], when: datetime, offset_days: int = 0) -> list[dict]:
    """One usage day per axis (``when``'s date less ``offset_days``), every measure given,
    as a plant's nightly job sends it: rows naming the head and the axis."""
    on = (when - timedelta(days=offset_days)).date()
    weekend = on.weekday() >= 5
    out = []
    for i, (serial, axis) in enumerate((s, a) for s in serials for a in ("A", "C")):
        out.append(
            {
                "serial": serial,
                "axis": axis,
                "date": on.isoformat(),
                "running_h": (8.0 + (i % 9)) * (0.25 if weekend else 1.0),
                "travel_deg": 40_000.0 + 100.0 * (i % 97) + 10.0 * offset_days,
                "reversals": 2_000 + i % 500,
                "load_travel_deg": 15_000.0 + 50.0 * (i % 89),
            }
        )
    return out


def usage_rows(days: list[dict]) -> list[tuple[str, bytes]]:
    """The per-axis path: one ``POST …/axes/{axis}/usage`` an axis. Paths and bodies."""
    out = []
    for day in days:
        body = {k: v for k, v in day.items() if k not in ("serial", "axis")}
        path = f"/api/v1/heads/{day['serial']}/axes/{day['axis']}/usage"
        out.append((path, orjson.dumps({"days": [body]})))
    return out


def usage_batches(days: list[dict], batch: int) -> list[tuple[str, bytes]]:
    """The fleet path: ``POST /api/v1/usage`` with ``batch`` axes' days a request."""
    return [
        ("/api/v1/usage", orjson.dumps({"days": days[i : i + batch]}))
        for i in range(0, len(days), batch)
    ]


def seed_usage_history(
    url: str, serials: list[str], when: datetime, days: int, chunk: int
) -> float:
    """Give every axis ``days`` usage days before the campaign's day, stored and its estimate
    re-run on its wear clock by the fleet path's own pipeline (``pipeline.add_usage_groups``,
    ``chunk`` axes a transaction), so the campaign's day finds the fleet on a usage clock (a
    plant's steady state). Returns the seconds it took."""
    from shimcast import pipeline
    from shimcast.fleet.service import axes_by_serial
    from shimcast.usage.schemas import UsageDayIn

    started = time.perf_counter()
    history = [usage_days(serials, when, offset) for offset in range(days, 0, -1)]
    engine = make_engine(url)
    with make_sessionmaker(engine)() as session:
        axes = axes_by_serial(session, serials)
        n = 2 * len(serials)
        for start in range(0, n, chunk):
            groups = []
            for j in range(start, min(start + chunk, n)):
                rows = [h[j] for h in history]
                axis = axes[rows[0]["serial"], rows[0]["axis"]]
                fields = [{k: v for k, v in r.items() if k not in ("serial", "axis")} for r in rows]
                groups.append((axis, [UsageDayIn.model_validate(f) for f in fields]))
            pipeline.add_usage_groups(session, groups)
    engine.dispose()
    return time.perf_counter() - started


def post_all(base_urls, key, clients, requests):
    """Send ``requests`` (path, body) by ``clients`` threads spread over the replicas; wall
    seconds, failures, latencies and the answers' JSON."""
    headers = {"Authorization": f"Bearer {key}", "Content-Type": "application/json"}
    local = threading.local()
    failures: list[str] = []
    latencies: list[float] = []
    answers: list[dict] = []

    def post(index_request):
        index, (path, body) = index_request
        if not hasattr(local, "http"):
            local.http = httpx.Client(timeout=600, headers=headers)
        url = f"{base_urls[index % len(base_urls)]}{path}"
        started = time.perf_counter()
        for attempt in range(3):
            try:
                response = local.http.post(url, content=body)
                break
            except httpx.TransportError:
                # A keep-alive connection the server closed meanwhile: every reading carries an
                # idempotency key and a usage day is upserted, so sending again stores nothing
                # twice.
                if attempt == 2:
                    raise
        latencies.append(time.perf_counter() - started)
        if response.status_code != 201:
            failures.append(f"{path} #{index}: {response.status_code} {response.text[:200]}")
        else:
            answers.append(response.json())

    started = time.perf_counter()
    with ThreadPoolExecutor(clients) as pool:
        list(pool.map(post, enumerate(requests)))
    return time.perf_counter() - started, failures, latencies, answers


def campaign(base_urls, serials, key, clients, batch, when):
    """One reading per axis, in batches of ``batch`` readings (``POST /api/v1/backlash``),
    posted by ``clients`` threads spread over the replicas."""
    rows = campaign_rows(serials, when)
    # The bodies are made before the clock starts: the clients' own work is sending them.
    batches = [
        ("/api/v1/backlash", orjson.dumps({"measurements": rows[i : i + batch]}))
        for i in range(0, len(rows), batch)
    ]
    elapsed_s, failures, latencies, answers = post_all(base_urls, key, clients, batches)
    return elapsed_s, failures, latencies, sum(a["accepted"] for a in answers), len(batches)


def fleet_page_ms(url: str, runs: int) -> dict:
    from dashboard import CHROMIUM_ARGS, time_page
    from playwright.sync_api import sync_playwright

    out: dict = {}

    def run() -> None:  # Playwright's sync API wants a thread without an event loop
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            try:
                out.update(time_page(p, browser, f"{url}/", runs))
            finally:
                browser.close()

    thread = threading.Thread(target=run)
    thread.start()
    thread.join()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--heads", type=int, default=10_000)
    parser.add_argument("--small-heads", type=int, default=50)
    parser.add_argument("--replicas", type=int, default=2)
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--batch", type=int, default=200, help="readings a POST")
    parser.add_argument("--list-runs", type=int, default=30)
    parser.add_argument("--page-runs", type=int, default=3)
    parser.add_argument("--verify", type=int, default=200, help="axes whose seed is re-checked")
    parser.add_argument("--no-browser", action="store_true")
    parser.add_argument(
        "--no-campaign", action="store_true", help="seed and measure the reads only (no POSTs)"
    )
    parser.add_argument(
        "--campaign-usage",
        action="store_true",
        help="the campaign also posts one usage day per axis, as a nightly job: per axis "
        "(POST …/axes/{axis}/usage) on --usage-sample axes, then the whole fleet's in batches "
        "of --batch axes (POST /api/v1/usage), the same day each time",
    )
    parser.add_argument(
        "--usage-sample",
        type=int,
        default=0,
        help="axes the per-axis usage phases post (0: all)",
    )
    parser.add_argument(
        "--usage-history",
        type=int,
        default=0,
        help="usage days every axis gets before the campaign (≥ 7: the fleet on a usage clock)",
    )
    parser.add_argument(
        "--baseline-tree",
        type=Path,
        help="a source tree (e.g. `git archive` of main) whose replicas post the per-axis "
        "usage phase first, with the baseline's code",
    )
    parser.add_argument(
        "--database",
        type=database_name,
        default="shimcast_bench_scale",
        help="the run's copy of the seeded fleet (and <name>_small the small fleet's)",
    )
    parser.add_argument(
        "--reseed", action="store_true", help="seed the template databases again first"
    )
    parser.add_argument("--keep", action="store_true", help="keep the run's copies afterwards")
    parser.add_argument(
        "--seed-only", action="store_true", help="make sure the templates are seeded, then stop"
    )
    args = parser.parse_args()
    if args.seed_only:
        for n_heads in (args.heads, args.small_heads):
            with seeded_copy(None, n_heads, reseed=args.reseed, keep=True):
                pass
        return

    now = datetime.now(UTC).replace(microsecond=0)
    print(f"scale run {now:%Y-%m-%d %H:%M} UTC, {os.cpu_count()} cores, {load()}", flush=True)
    figures: dict[str, float] = {}
    with contextlib.ExitStack() as stack:
        copy = partial(seeded_copy, reseed=args.reseed, keep=args.keep)
        big, marker = stack.enter_context(copy(args.database, args.heads))
        small, _ = stack.enter_context(copy(f"{args.database}_small", args.small_heads))
        # The campaign is the day after the seeded history's last day.
        when = datetime.fromisoformat(marker["history_end"]) + timedelta(days=1)
        serials = fleet_serials(big)
        same, checked = verify_seed(big, args.verify)
        print(f"seed check: rerun_axis gives the stored filter state on {same} of {checked} axes")
        if args.campaign_usage and args.usage_history:
            took = seed_usage_history(big, serials, when, args.usage_history, args.batch)
            print(
                f"usage history: {args.usage_history} days an axis stored and re-run "
                f"(POST /api/v1/usage's pipeline in-process) in {took:.0f} s; {load()}",
                flush=True,
            )
        key = create_key(big, "ingest")

        infos = [{} for _ in range(args.replicas)]
        big_urls = [stack.enter_context(shimcast_serve(big, info)) for info in infos]
        base_infos = [{} for _ in range(args.replicas)] if args.baseline_tree else []
        base_urls = [
            stack.enter_context(shimcast_serve(big, info, tree=args.baseline_tree))
            for info in base_infos
        ]
        small_url = stack.enter_context(shimcast_serve(small, {}))

        for params in ({"limit": 200}, {"limit": 200, "sort": "due"}, {"limit": 50}):
            big_ms, small_ms = list_p50_ms(big_urls[0], small_url, args.list_runs, params)
            query = "&".join(f"{k}={v}" for k, v in params.items())
            if params == {"limit": 200}:
                figures["list_big_ms"], figures["list_small_ms"] = big_ms, small_ms
                figures["list_ratio"] = big_ms / small_ms
            print(
                f"GET /api/v1/heads?{query} p50: {big_ms:.1f} ms ({args.heads} heads) vs "
                f"{small_ms:.1f} ms ({args.small_heads} heads): ratio {big_ms / small_ms:.2f}; "
                f"{load()}",
                flush=True,
            )
        with httpx.Client(timeout=60) as http:
            started = time.perf_counter()
            http.get(f"{big_urls[0]}/api/v1/fleet/summary").raise_for_status()
            print(f"GET /api/v1/fleet/summary: {(time.perf_counter() - started) * 1e3:.0f} ms")

        if not args.no_campaign:
            cpu_before = sum(cpu_s(i["pid"]) for i in infos)
            pg_before = postgres_cpu_s(args.database)
            own_before = time.process_time()
            elapsed_s, failures, latencies, accepted, n_batches = campaign(
                big_urls, serials, key, args.clients, args.batch, when
            )
            cpu_used = sum(cpu_s(i["pid"]) for i in infos) - cpu_before
            own_used = time.process_time() - own_before
            pg_after = postgres_cpu_s(args.database)
            pg_used = sum(t - pg_before.get(pid, 0.0) for pid, t in pg_after.items())
            n = 2 * len(serials)
            figures["campaign_s"] = elapsed_s
            engine = make_engine(big)
            with engine.connect() as connection:
                current = connection.scalar(
                    select(func.count()).where(AxisEstimate.last_measured_at >= when)
                )
            engine.dispose()
            latencies.sort()
            print(
                f"campaign: {n} readings in {n_batches} batches of {args.batch} by {args.clients} "
                f"clients over {args.replicas} replicas in {elapsed_s:.1f} s ({n / elapsed_s:.0f} "
                f"readings/s; batch p50 {latencies[len(latencies) // 2]:.1f} s, max "
                f"{latencies[-1]:.1f} s); {accepted} accepted, {len(failures)} batches failed; "
                f"{current} summaries current; replicas' CPU {cpu_used:.0f} s = "
                f"{cpu_used / n * 1e3:.1f} ms a reading; {load()}",
                flush=True,
            )
            print(
                f"  beside the replicas: PostgreSQL's sessions on {args.database} {pg_used:.0f} s "
                f"of CPU ({pg_used / n * 1e3:.1f} ms a reading), this script's clients "
                f"{own_used:.1f} s"
            )
            for failure in failures[:5]:
                print("  failed:", failure)
            if args.campaign_usage:
                # The nightly job's second half: the day's usage. Posted the same day in each
                # phase (after the first, each day replaces the one before: the same re-run).
                figures["campaign_readings_s"] = elapsed_s
                days = usage_days(serials, when)
                sample = days[: args.usage_sample or len(days)]
                phases = []
                if base_infos:
                    phases.append(("per axis, baseline", base_urls, base_infos, usage_rows(sample)))
                phases.append(("per axis", big_urls, infos, usage_rows(sample)))
                phases.append(("fleet batch", big_urls, infos, usage_batches(days, args.batch)))
                for name, urls, pids, requests in phases:
                    n_axes = len(sample) if name.startswith("per axis") else len(days)
                    cpu_before = sum(cpu_s(i["pid"]) for i in pids)
                    pg_before = postgres_cpu_s(args.database)
                    usage_s, failures, latencies, answers = post_all(
                        urls, key, args.clients, requests
                    )
                    usage_cpu = sum(cpu_s(i["pid"]) for i in pids) - cpu_before
                    pg_after = postgres_cpu_s(args.database)
                    pg_used = sum(t - pg_before.get(pid, 0.0) for pid, t in pg_after.items())
                    engine = make_engine(big)
                    with engine.connect() as connection:
                        stored = connection.scalar(
                            select(func.count()).where(AxisUsageDay.date == when.date())
                        )
                        usage_clock = connection.scalar(
                            select(func.count()).where(
                                AxisEstimate.wear_clock.is_not(None),
                                AxisEstimate.wear_clock != "calendar",
                            )
                        )
                    engine.dispose()
                    latencies.sort()
                    if name == "fleet batch":
                        figures["campaign_s"] = elapsed_s + usage_s
                    print(
                        f"campaign usage, {name}: {n_axes} axes' days in {len(requests)} POSTs by "
                        f"{args.clients} clients in {usage_s:.1f} s "
                        f"({n_axes / usage_s:.0f} axes/s; "
                        f"p50 {latencies[len(latencies) // 2] * 1e3:.0f} ms, max "
                        f"{latencies[-1] * 1e3:.0f} ms); {sum(a['accepted'] for a in answers)} "
                        f"accepted, {sum(a['replaced'] for a in answers)} replaced, "
                        f"{len(failures)} failed, {stored} stored; replicas' CPU "
                        f"{usage_cpu:.0f} s = {usage_cpu / n_axes * 1e3:.1f} ms an axis; "
                        f"PostgreSQL {pg_used:.0f} s ({pg_used / n_axes * 1e3:.1f} ms an axis); "
                        f"{usage_clock} axes on a usage clock; {load()}",
                        flush=True,
                    )
                    for failure in failures[:5]:
                        print("  failed:", failure)
                print(
                    f"  campaign with usage (readings + the fleet batch): "
                    f"{figures['campaign_s']:.1f} s"
                )

        if not args.no_browser:
            page = fleet_page_ms(big_urls[0], args.page_runs)
            # The goal's figure is the table ready (the table and the status counts painted):
            # the page's content; the due-date chart is drawn after it, once plotly.js (over a
            # second to compile) is loaded, and is printed beside it.
            figures["fleet_page_ms"] = statistics.median(page["cold_table"])
            for flag, what in (("_table", "table ready"), ("", "chart ready (all drawn)")):
                cold, warm = page[f"cold{flag}"], page[f"warm{flag}"]
                print(
                    f"fleet page, {args.heads} heads, {what}: cold median "
                    f"{statistics.median(cold):.0f} ms {[round(x) for x in cold]}, warm median "
                    f"{statistics.median(warm):.0f} ms {[round(x) for x in warm]}; {load()}",
                    flush=True,
                )
        figures["rss_mib"] = max(peak_rss_mib(i["pid"]) for i in infos)
        print(f"peak RSS of the replicas: {[round(peak_rss_mib(i['pid'])) for i in infos]} MiB")

    print("\ngoal                     measured    target   verdict")
    for name, target in GOALS.items():
        if name in figures:
            verdict = "met" if figures[name] < target else "NOT met"
            print(f"{name:<24} {figures[name]:>9.2f} {target:>9.2f}   {verdict}")


if __name__ == "__main__":
    main()
