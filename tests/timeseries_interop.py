#!/usr/bin/env python3
"""Interoperability check of a sweep's time-series dataset (DIR/timeseries/run_id=N/*.parquet).

Usage: python tests/timeseries_interop.py RESULT_DIR

Reads the Hive-partitioned dataset with pyarrow.dataset, DuckDB's read_parquet and
polars.scan_parquet and checks: the same run ids and row counts in all three, the contracted
columns (t_s, every coordinate with its rate and acceleration, rbar_j_n, r_d_j_n, f_t_j_n, s_j)
with units in the Arrow field metadata, samples every sample_dt_s, and, against the summary row
of each run: T_LC recomputed from s_j (the time of the samples in flight) agrees with t_lc_j_s
to the sampling step (one step per flight), and T_LC summed from the exact events in the
file's metadata equals t_lc_j_s to 1e-9 s (the sampled run integrates the flat lead-in that a
sweep skips, so the two agree to rounding, not bit for bit); run_id read as uint64 (the type
of every other table) when the readers are told the partition type; the road height under
each wheel z_d_j_m equal to the study's sine road recomputed at x = V t (the rear wheels the
wheelbase behind), and the seat acceleration equal to z_B'' + x phi_B'' + y psi_B'' at the seat
point recorded in the metadata. Prints "timeseries_interop: N passed, M failed".
Needs pyarrow, duckdb and polars.
"""

import glob
import json
import os
import sys
import traceback

COORDINATES = [("z_b", "m"), ("phi_b", "rad"), ("psi_b", "rad"), ("z_c1", "m"),
               ("psi_c1", "rad"), ("z_c2", "m"), ("psi_c2", "rad")]


def contracted_columns():
    cols = {"t_s": "s"}
    for name, unit in COORDINATES:
        cols[f"{name}_{unit}"] = unit
        cols[f"{name}_{unit}_per_s"] = f"{unit}/s"
        cols[f"{name}_{unit}_per_s2"] = f"{unit}/s^2"
    for j in range(1, 5):
        cols[f"rbar_{j}_n"] = "N"
        cols[f"r_d_{j}_n"] = "N"
        cols[f"f_t_{j}_n"] = "N"
        cols[f"s_{j}"] = ""
        cols[f"z_d_{j}_m"] = "m"
    cols["a_seat_m_per_s2"] = "m/s^2"
    return cols


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    result_dir = sys.argv[1]
    ts_dir = os.path.join(result_dir, "timeseries")
    files = sorted(glob.glob(os.path.join(ts_dir, "run_id=*", "*.parquet")))
    if not files:
        raise SystemExit(f"timeseries_interop: {ts_dir}: no partitions; run a sweep with "
                         "--time-series or outputs.time_series first")
    expected_ids = sorted(int(os.path.basename(os.path.dirname(f)).split("=")[1]) for f in files)
    pattern = os.path.join(ts_dir, "*", "*.parquet")
    summary_glob = os.path.join(result_dir, "summary", "*.parquet")
    counts = {}
    checks = []

    def check(name):
        def register(fn):
            checks.append((name, fn))
            return fn
        return register

    @check("pyarrow.dataset reads the Hive partitions with units")
    def _pyarrow():
        import pyarrow.dataset as ds
        import pyarrow.compute as pc
        d = ds.dataset(ts_dir, format="parquet", partitioning="hive")
        t = d.to_table()
        assert "run_id" in t.column_names, "run_id comes from the path"
        ids = sorted(set(t.column("run_id").to_pylist()))
        assert ids == expected_ids, (ids, expected_ids)
        for col, unit in contracted_columns().items():
            field = d.schema.field(col)
            assert field.metadata[b"unit"].decode() == unit, (col, field.metadata)
        counts["pyarrow"] = {r: int(pc.sum(pc.equal(t.column("run_id"), r)).as_py())
                             for r in expected_ids}

    @check("DuckDB reads the Hive partitions")
    def _duckdb():
        import duckdb
        rows = duckdb.sql(f"""
            select run_id, count(*), min(t_s), max(s_1)
            from read_parquet('{pattern}', hive_partitioning = true)
            group by run_id order by run_id
        """).fetchall()
        assert [int(r[0]) for r in rows] == expected_ids, rows
        assert all(r[2] == 0.0 and r[3] == 1 for r in rows), rows
        counts["duckdb"] = {int(r[0]): int(r[1]) for r in rows}

    @check("Polars reads the Hive partitions")
    def _polars():
        import polars as pl
        df = (pl.scan_parquet(pattern, hive_partitioning=True)
              .group_by("run_id").agg(pl.len().alias("n"), pl.col("r_d_1_n").max().alias("r"))
              .sort("run_id").collect())
        assert df["run_id"].to_list() == expected_ids, df
        assert (df["r"] > 0).all(), df
        counts["polars"] = dict(zip(df["run_id"].to_list(), df["n"].to_list()))

    @check("the three readers agree on every run's row count")
    def _agree():
        assert counts["pyarrow"] == counts["duckdb"] == counts["polars"], counts

    @check("T_LC from s_j agrees with the summary to the sampling step, events to 1e-9 s")
    def _t_lc():
        import duckdb
        import pyarrow.parquet as pq
        cols = ", ".join(f"t_lc_{j}_s, lift_offs_{j}" for j in range(1, 5))
        summary = {int(r[0]): r[1:] for r in duckdb.sql(
            f"select run_id, {cols} from read_parquet('{summary_glob}') where status = 'ok'"
        ).fetchall()}
        for f in files:
            run_id = int(os.path.basename(os.path.dirname(f)).split("=")[1])
            if run_id not in summary:
                continue
            table = pq.read_table(f)
            meta = table.schema.metadata
            run = json.loads(meta[b"ridesweep.run"])
            events = json.loads(meta[b"ridesweep.events"])
            dt = run["sample_dt_s"]
            t = table.column("t_s").to_pylist()
            assert abs(t[1] - t[0] - dt) < 1e-12 and abs(t[-1] - run["t_max_s"]) < dt, (t[:3], t[-1])
            row = summary[run_id]
            for j in range(1, 5):
                t_lc, lifts = row[2 * (j - 1)], row[2 * (j - 1) + 1]
                s = table.column(f"s_{j}").to_pylist()
                sampled = sum(1 for v in s if v == 0) * dt
                tol = dt * (lifts + 1) + 1e-9
                assert abs(sampled - t_lc) <= tol, (run_id, j, sampled, t_lc, tol)
                # Flights from the located events, closed at t_max.
                total, start = 0.0, None
                for e in (e for e in events if e["wheel"] == j):
                    if e["lift_off"]:
                        start = e["t_s"]
                    elif start is not None:
                        total, start = total + e["t_s"] - start, None
                if start is not None:
                    total += run["t_max_s"] - start
                assert abs(total - t_lc) <= 1e-9, (run_id, j, total, t_lc)
                assert abs(run["t_lc_s"][j - 1] - t_lc) <= 1e-9, (run_id, j)

    @check("run_id as uint64 in pyarrow, DuckDB and Polars, as in the summary")
    def _uint64():
        import duckdb
        import polars as pl
        import pyarrow as pa
        import pyarrow.dataset as ds
        part = ds.partitioning(pa.schema([("run_id", pa.uint64())]), flavor="hive")
        t = ds.dataset(ts_dir, format="parquet", partitioning=part).to_table()
        assert t.schema.field("run_id").type == pa.uint64(), t.schema.field("run_id")
        summary_type = ds.dataset(os.path.join(result_dir, "summary"), format="parquet") \
            .schema.field("run_id").type
        assert summary_type == pa.uint64(), summary_type
        (ty,) = duckdb.sql(f"""select typeof(run_id) from read_parquet('{pattern}',
            hive_partitioning = true, hive_types = {{'run_id': UBIGINT}}) limit 1""").fetchall()[0]
        assert ty == "UBIGINT", ty
        df = pl.scan_parquet(pattern, hive_partitioning=True,
                             hive_schema={"run_id": pl.UInt64}).select("run_id").collect()
        assert df["run_id"].dtype == pl.UInt64, df.schema

    @check("road height under each wheel from the study's sine road, seat acceleration from q''")
    def _road_and_seat():
        import math
        import pyarrow.dataset as ds
        import pyarrow.parquet as pq
        runs = ds.dataset(os.path.join(result_dir, "runs"), format="parquet").to_table() \
            .to_pylist()
        wheelbase = {r["run_id"]: r["vehicle.a1"] + r["vehicle.a2"] for r in runs}
        checked = 0
        for f in files:
            table = pq.read_table(f)
            meta = table.schema.metadata
            doc = json.loads(meta[b"ridesweep.study"])
            run = json.loads(meta[b"ridesweep.run"])
            road = doc["road"]
            v = run["speed_kmh"] / 3.6
            axes = {a: x for a, x in run["axes"] if x is not None}
            if road.get("kind") == "sine" and "tyre" not in doc:
                t = table.column("t_s").to_pylist()
                for track, wheels in (("left", (1, 3)), ("right", (2, 4))):
                    p = {k: road[k] for k in ("amplitude_m", "wavelength_m", "start_s", "start_m")
                         if k in road}
                    p.update(road.get(track, {}))
                    for key in list(p) + ["amplitude_m", "wavelength_m", "start_s", "start_m"]:
                        for axis in (f"road.{key}", f"road.{track}.{key}"):
                            if axis in axes:
                                p[key] = axes[axis]
                    x0 = p["start_m"] if "start_m" in p else v * p["start_s"]
                    for j, behind in zip(wheels, (0.0, wheelbase[run["run_id"]])):
                        z = table.column(f"z_d_{j}_m").to_pylist()
                        for k in range(0, len(t), 5):
                            x = v * t[k] - behind
                            want = 0.0 if x < x0 else \
                                p["amplitude_m"] * math.sin(2 * math.pi * (x - x0) / p["wavelength_m"])
                            assert abs(z[k] - want) <= 1e-9, (f, j, k, z[k], want)
                checked += 1
            seat_x, seat_y = run["seat_m"]
            zb = table.column("z_b_m_per_s2").to_pylist()
            phi = table.column("phi_b_rad_per_s2").to_pylist()
            psi = table.column("psi_b_rad_per_s2").to_pylist()
            seat = table.column("a_seat_m_per_s2").to_pylist()
            for k in range(len(seat)):
                want = zb[k] + seat_x * phi[k] + seat_y * psi[k]
                assert abs(seat[k] - want) <= 1e-9 * max(1.0, abs(want)), (f, k)
        assert checked, "no sine-road run to check the road height against"

    passed = failed = 0
    for name, fn in checks:
        try:
            fn()
            print(f"ok   {name}")
            passed += 1
        except Exception:  # noqa: BLE001 - report every failing check
            print(f"FAIL {name}")
            traceback.print_exc()
            failed += 1
    print(f"timeseries_interop: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
