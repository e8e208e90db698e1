"""Dashboard speed in headless Chromium: the fleet page with 2,000 heads and the axis page with
10 years of weekly readings and a year of motor current, from navigation to the pages' ready flag
(``document.body.dataset.ready``, set after the table and every chart are drawn; the fleet page
also sets ``tableReady`` when its table and status counts are painted, before it loads plotly.js
for its chart: both are printed).

    .venv/bin/python bench/dashboard.py [--dialect postgresql|sqlite] [--heads 2000] [--runs 5]
        [--baseline-frontend DIR | --baseline-tree DIR] [--pages fleet,axis] [--skip-own]
        [--fleet-database-url URL]

Cold runs open a new browser context each (empty cache, so plotly.js is fetched and compiled
each time; the first is a warm-up of the server and is not counted). Warm runs use one persistent
browser profile, as a returning engineer's browser: after two loads Chromium serves plotly.js
from its cache with the compiled code; the data are fetched anew. The figure is
``performance.now()`` at the ready flag, i.e. milliseconds since navigation start.

``--baseline-frontend DIR`` (e.g. an older ``frontend/`` from ``git archive``) adds a same-run
comparison: a second server on the same database serves DIR, and cold loads of both are
alternated, so the ratio new/baseline is not at the mercy of the machine's load.
``--baseline-tree DIR`` does the same with a whole older tree (its backend too: the static
serving is the server's), e.g. ``git archive 3073f79 | tar -x -C /tmp/base``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from contextlib import ExitStack, nullcontext
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _server import fresh_database, running_server  # noqa: E402
from fleetgen import generate_fleet  # noqa: E402

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
TARGET_MS = {
    # issue 24's goals (cold, at rest): every chart drawn < 1.2 s on both pages, the fleet
    # table < 0.6 s; warm: the axis page < 0.6 s (the fleet page keeps its 1.2 s).
    "fleet": {"cold": 1200.0, "cold_table": 600.0, "warm": 1200.0, "warm_table": 600.0},
    "axis": {"cold": 1200.0, "warm": 600.0},
}
TARGET_BYTES = 1_500_000
"""Bytes over the wire per cold page load (issue 24)."""


def _ready_times(page, url: str) -> tuple[float, float, int, float]:
    """(table ready, ready, bytes, table complete) in ms since navigation start: the fleet
    page's ``tableReadyMs`` (its table's first screen — 25 heads — and the status counts
    painted, before plotly.js is loaded for the chart), ``readyMs`` (everything drawn, the chart
    too) and ``tableCompleteMs`` (the first page's 200 heads painted); a page without a table
    flag gives its ready time for the table."""
    errors: list[str] = []
    page.on("console", lambda m: m.type == "error" and errors.append(m.text))
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=60_000)
    if errors:
        raise RuntimeError(f"console errors on {url}: {errors}")
    ready_ms = float(page.evaluate("document.body.dataset.readyMs"))
    table_ms = page.evaluate("document.body.dataset.tableReadyMs")
    complete_ms = page.evaluate("document.body.dataset.tableCompleteMs")
    table = float(table_ms) if table_ms else ready_ms
    # A page that draws its table at once (an older tree's) has it complete when it is ready.
    return table, ready_ms, _transferred_bytes(page), float(complete_ms) if complete_ms else table


def _transferred_bytes(page) -> int:
    """Bytes over the wire for the page so far (document and every resource, headers included,
    as the Resource Timing API's ``transferSize`` counts them: 0 for what came from the cache)."""
    return int(
        page.evaluate(
            "performance.getEntriesByType('navigation').concat("
            "performance.getEntriesByType('resource')).reduce((s, e) => s + e.transferSize, 0)"
        )
    )


def _ready_ms(page, url: str) -> float:
    return _ready_times(page, url)[1]


def time_page(playwright, browser, url: str, runs: int, viewport=(1366, 900)) -> dict:
    """Cold: a new context each run (empty cache). Warm: one persistent profile, as in an
    engineer's own browser, opened twice before the timed runs: Chromium keeps plotly.js in its
    HTTP cache and, from the third load on, its compiled code (V8 code cache). The data are
    fetched anew every time."""
    size = {"width": viewport[0], "height": viewport[1]}
    cold = []
    for _ in range(runs + 1):
        context = browser.new_context(viewport=size)
        cold.append(_ready_times(context.new_page(), url))
        context.close()
    with tempfile.TemporaryDirectory() as profile:
        context = playwright.chromium.launch_persistent_context(
            profile, executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS, viewport=size
        )
        warm = []
        for _ in range(runs + 2):
            page = context.new_page()
            warm.append(_ready_times(page, url))
            page.close()
        context.close()
    return {
        "cold": [m[1] for m in cold[1:]],
        "warm": [m[1] for m in warm[2:]],
        "cold_table": [m[0] for m in cold[1:]],
        "warm_table": [m[0] for m in warm[2:]],
        "cold_tablecomplete": [m[3] for m in cold[1:]],
        "warm_tablecomplete": [m[3] for m in warm[2:]],
        "cold_bytes": [m[2] for m in cold[1:]],
        "warm_bytes": [m[2] for m in warm[2:]],
    }


def serve_frontends(stack: ExitStack, database_url: str, fronts: dict) -> dict[str, str]:
    """One server per entry (name → environment for its process, e.g. another
    ``SHIMCAST_FRONTEND_DIR``, or ``PYTHONPATH`` for another tree's backend; None: this tree) on
    one database, each kept running by ``stack``; their base URLs by name."""
    urls = {}
    for name, env in fronts.items():
        # No periodic refresh of every axis: it runs every 300 s in whichever server holds the
        # leader lock (the first started), and would load one of the servers compared.
        env = {**(env or {}), "SHIMCAST_ALERTS_REFRESH_ENABLED": "false"}
        saved = {key: os.environ.get(key) for key in env}
        os.environ.update(env)
        try:
            urls[name] = stack.enter_context(running_server(database_url))
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value
    return urls


def baseline_env(directory: str, tree: bool) -> dict[str, str]:
    """The environment of the baseline server: another frontend, or a whole other source tree
    (its backend on ``PYTHONPATH`` and its frontend), e.g. from ``git archive``."""
    if tree:
        return {
            "PYTHONPATH": f"{directory}/backend",
            "SHIMCAST_FRONTEND_DIR": f"{directory}/frontend",
        }
    return {"SHIMCAST_FRONTEND_DIR": directory}


def compare_frontends(
    browser, database_url: str, path: str, baseline: str, runs: int, tree: bool = False
) -> str:
    """Alternated cold loads of this tree and ``baseline`` on one database: medians, ratio."""
    with ExitStack() as stack:
        env = baseline_env(baseline, tree)
        urls = serve_frontends(stack, database_url, {"baseline": env, "this": None})
        times: dict[str, list[tuple[float, float, int, float]]] = {"baseline": [], "this": []}
        for i in range(runs + 1):
            for name in ("baseline", "this") if i % 2 == 0 else ("this", "baseline"):
                context = browser.new_context(viewport={"width": 1366, "height": 900})
                measured = _ready_times(context.new_page(), urls[name] + path)
                context.close()
                if i:  # the first round warms both servers up
                    times[name].append(measured)
    med = {
        name: [statistics.median(m[k] for m in values) for k in range(4)]
        for name, values in times.items()
    }
    (b_table, b_ready, b_bytes, b_full), (t_table, t_ready, t_bytes, t_full) = (
        med["baseline"],
        med["this"],
    )
    return (
        f"{path}: medians of {runs} alternated cold loads — ready: this {t_ready:.0f} ms, "
        f"baseline {b_ready:.0f} ms (ratio {t_ready / b_ready:.2f}); table ready: this "
        f"{t_table:.0f} ms, baseline {b_table:.0f} ms (ratio {t_table / b_table:.2f}); table "
        f"complete: this {t_full:.0f} ms, baseline {b_full:.0f} ms; bytes: this "
        f"{t_bytes / 1e6:.2f} MB, baseline {b_bytes / 1e6:.2f} MB"
    )


def summary(name: str, timings: dict[str, list[float]]) -> str:
    lines = []
    for key, times in timings.items():
        cache, _, flag = key.partition("_")
        if flag == "bytes":
            median = statistics.median(times)
            target = f" ({'meets' if median < TARGET_BYTES else 'MISSES'} the 1.5 MB target)"
            lines.append(
                f"{name} ({cache} cache, bytes transferred): median {median / 1e6:.2f} MB, "
                f"min {min(times) / 1e6:.2f}, max {max(times) / 1e6:.2f}"
                + (target if cache == "cold" else "")
            )
            continue
        if flag and times == timings[cache]:
            continue  # no table flag on this page: its ready time twice
        if flag == "tablecomplete":
            lines.append(
                f"{name} ({cache} cache, table complete: the first 200 heads painted): median "
                f"{statistics.median(times):.0f} ms, min {min(times):.0f}, max {max(times):.0f}"
            )
            continue
        label = f"{cache} cache, {'table ready' if flag else 'ready (all drawn)'}"
        target = TARGET_MS[name][key]
        verdict = "meets" if statistics.median(times) < target else "MISSES"
        lines.append(
            f"{name} ({label}): median {statistics.median(times):.0f} ms, "
            f"min {min(times):.0f}, max {max(times):.0f} over {len(times)} runs "
            f"({verdict} the {target:.0f} ms target)"
        )
    return "\n".join(lines)


def main() -> None:
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dialect", choices=("postgresql", "sqlite"), default="postgresql")
    parser.add_argument("--heads", type=int, default=2000)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--current-samples-per-day", type=int, default=2000)
    parser.add_argument("--baseline-frontend", help="a frontend/ directory to compare against")
    parser.add_argument(
        "--baseline-tree",
        help="a source tree (backend/, frontend/; e.g. from git archive) to compare against",
    )
    parser.add_argument(
        "--skip-own", action="store_true", help="only the comparison, not this tree's own timing"
    )
    parser.add_argument(
        "--pages", default="fleet,axis", help="which pages to time (comma-separated: fleet, axis)"
    )
    parser.add_argument(
        "--fleet-database-url",
        help="time the fleet page on this fleet database, made before (e.g. by "
        "bench/fleet_reads.py --keep), instead of generating one",
    )
    args = parser.parse_args()
    pages = {name.strip() for name in args.pages.split(",")}

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        if "fleet" in pages:
            bench_fleet(p, browser, args)
        if "axis" in pages:
            bench_axis(p, browser, args)
        browser.close()


def compare(browser, url: str, path: str, args) -> str:
    baseline = args.baseline_tree or args.baseline_frontend
    return compare_frontends(browser, url, path, baseline, args.runs, bool(args.baseline_tree))


def bench_fleet(p, browser, args) -> None:
    if args.fleet_database_url:
        database = nullcontext(args.fleet_database_url)
    else:
        database = fresh_database(f"dashboard_fleet_{os.getpid()}", args.dialect)
    with database as url:
        if not args.fleet_database_url:
            clock = time.perf_counter()
            generate_fleet(url, n_heads=args.heads, years=1.0, verbose=False)
            print(f"fleet of {args.heads} heads generated in {time.perf_counter() - clock:.0f} s")
        if not args.skip_own:
            with running_server(url) as base_url:
                timings = time_page(p, browser, f"{base_url}/", args.runs)
            print(summary("fleet", timings), flush=True)
        if args.baseline_frontend or args.baseline_tree:
            print(compare(browser, url, "/", args), flush=True)


def bench_axis(p, browser, args) -> None:
    with fresh_database(f"dashboard_axis_{os.getpid()}", args.dialect) as url:
        clock = time.perf_counter()
        serials = generate_fleet(
            url,
            n_heads=1,
            years=10.0,
            current_days=365,
            current_samples_per_day=args.current_samples_per_day,
            verbose=False,
        )
        print(f"10-year axis generated in {time.perf_counter() - clock:.0f} s")
        path = f"/heads/{serials[0]}/axes/A"
        if not args.skip_own:
            with running_server(url) as base_url:
                timings = time_page(p, browser, f"{base_url}{path}", args.runs)
            print(summary("axis", timings), flush=True)
        if args.baseline_frontend or args.baseline_tree:
            print(compare(browser, url, path, args), flush=True)


if __name__ == "__main__":
    main()
