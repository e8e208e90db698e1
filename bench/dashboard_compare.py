"""The fleet page served by several frontends on one database, cold loads rotated between them:
wall time to the ready flag and the renderer main thread's busy time, so a slower page can be
told from a busier machine.

    .venv/bin/python bench/dashboard_compare.py --frontend pre12=/tmp/old/frontend \\
        [--frontend other=DIR ...] [--heads 2000] [--rounds 7] [--database /tmp/fleet.db]

The working tree's own frontend is always one of them ("this"). Each round loads every frontend
once in a new browser context (empty cache), in an order rotated by one per round; the first
round warms the servers up and is not counted. Per load it records ``readyMs`` (milliseconds from
navigation start to ``document.body.dataset.ready``) and Chromium's ``Performance.getMetrics``
``TaskDuration`` / ``ScriptDuration`` / ``LayoutDuration`` (main-thread busy time, which a loaded
machine inflates far less than the wall time), and the ``responseEnd`` of the page's requests.
``--database`` keeps the generated fleet (SQLite) for the next run. ``--profile`` also runs V8's
sampling profiler through each load and prints, per frontend, the JavaScript and GC time (samples
other than idle and "(program)", i.e. the renderer's own native work) and the functions with the
most self time.
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys
from contextlib import ExitStack
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from dashboard import CHROMIUM_ARGS, serve_frontends  # noqa: E402
from fleetgen import generate_fleet  # noqa: E402

METRICS = {"task": "TaskDuration", "script": "ScriptDuration", "layout": "LayoutDuration"}
REQUESTS_JS = """performance.getEntriesByType('resource')
  .filter((e) => /\\/api\\/|plotly|features/.test(e.name))
  .map((e) => [e.name.replace(location.origin, '').split('?')[0], e.responseEnd])"""


def self_times_ms(profile: dict) -> collections.Counter:
    """Self time per function (``name file:line``) of a V8 CPU profile, in milliseconds."""
    nodes = {node["id"]: node["callFrame"] for node in profile["nodes"]}
    times: collections.Counter = collections.Counter()
    for sample, delta_us in zip(profile["samples"], profile["timeDeltas"], strict=True):
        frame = nodes[sample]
        name = frame["functionName"] or "(anonymous)"
        times[f"{name} {frame['url'].rsplit('/', 1)[-1]}:{frame['lineNumber']}"] += delta_us / 1e3
    return times


def load(browser, url: str, profile: bool = False) -> dict:
    context = browser.new_context(viewport={"width": 1366, "height": 900})
    try:
        page = context.new_page()
        cdp = context.new_cdp_session(page)
        cdp.send("Performance.enable")
        if profile:
            cdp.send("Profiler.enable")
            cdp.send("Profiler.setSamplingInterval", {"interval": 200})
            cdp.send("Profiler.start")
        page.goto(url)
        page.wait_for_function("document.body.dataset.ready === '1'", timeout=120_000)
        metrics = {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}
        out = {key: metrics[name] * 1000.0 for key, name in METRICS.items()}
        out["ready"] = float(page.evaluate("document.body.dataset.readyMs"))
        out["requests"] = page.evaluate(REQUESTS_JS)
        if profile:
            out["self"] = self_times_ms(cdp.send("Profiler.stop")["profile"])
        return out
    finally:
        context.close()


def report(name: str, loads: list[dict]) -> str:
    def med(key: str) -> float:
        return statistics.median(x[key] for x in loads)

    ready = sorted(round(x["ready"]) for x in loads)
    ends: dict[str, list[float]] = {}
    for x in loads:
        for path, end in x["requests"]:
            ends.setdefault(path, []).append(end)
    requests = ", ".join(f"{p} {statistics.median(v):.0f}" for p, v in sorted(ends.items()))
    text = (
        f"{name}: ready median {med('ready'):.0f} ms ({ready[0]}–{ready[-1]}), main thread busy "
        f"{med('task'):.0f} ms (script {med('script'):.0f}, layout {med('layout'):.0f}) over "
        f"{len(loads)} loads; requests done at (median ms) {requests}"
    )
    if "self" in loads[0]:
        quiet = ("(idle)", "(program)")
        js = sorted(sum(v for k, v in x["self"].items() if not k.startswith(quiet)) for x in loads)
        total: collections.Counter = collections.Counter()
        for x in loads:
            total.update(x["self"])
        top = [(k, v / len(loads)) for k, v in total.most_common() if not k.startswith(quiet)]
        text += f"\n  JS + GC per load: median {statistics.median(js):.0f} ms ({js[0]:.0f}–"
        text += f"{js[-1]:.0f}); most self time (mean ms per load):"
        text += "".join(f"\n    {v:7.1f}  {k}" for k, v in top[:12])
    return text


def main() -> None:
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frontend", action="append", default=[], help="NAME=DIR (repeatable)")
    parser.add_argument("--heads", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--database", help="a SQLite file to generate the fleet in (kept)")
    parser.add_argument("--profile", action="store_true", help="V8 sampling profile per load")
    args = parser.parse_args()
    fronts: dict[str, str | None] = dict(f.split("=", 1) for f in args.frontend)
    fronts["this"] = None
    path = Path(args.database or "/tmp/shimcast_bench_dashboard_compare.db")
    url = f"sqlite:///{path}"
    if not path.exists():
        from shimcast.migrate import upgrade

        upgrade(url)
        generate_fleet(url, n_heads=args.heads, years=1.0, verbose=False)
    names = list(fronts)
    loads: dict[str, list[dict]] = {name: [] for name in names}
    with sync_playwright() as p, ExitStack() as stack:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        urls = serve_frontends(stack, url, fronts)
        for i in range(args.rounds + 1):
            k = i % len(names)
            for name in names[k:] + names[:k]:
                result = load(browser, urls[name] + "/", args.profile)
                if i:
                    loads[name].append(result)
        browser.close()
    for name in names:
        print(report(name, loads[name]))
    if not args.database:
        path.unlink()


if __name__ == "__main__":
    main()
