"""The scale run: 10,000 heads × 2 axes with a year of weekly history on PostgreSQL, then one
day's campaign of 20,000 new readings (one per axis) posted by concurrent clients.

    .venv/bin/python bench/scale.py [--heads 10000] [--replicas 2] [--clients 8] [--no-browser]

Goals (issue 13), each printed as a measured figure beside its target:
- the campaign stored and re-estimated in < 60 s: every POST commits the reading, the filter
  update, the new summary and the alert evaluation in one transaction, so when the last 201 has
  come back the summaries and alerts are current (the script checks the stored summaries);
- ``GET /api/v1/heads?limit=200`` p50 on the 10,000-head fleet within 1.5× of the same call on
  a 50-head fleet generated in the same run (alternated, after warm-ups);
- the fleet page with 10,000 heads ready in Chromium (``document.body.dataset.ready``) < 2 s;
- server RSS < 1 GiB (peak resident set, VmHWM, of each replica at the end).

Seeding uses ``bench/fleetgen.py`` (COPY for readings, the service's own ``rerun_axis`` for the
estimate rows). The load average is printed at each phase: the machine is shared.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime, timedelta
from pathlib import Path

import httpx
from sqlalchemy import create_engine, func, select

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _server import create_key, fresh_database, running_server  # noqa: E402
from fleetgen import generate_fleet  # noqa: E402

from shimcast.estimates.models import AxisEstimate  # noqa: E402

GOALS = {"campaign_s": 60.0, "list_ratio": 1.5, "fleet_page_ms": 2000.0, "rss_mib": 1024.0}


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load {one:.1f}/{five:.1f}"


def peak_rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmHWM for {pid}")


def clone_fleet(url: str, copies: int) -> list[str]:
    """Repeat the generated fleet ``copies - 1`` more times in SQL: heads ``BH<c>-nnnnn`` with the
    same axes, readings, adjustments and estimate rows (filter state and summary) as head
    ``BH-nnnnn``. Open alerts are not copied: the campaign fires them on the copies, which is
    more work than an up-to-date fleet would need. Returns the serials of all heads."""
    from shimcast.models import metadata

    def columns(table: str, skip: tuple[str, ...]) -> str:
        return ", ".join(c.name for c in metadata.tables[table].columns if c.name not in skip)

    head_cols = columns("heads", ("id", "serial"))
    axis_cols = columns("axes", ("id", "head_id"))
    a_axis_cols = ", ".join(f"a.{c.strip()}" for c in axis_cols.split(","))
    reading_cols = columns("backlash_measurements", ("id", "axis_id"))
    adjustment_cols = columns("shim_adjustments", ("id", "axis_id"))
    estimate_cols = columns("axis_estimates", ("axis_id",))
    engine = create_engine(url)
    for copy in range(2, copies + 1):
        prefix = f"BH{copy}"
        with engine.begin() as connection:
            run = connection.exec_driver_sql
            run(
                f"INSERT INTO heads (serial, {head_cols}) SELECT '{prefix}' || substr(serial, 3), "
                f"{head_cols} FROM heads WHERE serial LIKE 'BH-%%'"
            )
            run(
                f"INSERT INTO axes (head_id, {axis_cols}) SELECT nh.id, {a_axis_cols} "
                f"FROM axes a JOIN heads h ON h.id = a.head_id AND h.serial LIKE 'BH-%%' "
                f"JOIN heads nh ON nh.serial = '{prefix}' || substr(h.serial, 3)"
            )
            run("DROP TABLE IF EXISTS axis_map")
            run(
                "CREATE TEMP TABLE axis_map AS SELECT a.id AS old_id, na.id AS new_id FROM axes a "
                "JOIN heads h ON h.id = a.head_id AND h.serial LIKE 'BH-%%' "
                f"JOIN heads nh ON nh.serial = '{prefix}' || substr(h.serial, 3) "
                "JOIN axes na ON na.head_id = nh.id AND na.name = a.name"
            )
            for table, cols in (
                ("backlash_measurements", reading_cols),
                ("shim_adjustments", adjustment_cols),
                ("axis_estimates", estimate_cols),
            ):
                run(
                    f"INSERT INTO {table} (axis_id, {cols}) SELECT m.new_id, {cols} "
                    f"FROM {table} t JOIN axis_map m ON m.old_id = t.axis_id"
                )
    with engine.connect().execution_options(isolation_level="AUTOCOMMIT") as connection:
        connection.exec_driver_sql("ANALYZE")
        serials = connection.exec_driver_sql("SELECT serial FROM heads ORDER BY id").scalars()
        serials = list(serials)
    engine.dispose()
    return serials


def list_p50_ms(big_url: str, small_url: str, runs: int, limit: int = 200) -> tuple[float, float]:
    """Alternate the two fleets' ``GET /api/v1/heads?limit=…``; median wall ms of each."""
    times: dict[str, list[float]] = {"big": [], "small": []}
    with httpx.Client(timeout=60) as http:
        for i in range(runs + 3):
            for name, base in (("big", big_url), ("small", small_url)):
                started = time.perf_counter()
                response = http.get(f"{base}/api/v1/heads", params={"limit": limit})
                elapsed_ms = (time.perf_counter() - started) * 1000.0
                response.raise_for_status()
                assert len(response.json()["items"]) == min(limit, response.json()["total"])
                if i >= 3:
                    times[name].append(elapsed_ms)
    return statistics.median(times["big"]), statistics.median(times["small"])


def campaign(base_urls: list[str], serials: list[str], key: str, clients: int, when: datetime):
    """One reading per axis, posted by ``clients`` threads spread over the replicas."""
    jobs = [(serial, axis) for serial in serials for axis in ("A", "C")]
    headers = {"Authorization": f"Bearer {key}"}
    local = threading.local()
    failures: list[str] = []
    latencies: list[float] = []
    retries: list[str] = []

    def post(index_job):
        index, (serial, axis) = index_job
        if not hasattr(local, "http"):
            local.http = httpx.Client(timeout=120, headers=headers)
        base = base_urls[index % len(base_urls)]
        body = {
            "measurements": [
                {
                    "measured_at": (when + timedelta(seconds=index % 3600)).isoformat(),
                    "backlash_deg": 0.0025 + (index % 97) * 1e-5,
                    "method": "laser_interferometer",
                    "temperature_c": 21.0,
                    "key": f"campaign-{when:%Y%m%d}-{serial}-{axis}",
                }
            ]
        }
        started = time.perf_counter()
        url = f"{base}/api/v1/heads/{serial}/axes/{axis}/backlash"
        for attempt in range(3):
            try:
                response = local.http.post(url, json=body)
                break
            except httpx.TransportError:
                # A keep-alive connection the server closed meanwhile: the reading carries an
                # idempotency key, so sending it again cannot store it twice.
                retries.append(serial)
                if attempt == 2:
                    raise
        latencies.append(time.perf_counter() - started)
        if response.status_code != 201:
            failures.append(f"{serial}/{axis}: {response.status_code} {response.text[:200]}")

    started = time.perf_counter()
    with ThreadPoolExecutor(clients) as pool:
        list(pool.map(post, enumerate(jobs)))
    elapsed_s = time.perf_counter() - started
    if retries:
        failures.append(f"({len(retries)} requests resent after a closed connection)")
    return elapsed_s, failures, latencies


def fleet_page_ms(url: str, runs: int) -> dict:
    from dashboard import CHROMIUM_ARGS, time_page
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        try:
            return time_page(p, browser, f"{url}/", runs)
        finally:
            browser.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--heads", type=int, default=10_000)
    parser.add_argument(
        "--distinct-heads",
        type=int,
        default=None,
        help="simulate and estimate this many heads, then copy them in SQL up to --heads "
        "(the filter's replay of every axis is the slow part of seeding)",
    )
    parser.add_argument(
        "--campaign-axes", type=int, default=None, help="post to this many axes (default all)"
    )
    parser.add_argument("--small-heads", type=int, default=50)
    parser.add_argument("--replicas", type=int, default=2)
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--list-runs", type=int, default=30)
    parser.add_argument("--page-runs", type=int, default=3)
    parser.add_argument("--no-browser", action="store_true")
    args = parser.parse_args()

    now = datetime.now(UTC).replace(microsecond=0)
    history_end = now - timedelta(days=1)  # the campaign is the day after the last history
    print(f"scale run {now:%Y-%m-%d %H:%M} UTC, {os.cpu_count()} cores, {load()}", flush=True)
    figures: dict[str, float] = {}
    with contextlib.ExitStack() as stack:
        big = stack.enter_context(fresh_database("scale"))
        small = stack.enter_context(fresh_database("scale_small"))
        timings: dict = {}
        clock = time.perf_counter()
        distinct = args.distinct_heads or args.heads
        serials = generate_fleet(
            big, n_heads=distinct, years=1.0, end=history_end, timings=timings, verbose=True
        )
        if distinct < args.heads:
            assert args.heads % distinct == 0, "--heads must be a multiple of --distinct-heads"
            serials = clone_fleet(big, args.heads // distinct)
        print(f"seeded {args.heads} heads in {time.perf_counter() - clock:.0f} s; {load()}")
        generate_fleet(small, n_heads=args.small_heads, years=1.0, end=history_end, verbose=False)
        key = create_key(big, "ingest")

        infos = [{} for _ in range(args.replicas)]
        big_urls = [stack.enter_context(running_server(big, info=i)) for i in infos]
        small_url = stack.enter_context(running_server(small))

        big_ms, small_ms = list_p50_ms(big_urls[0], small_url, args.list_runs)
        figures["list_big_ms"], figures["list_small_ms"] = big_ms, small_ms
        figures["list_ratio"] = big_ms / small_ms
        print(
            f"GET /api/v1/heads?limit=200 p50: {big_ms:.1f} ms ({args.heads} heads) vs "
            f"{small_ms:.1f} ms ({args.small_heads} heads): ratio {figures['list_ratio']:.2f}; "
            f"{load()}",
            flush=True,
        )

        posted = serials
        if args.campaign_axes == 0:
            posted = []
        elif args.campaign_axes is not None:
            posted = serials[: args.campaign_axes // 2]
        # The same page size on both fleets: what the fleet's size alone costs a page.
        big50, small50 = list_p50_ms(big_urls[0], small_url, args.list_runs, limit=args.small_heads)
        print(
            f"GET /api/v1/heads?limit={args.small_heads} p50: {big50:.1f} ms vs {small50:.1f} ms: "
            f"ratio {big50 / small50:.2f} (equal pages); {load()}",
            flush=True,
        )

        elapsed_s, failures, latencies = (
            campaign(big_urls, posted, key, args.clients, now) if posted else (0.0, [], [0.0])
        )
        n = 2 * len(posted)
        if n == 2 * len(serials):
            figures["campaign_s"] = elapsed_s
        else:
            print(f"(partial campaign: {n} of {2 * len(serials)} axes; no campaign_s verdict)")
        engine = create_engine(big)
        with engine.connect() as connection:
            current = connection.scalar(
                select(func.count()).where(AxisEstimate.last_measured_at >= now)
            )
        engine.dispose()
        if posted:
            latencies.sort()
            print(
                f"campaign: {n} readings by {args.clients} clients over {args.replicas} "
                f"replica(s) in {elapsed_s:.1f} s ({n / elapsed_s:.0f} readings/s; request p50 "
                f"{latencies[len(latencies) // 2] * 1000:.0f} ms, p95 "
                f"{latencies[int(len(latencies) * 0.95)] * 1000:.0f} ms); {len(failures)} failed; "
                f"{current} summaries current; {load()}",
                flush=True,
            )
        for failure in failures[:5]:
            print("  failed:", failure)

        if not args.no_browser:
            page = fleet_page_ms(big_urls[0], args.page_runs)
            figures["fleet_page_ms"] = statistics.median(page["cold"])
            print(
                f"fleet page, {args.heads} heads: cold median {statistics.median(page['cold']):.0f}"
                f" ms {[round(x) for x in page['cold']]}, warm median "
                f"{statistics.median(page['warm']):.0f} ms; {load()}",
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
