"""Motor-current ingest: the REST bulk path against a raw ``psql \\copy`` of the same rows.

In one run, on a fresh PostgreSQL database:
  1. REST: POST ``--samples`` samples (columnar JSON, epoch-second ``t``, ``current_a``,
     ``position_deg``, ``velocity_deg_s``) in batches of ``--batch`` over one keep-alive httpx
     connection to the real server (uvicorn subprocess) into ``current_samples``;
  2. raw COPY: ``psql -c "\\copy current_samples_raw ... FROM 'file.csv' CSV"`` of the same rows
     into a table of the same shape and indexes (LIKE current_samples INCLUDING ALL; since
     migration 0003 current_samples has no foreign key, so the two tables are alike);
  3. in-process breakdown of one batch: parse_current_batch, write_current_batch (binary COPY),
     fold_current_days (per-day friction features) and commit, each timed;
  4. for information, the same POSTs to a server on SQLite.
Prints samples/s and the ratio REST / raw COPY (goal: 0.9 or better).

    .venv/bin/python bench/ingest.py [--quick] [--samples N] [--batch N] [--no-sqlite]
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import UTC, date, datetime
from pathlib import Path

import httpx
import numpy as np
import orjson

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _server import PG_HOST, PG_PORT, PG_USER, create_key, fresh_database, running_server  # noqa: E402
from fleetgen import motor_current  # noqa: E402

GOAL_RATIO = 0.9
SERIAL = "ING-0001"
COLUMNS = "axis_id, t_s, current_a, position_deg, velocity_deg_s"


def make_samples(n_samples: int, batch: int, seed: int = 0):
    """``n_samples`` of trapezoidal moves, ``batch`` samples a day, ending before today."""
    rng = np.random.default_rng(seed)
    n_days = math.ceil(n_samples / batch)
    today = datetime.now(UTC).timestamp() // 86_400.0
    samples = motor_current(rng, today - n_days - 1, n_days, batch)
    return {
        "t": samples.t_s[:n_samples],
        "current_a": samples.current_a[:n_samples],
        "position_deg": samples.position_deg[:n_samples],
        "velocity_deg_s": samples.velocity_deg_s[:n_samples],
    }


def payloads(samples: dict, batch: int) -> list[bytes]:
    n = len(samples["t"])
    return [
        orjson.dumps({name: values[i : i + batch].tolist() for name, values in samples.items()})
        for i in range(0, n, batch)
    ]


def post_all(base_url: str, key: str, bodies: list[bytes], serial: str, axis: str) -> float:
    """Seconds to POST every body on one keep-alive connection (each must answer 201)."""
    headers = {"Authorization": f"Bearer {key}", "Content-Type": "application/json"}
    path = f"/api/v1/heads/{serial}/axes/{axis}/current"
    with httpx.Client(base_url=base_url, headers=headers, timeout=300.0) as client:
        client.get("/api/v1/health")  # open the connection before the clock starts
        start = time.perf_counter()
        for body in bodies:
            response = client.post(path, content=body)
            if response.status_code != 201:
                raise RuntimeError(f"POST answered {response.status_code}: {response.text[:300]}")
        return time.perf_counter() - start


def create_head(base_url: str, admin_key: str, serial: str) -> None:
    response = httpx.post(
        f"{base_url}/api/v1/heads",
        json={"serial": serial, "name": "ingest bench", "machine": "bench", "site": "bench"},
        headers={"Authorization": f"Bearer {admin_key}"},
    )
    if response.status_code != 201:
        raise RuntimeError(f"creating the head answered {response.status_code}: {response.text}")


def write_csv(path: Path, axis_id: int, samples: dict) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerows(
            zip(
                [axis_id] * len(samples["t"]),
                *(samples[name].tolist() for name in samples),
                strict=True,
            )
        )


def psql(dbname: str, command: str) -> float:
    """Wall seconds of one ``psql -c`` (process start included, as an operator would run it)."""
    start = time.perf_counter()
    subprocess.run(
        ["psql", "-h", PG_HOST, "-p", str(PG_PORT), "-U", PG_USER, "-d", dbname, "-qXc", command],
        check=True,
    )
    return time.perf_counter() - start


def sql(url: str, statement: str):
    import psycopg

    dsn = url.replace("postgresql+psycopg://", "postgresql://")
    with psycopg.connect(dsn, autocommit=True) as connection:
        cursor = connection.execute(statement)
        return cursor.fetchall() if cursor.description else None


def axis_id_of(url: str, serial: str, axis: str) -> int:
    return sql(
        url,
        f"SELECT axes.id FROM axes JOIN heads ON heads.id = axes.head_id "
        f"WHERE heads.serial = '{serial}' AND axes.name = '{axis}'",
    )[0][0]


def raw_copy(url: str, dbname: str, table: str, csv_path: Path) -> float:
    """psql's \\copy from CSV into a table of current_samples' shape and indexes."""
    sql(url, f"DROP TABLE IF EXISTS {table}")
    sql(url, f"CREATE TABLE {table} (LIKE current_samples INCLUDING ALL)")
    sql(url, "CHECKPOINT")
    seconds = psql(dbname, f"\\copy {table} ({COLUMNS}) FROM '{csv_path}' WITH (FORMAT csv)")
    count = sql(url, f"SELECT count(*) FROM {table}")[0][0]
    return seconds, count


def breakdown(url: str, serial: str, axis_name: str, bodies: list[bytes], repeats: int) -> dict:
    """Median seconds per phase of the server's work for one batch, in this process."""
    from shimcast.database import make_engine, make_sessionmaker
    from shimcast.fleet.service import get_axis
    from shimcast.measurements.bulk import parse_current_batch, pgcopy_binary, write_current_batch
    from shimcast.measurements.service import fold_current_days

    engine = make_engine(url)
    phases: dict[str, list[float]] = {
        k: [] for k in ("parse", "pgcopy_build", "copy_write", "fold", "commit")
    }
    with make_sessionmaker(engine)() as session:
        axis = get_axis(session, serial, axis_name)
        for body in bodies[:repeats]:
            t0 = time.perf_counter()
            batch = parse_current_batch(body, max_samples=100_000, now_s=time.time())
            t1 = time.perf_counter()
            pgcopy_binary(axis.id, batch)  # timed alone: the cost inside write_current_batch
            t2 = time.perf_counter()
            write_current_batch(session, axis.id, batch)
            t3 = time.perf_counter()
            fold_current_days(session, axis, batch)
            session.flush()
            t4 = time.perf_counter()
            session.commit()
            t5 = time.perf_counter()
            phases["parse"].append(t1 - t0)
            phases["pgcopy_build"].append(t2 - t1)
            phases["copy_write"].append(t3 - t2)
            phases["fold"].append(t4 - t3)
            phases["commit"].append(t5 - t4)
    engine.dispose()
    return {k: statistics.median(v) for k, v in phases.items()}


class RestTarget:
    """The server on ``url`` with head ING-0001 and an ingest key, warmed up."""

    def __init__(self, url: str, warm_body: bytes):
        self.url = url
        self.warm_body = warm_body
        self._server = None

    def __enter__(self) -> RestTarget:
        admin = create_key(self.url, "admin")
        self.key = create_key(self.url, "ingest")
        self._server = running_server(self.url)
        self.base_url = self._server.__enter__()
        create_head(self.base_url, admin, SERIAL)
        # Warm the server's code paths on the other axis, outside the clock.
        post_all(self.base_url, self.key, [self.warm_body], SERIAL, "C")
        return self

    def __exit__(self, *exc) -> None:
        self._server.__exit__(*exc)

    def post(self, bodies: list[bytes]) -> float:
        return post_all(self.base_url, self.key, bodies, SERIAL, "A")

    def transport(self, bodies: list[bytes]) -> list[float]:
        """Seconds per POST of each body to an unknown head: HTTP, body read, key check, 404."""
        headers = {"Authorization": f"Bearer {self.key}", "Content-Type": "application/json"}
        seconds = []
        with httpx.Client(base_url=self.base_url, headers=headers, timeout=300.0) as client:
            client.get("/api/v1/health")
            for body in bodies:
                start = time.perf_counter()
                response = client.post("/api/v1/heads/NO-SUCH-HEAD/axes/A/current", content=body)
                seconds.append(time.perf_counter() - start)
                assert response.status_code == 404, response.status_code
        return seconds


def empty_current_tables(url: str) -> None:
    sql(url, "TRUNCATE current_samples, current_days")
    sql(url, "VACUUM ANALYZE current_samples")
    sql(url, "CHECKPOINT")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="200,000 samples, batches of 50,000")
    parser.add_argument("--samples", type=int, default=None)
    parser.add_argument("--batch", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=None, help="runs of each path (median)")
    parser.add_argument("--no-sqlite", action="store_true")
    args = parser.parse_args()
    n_samples = args.samples or (200_000 if args.quick else 1_000_000)
    batch = args.batch or (50_000 if args.quick else 100_000)
    repeats = args.repeats or (1 if args.quick else 7)

    started = time.perf_counter()
    print(
        f"ingest bench {date.today()}: {n_samples:,} samples in batches of {batch:,}, "
        f"{repeats} run(s) of each path, median shown"
    )
    samples = make_samples(n_samples, batch)
    bodies = payloads(samples, batch)
    print(f"payload {sum(map(len, bodies)) / len(bodies) / 1e6:.1f} MB a batch (JSON)")

    runs: dict[str, list[float]] = {"rest": [], "raw": []}
    with fresh_database("ingest") as url, tempfile.TemporaryDirectory() as directory:
        dbname = url.rsplit("/", 1)[1]
        with RestTarget(url, bodies[0]) as target:
            csv_path = Path(directory) / "current.csv"
            write_csv(csv_path, axis_id_of(url, SERIAL, "A"), samples)
            for _ in range(repeats):  # interleaved, each into an empty table
                empty_current_tables(url)
                sql(url, "CHECKPOINT")
                runs["rest"].append(target.post(bodies))
                stored = sql(url, "SELECT count(*) FROM current_samples")[0][0]
                assert stored == n_samples, stored
                seconds, count = raw_copy(url, dbname, "current_samples_raw", csv_path)
                assert count == n_samples
                runs["raw"].append(seconds)
            sql(url, "DROP TABLE current_samples_raw")
            empty_current_tables(url)
            phases = breakdown(url, SERIAL, "A", bodies, repeats=min(3, len(bodies)))
            transport = statistics.median(target.transport(bodies[: min(3, len(bodies))]))

    if not args.no_sqlite:
        runs["sqlite"] = []
        with fresh_database("ingest", "sqlite") as url, RestTarget(url, bodies[0]) as target:
            for _ in range(repeats):
                runs["sqlite"].append(target.post(bodies))

    seconds = {name: statistics.median(values) for name, values in runs.items()}
    rate = {name: n_samples / value for name, value in seconds.items()}
    labels = {
        "rest": "REST POST -> PostgreSQL (binary COPY + fold)",
        "raw": "psql \\copy CSV, LIKE current_samples INCLUDING ALL",
        "sqlite": "REST POST -> SQLite (info)",
    }
    print()
    print(f"{'path':<48}{'seconds':>10}{'samples/s':>14}   runs (s)")
    for name, label in labels.items():
        if name in seconds:
            each = " ".join(f"{v:.2f}" for v in runs[name])
            print(f"{label:<48}{seconds[name]:>10.2f}{rate[name]:>14,.0f}   {each}")
    print()
    ratio = rate["rest"] / rate["raw"]
    verdict = "met" if ratio >= GOAL_RATIO else "NOT met"
    print(f"ratio REST / raw COPY {ratio:5.2f}  (goal >= {GOAL_RATIO}: {verdict})")
    print()
    print(f"one batch of {batch:,}, in-process phases (median of up to 3 batches), ms:")
    for name in phases:
        print(f"  {name:<14}{phases[name] * 1e3:>10.1f}")
    total = sum(v for k, v in phases.items() if k != "pgcopy_build")
    print(f"  {'sum':<14}{total * 1e3:>10.1f}")
    print("  (pgcopy_build is inside copy_write; the rest of copy_write is PostgreSQL's COPY)")
    print(f"  HTTP transport of one body (POST to an unknown head, 404): {transport * 1e3:.1f} ms")
    print(
        f"  REST wall per batch: {seconds['rest'] / len(bodies) * 1e3:.0f} ms; raw \\copy per "
        f"{batch:,}: {seconds['raw'] / len(bodies) * 1e3:.0f} ms"
    )
    print(f"bench wall time {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
