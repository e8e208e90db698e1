"""Benchmark of the reversal backlash detector: throughput and error against simulated truth.

Run: .venv/bin/python bench/reversals.py
Prints markdown tables (docs/benchmarks-reversals.md holds a measured copy).
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import time

import numpy as np

from shimcast.core.reversals import detect_reversals, readings_from_reversals
from shimcast.sim.encoders import simulate_drive

RATIO = 60.0
STIFFNESS = 2.0e5
TORQUE_PER_AMP = 45.0


def _columns(sim: dict[str, np.ndarray]) -> tuple:
    return (
        sim["t_s"],
        sim["commanded_deg"],
        sim["actual_deg"],
        sim["motor_deg"],
        RATIO,
        sim["current_a"],
    )


def throughput(duration_s: float, sample_rate_hz: float, repeats: int) -> None:
    sim = simulate_drive(
        seed=1, duration_s=duration_s, sample_rate_hz=sample_rate_hz, backlash_deg=0.004
    )
    n = sim["t_s"].size
    print(f"### Throughput ({n:,} samples: {duration_s / 3600:g} h at {sample_rate_hz:g} Hz)\n")
    print("| configuration | reversals | best of runs (s) | samples/s |")
    print("|---|---:|---:|---:|")
    configurations = {
        "positions only": {"current": False, "options": {}},
        "with current checks + wind-up correction": {
            "current": True,
            "options": {"stiffness_nm_per_deg": STIFFNESS, "torque_per_amp_nm": TORQUE_PER_AMP},
        },
        "… + acceleration check": {
            "current": True,
            "options": {
                "stiffness_nm_per_deg": STIFFNESS,
                "torque_per_amp_nm": TORQUE_PER_AMP,
                "max_accel_deg_s2": 50.0,
            },
        },
    }
    for name, config in configurations.items():
        columns = list(_columns(sim))
        if not config["current"]:
            columns[-1] = None
        best = np.inf
        found = None
        for _ in range(repeats):
            start = time.perf_counter()
            found = detect_reversals(*columns, **config["options"])
            best = min(best, time.perf_counter() - start)
        print(f"| {name} | {len(found):,} | {best:.3f} | {n / best:,.0f} |")
    print()


def accuracy(backlash_values: list[float], duration_s: float, sample_rate_hz: float) -> None:
    span = f"{duration_s / 3600:g} h at {sample_rate_hz:g} Hz"
    print(f"### Error against the simulated truth ({span})\n")
    print(
        "| backlash b (°) | lost motion b + 2T_f/k (°) | reversals | accepted | median jump (°) "
        "| median backlash, corrected (°) | error | hourly readings | worst hourly error (°) |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for seed, backlash in enumerate(backlash_values, start=100):
        sim = simulate_drive(
            seed=seed,
            duration_s=duration_s,
            sample_rate_hz=sample_rate_hz,
            backlash_deg=backlash,
        )
        found = detect_reversals(
            *_columns(sim), stiffness_nm_per_deg=STIFFNESS, torque_per_amp_nm=TORQUE_PER_AMP
        )
        accepted = found.accepted
        jump = float(np.median(found.jump_deg[accepted]))
        estimate = float(np.median(found.backlash_deg[accepted]))
        readings = readings_from_reversals(found, window_s=3600.0)
        worst = max(abs(r.backlash_deg - backlash) for r in readings) if readings else np.nan
        relative = f"{(estimate - backlash) / backlash:+.1%}" if backlash > 0 else "—"
        print(
            f"| {backlash:.4f} | {float(sim['lost_motion_deg']):.4f} | {len(found):,} "
            f"| {int(accepted.sum()):,} | {jump:.5f} | {estimate:.5f} "
            f"| {estimate - backlash:+.7f} ({relative}) | {len(readings)} | {worst:.6f} |"
        )
    print()


def conditions(duration_s: float, sample_rate_hz: float) -> None:
    backlash = 0.004
    span = f"{duration_s / 3600:g} h at {sample_rate_hz:g} Hz"
    print(f"### Harder conditions, b = {backlash}° ({span}, wind-up correction on)\n")
    print("| condition | accepted / reversals | median backlash (°) | error |")
    print("|---|---:|---:|---:|")
    cases = {
        "nominal": ({}, STIFFNESS),
        "stiffness assumed 20 % too high": ({}, 1.2 * STIFFNESS),
        "encoder noise 0.0003° (3 quanta)": ({"noise_deg": 0.0003}, STIFFNESS),
        "cutting transients 60/h, 40–80 N·m": (
            {"transient_rate_per_h": 60.0, "transient_torque_nm": 80.0},
            STIFFNESS,
        ),
        "unbalance 300 N·m (> friction 100 N·m)": ({"unbalance_torque_nm": 300.0}, STIFFNESS),
    }
    for name, (drive, assumed_stiffness) in cases.items():
        sim = simulate_drive(
            seed=7,
            duration_s=duration_s,
            sample_rate_hz=sample_rate_hz,
            backlash_deg=backlash,
            **drive,
        )
        found = detect_reversals(
            *_columns(sim),
            stiffness_nm_per_deg=assumed_stiffness,
            torque_per_amp_nm=TORQUE_PER_AMP,
        )
        estimate = float(np.median(found.backlash_deg[found.accepted]))
        print(
            f"| {name} | {int(found.accepted.sum())} / {len(found)} | {estimate:.6f} "
            f"| {(estimate - backlash) / backlash:+.1%} |"
        )
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--hours", type=float, default=24.0, help="throughput run length")
    parser.add_argument("--rate-hz", type=float, default=100.0, help="throughput sample rate")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(
        f"Measured {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC on {platform.machine()}, "
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}, numpy {np.__version__}\n"
    )
    throughput(args.hours * 3600.0, args.rate_hz, args.repeats)
    accuracy([0.0, 0.001, 0.002, 0.004, 0.008, 0.015], 86_400.0, 10.0)
    conditions(86_400.0, 10.0)


if __name__ == "__main__":
    main()
