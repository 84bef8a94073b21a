#!/usr/bin/env python3
"""Row-for-row check of a sharded result directory against an unsharded run of the same study.

Usage: python tests/cluster/check.py REFERENCE_DIR RESULT_DIR

Reads DIR/summary/*.parquet of both with pyarrow.dataset and checks: the summary directory holds
only committed parts (part-NNNNN.parquet, no temporary files), every run_id occurs exactly once
in each, both hold the same run_ids (0..N-1 of the reference's manifest), the same columns with
the same types, and, sorted by run_id, every column is equal value for value (floats bit for
bit: NaN equals NaN, -0.0 differs from 0.0; nulls in the same rows). Prints one line and exits 0,
or names the first differences and exits 1. Used by tests/cluster/run.sh.
"""

import glob
import json
import os
import re
import sys

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds


def load(result_dir):
    """The summary table of RESULT_DIR sorted by run_id, and the problems found reading it."""
    problems = []
    names = sorted(os.listdir(os.path.join(result_dir, "summary")))
    stray = [n for n in names if not re.fullmatch(r"part-\d{5}\.parquet", n)]
    if stray:
        problems.append(f"{result_dir}/summary: not committed parts: {stray[:5]}")
    parts = sorted(glob.glob(os.path.join(result_dir, "summary", "part-*.parquet")))
    table = ds.dataset(parts, format="parquet").to_table()
    ids = table.column("run_id")
    distinct = pc.count_distinct(ids).as_py()
    if distinct != table.num_rows:
        counts = pc.value_counts(ids)
        dup = [c["values"].as_py() for c in counts if c["counts"].as_py() > 1][:5]
        problems.append(
            f"{result_dir}: {table.num_rows} rows but {distinct} distinct run_ids (repeated: {dup})"
        )
    return table.sort_by("run_id"), problems


def bits(column):
    """The column as comparable values: floats as their IEEE bit patterns, nulls as None."""
    column = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    if pa.types.is_floating(column.type):
        width = {16: pa.uint16(), 32: pa.uint32(), 64: pa.uint64()}[column.type.bit_width]
        valid = column.is_valid().to_pylist()
        raw = column.view(width).to_pylist()
        return [r if v else None for r, v in zip(raw, valid)]
    return column.to_pylist()


def main():
    if len(sys.argv) != 3:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    ref_dir, out_dir = sys.argv[1], sys.argv[2]
    total = json.load(open(os.path.join(ref_dir, "manifest.json")))["runs"]["total"]
    ref, problems = load(ref_dir)
    got, more = load(out_dir)
    problems += more
    want_ids = list(range(total))
    if ref.column("run_id").to_pylist() != want_ids:
        problems.append(f"{ref_dir}: run_ids are not 0..{total - 1}")
    got_ids = got.column("run_id").to_pylist()
    if got_ids != want_ids:
        missing = sorted(set(want_ids) - set(got_ids))
        extra = sorted(set(got_ids) - set(want_ids))
        problems.append(
            f"{out_dir}: {len(got_ids)} rows; missing run_ids {missing[:5]}"
            f"{'...' if len(missing) > 5 else ''} ({len(missing)}), unexpected {extra[:5]}"
        )
    ref_schema = [(f.name, str(f.type)) for f in ref.schema]
    got_schema = [(f.name, str(f.type)) for f in got.schema]
    if ref_schema != got_schema:
        problems.append(f"columns differ:\n  reference {ref_schema}\n  result    {got_schema}")
    if not problems:
        for name in ref.column_names:
            a, b = bits(ref.column(name)), bits(got.column(name))
            diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
            if diff:
                i = diff[0]
                problems.append(
                    f"column {name}: {len(diff)} rows differ, first at run_id {got_ids[i]}: "
                    f"{ref.column(name)[i].as_py()!r} (unsharded) vs {got.column(name)[i].as_py()!r}"
                )
    if problems:
        for p in problems:
            print(f"cluster check: {p}", file=sys.stderr)
        return 1
    print(
        f"cluster check: {out_dir}: {got.num_rows} rows x {got.num_columns} columns, each run_id "
        f"once, identical to the unsharded run {ref_dir}",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
