"""Generate a big, realistic fleet straight into a migrated database, fast.

Per head an A and a C axis with the default drive. Per axis weekly backlash readings over
``years`` (mixed methods with their own noise, a seasonal workshop temperature with a per-axis
thermal sensitivity, 1 % gross outliers) on a wear trend whose rate drifts, and shim adjustments
when the backlash nears the limit (85 % of the axes are maintained; the rest run overdue). The
estimate rows (axis_estimates) are then made by the service itself, ``pipeline.rerun_axis`` per
axis, in one process per core, so the stored state and summary are exactly what the API would
have produced. Optionally one axis gets motor-current samples (``current_days`` days at
``current_samples_per_day``) through ``pipeline.add_current``, i.e. the bulk COPY
path plus the per-day friction fold.

Readings and adjustments are written with PostgreSQL COPY (executemany on SQLite), heads and axes
with Core bulk inserts.

    .venv/bin/python bench/fleetgen.py --url postgresql+psycopg://postgres@127.0.0.1:5432/db \
        --heads 2000 --years 10 [--current-days 365 --current-samples-per-day 10000]

From another bench script (``bench/`` is on ``sys.path`` when a script in it runs):

    from fleetgen import generate_fleet
    serials = generate_fleet(url, n_heads=2000, years=1.0)
"""

from __future__ import annotations

import argparse
import io
import json
import math
import multiprocessing
import os
import time
from datetime import UTC, datetime, timedelta
from typing import NamedTuple

import numpy as np
from sqlalchemy import insert, select
from sqlalchemy.orm import selectinload

from shimcast import pipeline
from shimcast.core.estimation import DEFAULT_METHOD_SIGMA_DEG
from shimcast.core.mechanics import WormDrive, shim_delta_mm
from shimcast.database import make_engine, make_sessionmaker
from shimcast.estimates import service as estimates_service
from shimcast.estimates.adapters import current_params
from shimcast.estimates.models import AxisEstimate
from shimcast.estimates.summary import SUMMARY_FIELDS
from shimcast.fleet.models import AXIS_NAMES, DRIVE_FIELDS, Axis, Head
from shimcast.measurements.bulk import CurrentBatch
from shimcast.measurements.models import ShimAdjustment
from shimcast.migrate import upgrade

SECONDS_PER_DAY = 86_400.0
DAYS_PER_YEAR = 365.25
SITES = ("Augsburg", "Bergamo", "Brno", "Chemnitz", "Pforzheim", "Porto", "Tampere", "Zaragoza")
MACHINES = ("DMU 125 P", "HSC 105", "MCV 1210", "FZ 42", "UCP 800")
METHODS = (
    ("reversal_probe", 0.40),
    ("ballbar", 0.20),
    ("rotary_calibrator", 0.15),
    ("laser_interferometer", 0.10),
    ("dial_indicator", 0.10),
    ("iso230_2", 0.05),
)
TECHNICIANS = ("A. Keller", "B. Rossi", "C. Novak", "D. Weber")
CURRENT_BATCH_SAMPLES = 100_000
CURRENT_SAMPLE_DT_S = 0.01  # 100 Hz while the axis moves


def _log(verbose: bool, message: str) -> None:
    if verbose:
        print(message, flush=True)


def _iso_utc(t_day: np.ndarray, separator: str) -> list[str]:
    """Days since the epoch as 'YYYY-MM-DD HH:MM:SS.ffffff' (UTC), vectorised by NumPy."""
    micro = np.round(np.asarray(t_day) * SECONDS_PER_DAY * 1e6).astype("datetime64[us]")
    text = np.datetime_as_string(micro, unit="us")
    return [s.replace("T", separator) for s in text.tolist()]


def _simulate_axis(rng: np.random.Generator, start_day: float, end_day: float, drive: WormDrive):
    """Weekly readings and adjustments of one axis: (t_day, z, method, temp, adjustments, shim)."""
    limit = drive.backlash_limit_deg
    phase = rng.uniform(0.0, 7.0)
    t_day = np.arange(start_day + phase, end_day - 0.5, 7.0)
    t_day = t_day + rng.uniform(0.0, 0.4, t_day.size)  # measured at some hour of the day
    n = t_day.size
    # Wear rate: log-normal across the fleet (median 0.6 of the limit a year), drifting slowly.
    rate = math.exp(rng.normal(math.log(0.6 * limit / DAYS_PER_YEAR), 0.6))
    drift = np.exp(0.25 * np.cumsum(rng.normal(0.0, 1.0, n)) / math.sqrt(52.0))
    rate_per_reading = rate * drift
    thermal_deg_per_k = rng.normal(0.0, 1.5e-5)
    season = 4.0 * np.sin(2.0 * math.pi * (t_day - 110.0) / DAYS_PER_YEAR)
    temperature = 20.0 + season + rng.normal(0.0, 1.5, n) + rng.normal(0.0, 1.0)
    has_temperature = rng.random(n) > 0.15
    names = [m for m, _ in METHODS]
    method_index = rng.choice(len(METHODS), size=n, p=[p for _, p in METHODS])
    sigma = np.array([DEFAULT_METHOD_SIGMA_DEG[m] for m in names])[method_index]
    noise = rng.normal(0.0, 1.0, n) * sigma
    outlier = rng.random(n) < 0.01
    noise[outlier] += rng.uniform(0.001, 0.003, int(outlier.sum()))

    maintained = rng.random() < 0.85
    threshold = rng.uniform(0.75, 0.95) * limit
    mm_per_deg = shim_delta_mm(
        1.0, drive.effective_wheel_pitch_radius_mm, drive.lead_angle_deg, drive.shim_model
    )
    backlash = rng.uniform(0.0008, 0.0018)
    true_deg = np.empty(n)
    adjustments = []
    shim_mm = drive.shim_thickness_mm
    previous_day = t_day[0] if n else start_day
    for i in range(n):
        backlash += rate_per_reading[i] * (t_day[i] - previous_day)
        previous_day = t_day[i]
        true_deg[i] = backlash
        if maintained and backlash > threshold and i + 1 < n and shim_mm > 0.05:
            target = rng.uniform(0.0006, 0.0014)
            change_mm = -round((backlash - target) * mm_per_deg, 3)  # to the 1 µm shim step
            removed = -change_mm / mm_per_deg
            before = backlash + rng.normal(0.0, 8e-5)
            backlash -= removed
            adjustments.append(
                {
                    "t_day": t_day[i] + rng.uniform(0.5, 3.0),
                    "shim_change_mm": change_mm,
                    "backlash_before_deg": max(before, 0.0),
                    "backlash_after_deg": max(backlash + rng.normal(0.0, 8e-5), 0.0),
                    "technician": TECHNICIANS[int(rng.integers(len(TECHNICIANS)))],
                }
            )
            shim_mm += change_mm
            threshold = rng.uniform(0.75, 0.95) * limit
    # Readings after an adjustment's time belong to the new level (the loop applied it at once).
    z = true_deg + thermal_deg_per_k * (temperature - 20.0) + noise
    z = np.clip(z, 0.0, 0.999)
    temps = np.where(has_temperature, np.round(temperature, 2), np.nan)
    methods = [names[j] for j in method_index]
    return t_day, z, methods, temps, adjustments, shim_mm


def _copy_readings_pg(connection, rows_axis_ids, t_day, z, methods, temps, created: str) -> None:
    stamps = _iso_utc(t_day, " ")
    buffer = io.StringIO()
    write = buffer.write
    for axis_id, stamp, value, method, temp in zip(
        rows_axis_ids, stamps, z.tolist(), methods, temps.tolist(), strict=True
    ):
        temp_text = "\\N" if math.isnan(temp) else repr(temp)
        write(f"{axis_id}\t{stamp}+00\t{value!r}\t{method}\t{temp_text}\t{created}\n")
    cursor = connection.connection.dbapi_connection.cursor()
    with cursor.copy(
        "COPY backlash_measurements (axis_id, measured_at, backlash_deg, method, temperature_c, "
        "created_at) FROM STDIN"
    ) as copy:
        copy.write(buffer.getvalue())


def _insert_readings_sqlite(connection, rows_axis_ids, t_day, z, methods, temps, created) -> None:
    stamps = _iso_utc(t_day, " ")
    temp_values = [None if math.isnan(v) else v for v in temps.tolist()]
    connection.exec_driver_sql(
        "INSERT INTO backlash_measurements (axis_id, measured_at, backlash_deg, method, "
        "temperature_c, created_at) VALUES (?, ?, ?, ?, ?, ?)",
        list(
            zip(
                rows_axis_ids,
                stamps,
                z.tolist(),
                methods,
                temp_values,
                [created] * len(stamps),
                strict=True,
            )
        ),
    )


def _estimate_worker(database_url: str, axis_ids: list[int]) -> int:
    engine = make_engine(database_url)
    sessionmaker = make_sessionmaker(engine)
    with sessionmaker() as session:
        params = current_params(session)
        for start in range(0, len(axis_ids), 100):
            for axis_id in axis_ids[start : start + 100]:
                pipeline.rerun_axis(session, session.get(Axis, axis_id), params)
            session.commit()
            session.expunge_all()
    engine.dispose()
    return len(axis_ids)


class _Reading(NamedTuple):  # what ``to_reading`` reads of a stored reading
    measured_at: datetime
    backlash_deg: float
    method: str
    temperature_c: float | None


class _Shim(NamedTuple):  # what ``to_adjustment`` reads of a stored adjustment
    performed_at: datetime
    shim_change_mm: float
    backlash_after_deg: float | None


EPOCH = datetime(1970, 1, 1, tzinfo=UTC)


def _micros(t_day: np.ndarray) -> np.ndarray:
    """Days since the epoch as whole microseconds: the times COPY stores (``_iso_utc``)."""
    return np.round(np.asarray(t_day) * SECONDS_PER_DAY * 1e6).astype(np.int64)


def _bulk_estimate_worker(job) -> list[tuple]:
    """Estimate rows of a chunk of axes from their rows in memory: ``estimates.service.replay``
    (the filter over the whole history, as ``rerun_axis`` runs it) and ``estimate_values`` (what
    ``rerun_axis`` stores). Returns COPY tuples in ``ESTIMATE_COLUMNS`` order."""
    axes, params, now = job
    out = []
    for axis_id, drive, micros, z, methods, temps, adjustments in axes:
        axis = Axis(id=axis_id, name="A", **drive)
        readings = [
            _Reading(EPOCH + timedelta(microseconds=int(us)), value, method, None if t != t else t)
            for us, value, method, t in zip(
                micros.tolist(), z.tolist(), methods, temps.tolist(), strict=True
            )
        ]
        shims = [
            _Shim(a["performed_at"], a["shim_change_mm"], a["backlash_after_deg"])
            for a in sorted(adjustments, key=lambda a: a["performed_at"])
        ]
        state, _, _ = estimates_service.replay(axis, readings, shims, params)
        last = readings[-1].measured_at if readings else None
        values, _ = estimates_service.estimate_values(axis, state, params, now, last)
        values["filter_state"] = json.dumps(values["filter_state"])
        out.append((axis_id, *(values[c] for c in ESTIMATE_COLUMNS[1:-1]), now))
    return out


def bulk_estimates(database_url: str, payload: list, workers: int) -> int:
    """Write every axis's estimate row by COPY, computed from the rows in memory in ``workers``
    processes (``_bulk_estimate_worker``), then judge every axis on it (``pipeline.judge_stored``,
    a batch at a time), so the open alerts are those the API's path would have left."""
    engine = make_engine(database_url)
    with make_sessionmaker(engine)() as session:
        params = current_params(session)
    now = datetime.now(UTC)
    size = 200
    jobs = [(payload[i : i + size], params, now) for i in range(0, len(payload), size)]
    if workers > 1:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            chunks = pool.map(_bulk_estimate_worker, jobs)
    else:
        chunks = [_bulk_estimate_worker(job) for job in jobs]
    with engine.begin() as connection:
        cursor = connection.connection.dbapi_connection.cursor()
        with cursor.copy(f"COPY axis_estimates ({', '.join(ESTIMATE_COLUMNS)}) FROM STDIN") as copy:
            for rows in chunks:
                for row in rows:
                    copy.write_row(row)
    axis_ids = [entry[0] for entry in payload]
    with make_sessionmaker(engine)() as session:
        for i in range(0, len(axis_ids), 1000):
            axes = session.scalars(
                select(Axis)
                .where(Axis.id.in_(axis_ids[i : i + 1000]))
                .options(selectinload(Axis.head))
            ).all()
            pipeline.judge_stored(session, list(axes))
            session.commit()
            session.expunge_all()
    engine.dispose()
    return len(axis_ids)


ESTIMATE_COLUMNS = ("axis_id", "filter_state", "as_of", *SUMMARY_FIELDS, "updated_at")


def estimate_all(database_url: str, axis_ids: list[int], workers: int) -> None:
    """Run ``pipeline.rerun_axis`` on every axis, split over ``workers`` forked processes."""
    if workers <= 1:
        _estimate_worker(database_url, axis_ids)
        return
    chunks = [axis_ids[i::workers] for i in range(workers)]
    with multiprocessing.get_context("fork").Pool(workers) as pool:
        pool.starmap(_estimate_worker, [(database_url, chunk) for chunk in chunks])


def motor_current(
    rng: np.random.Generator, start_day: float, n_days: int, samples_per_day: int
) -> CurrentBatch:
    """Trapezoidal back-and-forth moves at 100 Hz between 06:00 and 22:00 of each day.

    Current I = sign(v)·I_friction(t) + J·a + noise; the friction current creeps up over time,
    so the daily friction feature has a trend to find.
    """
    accel_n, cruise_n = 50, 400  # 0.5 s ramp at 20 deg/s², 4 s at 10 deg/s
    ramp = np.linspace(0.0, 10.0, accel_n, endpoint=False)
    profile = np.concatenate([ramp, np.full(cruise_n, 10.0), ramp[::-1]])
    accel = np.gradient(profile, CURRENT_SAMPLE_DT_S)
    moves_per_day = max(1, math.ceil(samples_per_day / profile.size))
    chunks_t, chunks_v, chunks_a = [], [], []
    for day in range(n_days):
        day_start_s = (start_day + day) * SECONDS_PER_DAY
        move_s = profile.size * CURRENT_SAMPLE_DT_S
        # Random pauses between moves that together fill 06:00 to 22:00 (UTC).
        idle_s = max(0.2 * moves_per_day, 16 * 3600.0 - moves_per_day * move_s)
        gaps = rng.exponential(1.0, moves_per_day + 1)
        gaps = (gaps / gaps.sum() * idle_s)[:-1] + 0.01
        starts = day_start_s + 6 * 3600.0 + np.cumsum(gaps) + np.arange(moves_per_day) * move_s
        signs = np.where(np.arange(moves_per_day) % 2 == 0, 1.0, -1.0)
        t = (starts[:, None] + np.arange(profile.size) * CURRENT_SAMPLE_DT_S).ravel()
        v = (signs[:, None] * profile[None, :]).ravel()
        a = (signs[:, None] * accel[None, :]).ravel()
        chunks_t.append(t[:samples_per_day])
        chunks_v.append(v[:samples_per_day])
        chunks_a.append(a[:samples_per_day])
    t_s = np.concatenate(chunks_t)
    velocity = np.concatenate(chunks_v)
    acceleration = np.concatenate(chunks_a)
    days_in = (t_s / SECONDS_PER_DAY - start_day) / DAYS_PER_YEAR
    friction_a = 1.5 + 0.3 * days_in
    current = np.sign(velocity) * friction_a + 0.02 * acceleration + rng.normal(0.0, 0.05, t_s.size)
    position = np.cumsum(velocity * CURRENT_SAMPLE_DT_S)
    return CurrentBatch(t_s=t_s, current_a=current, position_deg=position, velocity_deg_s=velocity)


def write_motor_current(
    database_url: str,
    serial: str,
    axis_name: str,
    n_days: int,
    samples_per_day: int,
    end_day: float,
    seed: int = 0,
) -> int:
    """Write ``n_days`` of samples ending at ``end_day`` through the service's bulk current path."""
    rng = np.random.default_rng(seed + 1_000_003)
    start_day = math.floor(end_day) - n_days
    engine = make_engine(database_url)
    total = 0
    with make_sessionmaker(engine)() as session:
        axis = session.scalar(
            select(Axis).join(Head).where(Head.serial == serial, Axis.name == axis_name)
        )
        for first_day in range(0, n_days, 30):  # a month at a time bounds memory
            days = min(30, n_days - first_day)
            batch = motor_current(rng, start_day + first_day, days, samples_per_day)
            for i in range(0, len(batch), CURRENT_BATCH_SAMPLES):
                part = slice(i, i + CURRENT_BATCH_SAMPLES)
                total += pipeline.add_current(
                    session,
                    axis,
                    CurrentBatch(
                        t_s=batch.t_s[part],
                        current_a=batch.current_a[part],
                        position_deg=batch.position_deg[part],
                        velocity_deg_s=batch.velocity_deg_s[part],
                    ),
                )
    engine.dispose()
    return total


def generate_fleet(
    database_url: str,
    n_heads: int = 2000,
    years: float = 1.0,
    seed: int = 0,
    current_days: int = 0,
    current_samples_per_day: int = 10_000,
    *,
    current_serial: str | None = None,
    current_axis: str = "A",
    end: datetime | None = None,
    workers: int | None = None,
    serial_prefix: str = "BH",
    migrate: bool = True,
    timings: dict | None = None,
    verbose: bool = True,
    bulk: bool = False,
) -> list[str]:
    """Write ``n_heads`` heads (A and C axes) with ``years`` of weekly history; return serials.

    ``end`` (default now) is the time the histories run up to. ``workers`` processes run the
    filter (default: the number of cores; 1 on SQLite, which has one writer). ``timings``, if
    given, receives the seconds of each phase. ``bulk`` (PostgreSQL): estimate rows computed
    from the rows in memory and written by COPY (``bulk_estimates``) instead of
    ``pipeline.rerun_axis`` reading each axis back.
    """
    phases: dict[str, float] = {} if timings is None else timings
    clock = time.perf_counter()
    if migrate:
        upgrade(database_url)
    rng = np.random.default_rng(seed)
    end_day = (end or datetime.now(UTC)).timestamp() / SECONDS_PER_DAY
    start_day = end_day - years * DAYS_PER_YEAR
    drive = WormDrive()
    engine = make_engine(database_url)
    is_pg = engine.dialect.name == "postgresql"
    now = datetime.now(UTC)
    created_text = _iso_utc(np.array([now.timestamp() / SECONDS_PER_DAY]), " ")[0]
    if is_pg:
        created_text += "+00"
    serials = [f"{serial_prefix}-{i:05d}" for i in range(1, n_heads + 1)]

    with engine.begin() as connection:
        connection.execute(
            insert(Head),
            [
                {
                    "serial": serial,
                    "name": f"Double swivel head {serial}",
                    "machine": MACHINES[i % len(MACHINES)],
                    "site": SITES[i % len(SITES)],
                    "created_at": now,
                    "updated_at": now,
                }
                for i, serial in enumerate(serials)
            ],
        )
        head_ids = dict(connection.execute(select(Head.serial, Head.id)).all())
        sims = {}
        axis_rows = []
        for serial in serials:
            for name in AXIS_NAMES:
                sim = _simulate_axis(rng, start_day, end_day, drive)
                sims[(head_ids[serial], name)] = sim
                values = {field: getattr(drive, field) for field in DRIVE_FIELDS}
                values["shim_thickness_mm"] = round(sim[5], 6)
                axis_rows.append({"head_id": head_ids[serial], "name": name, **values})
        phases["simulate_s"] = time.perf_counter() - clock
        connection.execute(insert(Axis), axis_rows)
        axis_ids = {
            (head_id, name): axis_id
            for axis_id, head_id, name in connection.execute(
                select(Axis.id, Axis.head_id, Axis.name)
            )
        }
        bulk = bulk and is_pg
        if not bulk:
            connection.execute(
                insert(AxisEstimate),
                [
                    {
                        "axis_id": axis_id,
                        "n_readings": 0,
                        "status": "unknown",
                        "updated_at": now,
                    }
                    for axis_id in axis_ids.values()
                ],
            )
        drives = {(row["head_id"], row["name"]): row for row in axis_rows}
        payload = []
        ids, t_all, z_all, methods_all, temps_all, adjustment_rows = [], [], [], [], [], []
        for key, (t_day, z, methods, temps, adjustments, _shim) in sims.items():
            axis_id = axis_ids[key]
            ids.extend([axis_id] * t_day.size)
            t_all.append(t_day)
            z_all.append(z)
            methods_all.extend(methods)
            temps_all.append(temps)
            first_adjustment = len(adjustment_rows)
            for adjustment in adjustments:
                adjustment_rows.append(
                    {
                        "axis_id": axis_id,
                        "performed_at": datetime.fromtimestamp(
                            adjustment["t_day"] * SECONDS_PER_DAY, UTC
                        ),
                        "shim_change_mm": adjustment["shim_change_mm"],
                        "backlash_before_deg": adjustment["backlash_before_deg"],
                        "backlash_after_deg": adjustment["backlash_after_deg"],
                        "technician": adjustment["technician"],
                        "note": "fleetgen",
                        "created_at": now,
                    }
                )
            if bulk:
                drive_values = {f: drives[key][f] for f in DRIVE_FIELDS}
                payload.append(
                    (
                        axis_id,
                        drive_values,
                        _micros(t_day),
                        z,
                        methods,
                        temps,
                        adjustment_rows[first_adjustment:],
                    )
                )
        t_cat, z_cat, temps_cat = map(np.concatenate, (t_all, z_all, temps_all))
        write = _copy_readings_pg if is_pg else _insert_readings_sqlite
        write(connection, ids, t_cat, z_cat, methods_all, temps_cat, created_text)
        if adjustment_rows:
            connection.execute(insert(ShimAdjustment), adjustment_rows)
    if is_pg:
        with engine.connect().execution_options(isolation_level="AUTOCOMMIT") as connection:
            connection.exec_driver_sql("ANALYZE")
    engine.dispose()
    phases["insert_s"] = time.perf_counter() - clock - phases["simulate_s"]
    n_readings, n_adjustments = len(ids), len(adjustment_rows)
    _log(
        verbose,
        f"fleetgen: {n_heads} heads, {len(axis_ids)} axes, {n_readings:,} readings, "
        f"{n_adjustments:,} adjustments: simulated in {phases['simulate_s']:.1f} s, "
        f"inserted in {phases['insert_s']:.1f} s",
    )

    clock_estimate = time.perf_counter()
    if workers is None:
        workers = (os.cpu_count() or 1) if is_pg else 1
    if bulk:
        bulk_estimates(database_url, sorted(payload, key=lambda entry: entry[0]), workers)
    else:
        estimate_all(database_url, sorted(axis_ids.values()), workers)
    phases["estimate_s"] = time.perf_counter() - clock_estimate
    how = "bulk estimates (replay in memory, COPY, judge)" if bulk else "pipeline.rerun_axis"
    _log(
        verbose,
        f"fleetgen: {how} on {len(axis_ids)} axes with {workers} process(es) in "
        f"{phases['estimate_s']:.1f} s ({phases['estimate_s'] / max(n_readings, 1) * 1e6:.0f} "
        f"µs wall per reading)",
    )

    if current_days > 0:
        clock_current = time.perf_counter()
        n_samples = write_motor_current(
            database_url,
            current_serial or serials[0],
            current_axis,
            current_days,
            current_samples_per_day,
            end_day,
            seed,
        )
        phases["current_s"] = time.perf_counter() - clock_current
        _log(
            verbose,
            f"fleetgen: {n_samples:,} current samples on {current_serial or serials[0]}/"
            f"{current_axis} in {phases['current_s']:.1f} s",
        )
    phases["total_s"] = time.perf_counter() - clock
    phases["n_readings"] = n_readings
    phases["n_adjustments"] = n_adjustments
    _log(verbose, f"fleetgen: total {phases['total_s']:.1f} s")
    return serials


def copy_database(source_url: str, target_url: str, chunk_rows: int = 50_000) -> dict:
    """Copy every application table row for row into a migrated, empty target database.

    Used to put a fleet generated (and estimated) on PostgreSQL onto SQLite without running the
    filter again: the estimate rows are copied, not recomputed. Returns rows copied per table.
    """
    import shimcast.models  # noqa: F401  (registers every table on Base.metadata)
    from shimcast.database import Base

    source = make_engine(source_url)
    target = make_engine(target_url)
    copied = {}
    with source.connect() as reader, target.begin() as writer:
        for table in Base.metadata.sorted_tables:
            result = reader.execution_options(yield_per=chunk_rows).execute(select(table))
            copied[table.name] = 0
            for rows in result.partitions():
                writer.execute(insert(table), [row._asdict() for row in rows])
                copied[table.name] += len(rows)
    if target.dialect.name == "postgresql":
        with target.connect().execution_options(isolation_level="AUTOCOMMIT") as connection:
            connection.exec_driver_sql("ANALYZE")
    else:
        with target.begin() as connection:
            connection.exec_driver_sql("ANALYZE")
    source.dispose()
    target.dispose()
    return copied


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", required=True, help="SQLAlchemy URL of the (empty) database")
    parser.add_argument("--heads", type=int, default=2000)
    parser.add_argument("--years", type=float, default=1.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--current-days", type=int, default=0)
    parser.add_argument("--current-samples-per-day", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    generate_fleet(
        args.url,
        n_heads=args.heads,
        years=args.years,
        seed=args.seed,
        current_days=args.current_days,
        current_samples_per_day=args.current_samples_per_day,
        workers=args.workers,
    )


if __name__ == "__main__":
    main()
