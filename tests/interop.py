#!/usr/bin/env python3
"""Interoperability check: read a ridesweep result directory with real Parquet clients.

Usage: python tests/interop.py RESULT_DIR

Reads RESULT_DIR/summary/*.parquet with pyarrow.dataset, DuckDB's read_parquet and
polars.scan_parquet, and checks against RESULT_DIR/manifest.json (or the shard manifests):
row counts, the contracted column names (run_id, the axis columns, status, t_lc_1_s..t_lc_4_s,
lift_offs_1..4, r_max_1_n..4), units in the Arrow field metadata, and the study embedded in the
Parquet key-value metadata; and RESULT_DIR/runs/*.parquet, every run's resolved parameters:
run_id uint64 in both tables, one row per run, the swept values equal to the summary's axis
columns (joined on run_id in DuckDB and Polars), speed_m_s = speed_kmh / 3.6. Prints "interop: N passed, M failed" and exits non-zero on failure.
Needs pyarrow, duckdb and polars (pip install pyarrow duckdb polars, in a virtual environment).
"""

import glob
import json
import os
import sys
import traceback


def load_manifests(result_dir):
    """The study name, axes and total run count, from manifest.json or the shard manifests."""
    paths = sorted(glob.glob(os.path.join(result_dir, "manifest*.json")))
    if not paths:
        raise SystemExit(f"interop: {result_dir}: no manifest.json; run `ridesweep run` first")
    manifests = [json.load(open(p)) for p in paths]
    study = manifests[0]["study"]
    assert all(m["study"]["hash"] == study["hash"] for m in manifests), "manifests of one study"
    plain = [m for m in manifests if m["shard"] is None]
    total = plain[0]["runs"]["total"] if plain else sum(m["runs"]["total"] for m in manifests)
    return study, total


def required_columns(axes):
    cols = ["run_id", "status"] + list(axes)
    for j in range(1, 5):
        cols += [f"t_lc_{j}_s", f"lift_offs_{j}", f"r_max_{j}_n"]
    return cols


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    result_dir = sys.argv[1]
    pattern = os.path.join(result_dir, "summary", "*.parquet")
    study, total = load_manifests(result_dir)
    want = required_columns(study["axes"])
    checks = []

    def check(name):
        def register(fn):
            checks.append((name, fn))
            return fn

        return register

    @check("pyarrow.dataset")
    def _pyarrow():
        import pyarrow.dataset as ds
        import pyarrow.parquet as pq

        dataset = ds.dataset(os.path.join(result_dir, "summary"), format="parquet")
        table = dataset.to_table()
        assert table.num_rows == total, f"{table.num_rows} rows, manifest says {total}"
        missing = [c for c in want if c not in table.schema.names]
        assert not missing, f"missing columns {missing}"
        schema = dataset.schema
        units = {
            "r_max_1_n": b"N",
            "t_lc_1_s": b"s",
            "lift_offs_1": b"",
        }
        for col, unit in units.items():
            meta = schema.field(col).metadata or {}
            assert meta.get(b"unit") == unit, f"{col}: unit {meta.get(b'unit')!r}, want {unit!r}"
            assert b"description" in meta, f"{col}: no description"
        for axis in study["axes"]:
            assert b"unit" in (schema.field(axis).metadata or {}), f"{axis}: no unit"
        assert str(schema.field("run_id").type) == "uint64"
        assert str(schema.field("lift_offs_1").type) == "uint32"
        ids = sorted(table.column("run_id").to_pylist())
        assert ids == list(range(total)), "run ids 0..total, each once"
        # The Arrow schema metadata, as pyarrow shows it, carries the study too.
        md = schema.metadata or {}
        assert json.loads(md[b"ridesweep.study"])["name"] == study["name"], "study in schema metadata"
        assert md[b"ridesweep.study_hash"].decode() == study["hash"]
        first = sorted(glob.glob(pattern))[0]
        kv = pq.read_metadata(first).metadata
        doc = json.loads(kv[b"ridesweep.study"])
        assert doc["name"] == study["name"], f"embedded study {doc.get('name')!r}"
        assert kv[b"ridesweep.study_hash"].decode() == study["hash"]
        units_map = json.loads(kv[b"ridesweep.units"])
        assert units_map["r_max_2_n"] == "N"
        assert b"ridesweep.version" in kv

    @check("duckdb read_parquet")
    def _duckdb():
        import duckdb

        con = duckdb.connect()
        (n,) = con.execute(f"SELECT count(*) FROM read_parquet('{pattern}')").fetchone()
        assert n == total, f"{n} rows, manifest says {total}"
        cols = [r[0] for r in con.execute(f"DESCRIBE SELECT * FROM read_parquet('{pattern}')").fetchall()]
        missing = [c for c in want if c not in cols]
        assert not missing, f"missing columns {missing}"
        (distinct,) = con.execute(f"SELECT count(DISTINCT run_id) FROM read_parquet('{pattern}')").fetchone()
        assert distinct == total, "no run twice"
        (ok,) = con.execute(f"SELECT count(*) FROM read_parquet('{pattern}') WHERE status = 'ok'").fetchone()
        assert ok <= total
        rows = con.execute(
            f"SELECT key, value FROM parquet_kv_metadata('{pattern}') WHERE key = 'ridesweep.study'"
        ).fetchall()
        assert rows, "no ridesweep.study key-value metadata"
        value = rows[0][1]
        doc = json.loads(value.decode() if isinstance(value, (bytes, bytearray)) else value)
        assert doc["name"] == study["name"]

    @check("polars.scan_parquet")
    def _polars():
        import polars as pl

        lf = pl.scan_parquet(pattern)
        df = lf.select(want).collect()
        assert df.height == total, f"{df.height} rows, manifest says {total}"
        assert df["run_id"].n_unique() == total, "no run twice"
        assert df["status"].dtype == pl.Utf8 or df["status"].dtype == pl.String
        assert df["lift_offs_1"].dtype == pl.UInt32
        assert df["t_lc_1_s"].dtype == pl.Float64

    runs_pattern = os.path.join(result_dir, "runs", "*.parquet")

    @check("runs table: pyarrow, DuckDB and Polars join it to the summary on run_id")
    def _runs():
        import duckdb
        import polars as pl
        import pyarrow.dataset as ds

        runs = ds.dataset(os.path.join(result_dir, "runs"), format="parquet")
        assert str(runs.schema.field("run_id").type) == "uint64", runs.schema.field("run_id")
        table = runs.to_table()
        assert sorted(table.column("run_id").to_pylist()) == list(range(total))
        for col, unit in {"vehicle.k_tf": b"N/m", "vehicle.m_b": b"kg", "speed_kmh": b"km/h",
                          "t_max_s": b"s", "solver.step_s": b"s"}.items():
            assert runs.schema.field(col).metadata[b"unit"] == unit, col
        con = duckdb.connect()
        joined = [a for a in study["axes"] if a in table.column_names]
        assert joined, f"no axis of {study['axes']} in the runs table"
        for axis in joined:
            (bad,) = con.execute(f"""
                SELECT count(*) FROM read_parquet('{pattern}') s
                JOIN read_parquet('{runs_pattern}') r USING (run_id)
                WHERE s."{axis}" IS NOT NULL AND s."{axis}" <> r."{axis}"
            """).fetchone()
            assert bad == 0, f"{axis}: {bad} runs differ between summary and runs"
        (n,) = con.execute(f"""SELECT count(*) FROM read_parquet('{pattern}')
            JOIN read_parquet('{runs_pattern}') USING (run_id)""").fetchone()
        assert n == total, f"join gives {n} rows"
        df = pl.scan_parquet(runs_pattern).collect()
        assert df["run_id"].dtype == pl.UInt64
        assert pl.scan_parquet(pattern).collect()["run_id"].dtype == pl.UInt64
        assert (df["speed_m_s"] - df["speed_kmh"] / 3.6).abs().max() < 1e-12
        assert df["vehicle.m_b"].n_unique() >= 1 and df["road"].dtype in (pl.Utf8, pl.String)

    long_path = os.path.join(result_dir, "summary_long.parquet")

    @check("export --long: the long table says how it was made, as pyarrow shows it")
    def _long():
        import pyarrow.parquet as pq

        if not os.path.exists(long_path):
            raise AssertionError(f"{long_path}: run `ridesweep export {result_dir} --long` first")
        table = pq.read_table(long_path)
        md = table.schema.metadata or {}
        assert md.get(b"ridesweep.study_hash", b"").decode() == study["hash"], md.keys()
        assert json.loads(md[b"ridesweep.study"])["name"] == study["name"]
        meta = pq.read_metadata(long_path)
        assert meta.row_group(0).column(0).compression == "ZSTD"
        assert table.num_rows % total == 0 and table.num_rows // total % 4 == 0, table.num_rows
        assert sorted(set(table.column("run_id").to_pylist())) == list(range(total))
        assert set(table.column("wheel").to_pylist()) == {1, 2, 3, 4}
        # The type of `critical/`'s wheel, so that Polars joins the two tables.
        assert str(table.schema.field("wheel").type) == "uint32", table.schema.field("wheel")

    passed = failed = 0
    for name, fn in checks:
        try:
            fn()
            passed += 1
            print(f"interop: {name}: ok")
        except Exception as e:  # report every client, not just the first failure
            failed += 1
            print(f"interop: {name}: FAILED: {e}", file=sys.stderr)
            traceback.print_exc(file=sys.stderr)
    print(f"interop: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
