"""Feeds ridesweep's own summary rows of a Sobol' and a Morris design to SALib 1.6.0 and checks
that `ridesweep analyze` found the same point estimates (to 1e-9).

Usage: python tests/sensitivity_salib.py SOBOL_DIR MORRIS_DIR

The problem (names, bounds) and the design come back from the result directories only: the
study in manifest.json, and the axis columns of the summary.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds
import pyarrow.parquet as pq
from SALib.analyze import morris as salib_morris
from SALib.analyze import sobol as salib_sobol

TOL = 1e-9


def load(result_dir):
    manifest = json.loads((result_dir / "manifest.json").read_text())
    block = manifest["study"]["document"]["sweep"][0]["sample"]
    # The order of the parameters is the order of the axis columns (the file's order; the
    # recorded document has its keys sorted).
    names = [a for a in manifest["study"]["axes"] if a in block["ranges"]]
    problem = {
        "num_vars": len(names),
        "names": names,
        "bounds": [block["ranges"][n] for n in names],
    }
    table = ds.dataset(result_dir / "summary", format="parquet").to_table()
    table = table.sort_by("run_id")
    assert table.column("run_id").to_pylist() == list(range(table.num_rows))
    assert set(table.column("status").to_pylist()) == {"ok"}
    return block, problem, table


def check_close(what, ours, theirs):
    ours, theirs = np.asarray(ours, float), np.asarray(theirs, float)
    worst = float(np.max(np.abs(ours - theirs)))
    assert worst <= TOL, f"{what}: ridesweep {ours} vs SALib {theirs} (worst {worst:.3g})"
    return worst


def check_sobol(result_dir):
    block, problem, table = load(result_dir)
    second = bool(block.get("second_order", False))
    d = problem["num_vars"]
    per = 2 * d + 2 if second else d + 2
    assert table.num_rows == block["n"] * per
    # The design is the summary: row A_i and B_i give the AB_i^(j) rows column by column.
    x = np.column_stack([table.column(n).to_numpy() for n in problem["names"]])
    base = x.reshape(block["n"], per, d)
    for j in range(d):
        ab = base[:, 0, :].copy()
        ab[:, j] = base[:, per - 1, j]
        assert np.array_equal(base[:, 1 + j, :], ab), "AB rows are not A with column j from B"
    ours_table = pq.read_table(result_dir / "sensitivity" / "sobol.parquet")
    # The analysis's settings as pyarrow shows them (the schema's metadata; it was None).
    md = ours_table.schema.metadata or {}
    assert md.get(b"ridesweep.design") == b"sobol", md.keys()
    assert len(md.get(b"ridesweep.study_hash", b"")) == 64, md.keys()
    ours = ours_table.to_pandas()
    s2 = None
    if second:
        s2 = pq.read_table(result_dir / "sensitivity" / "sobol_s2.parquet").to_pandas()
    conv = pq.read_table(result_dir / "sensitivity" / "sobol_convergence.parquet").to_pandas()
    outputs = list(dict.fromkeys(ours["output"]))
    assert outputs, "no output analysed"
    worst = 0.0
    for out in outputs:
        y = table.column(out).to_numpy(zero_copy_only=False).astype(float)
        si = salib_sobol.analyze(problem, y, calc_second_order=second, num_resamples=10, seed=1)
        mine = ours[ours["output"] == out].set_index("parameter").loc[problem["names"]]
        worst = max(worst, check_close(f"{out} S1", mine["s1"], si["S1"]))
        worst = max(worst, check_close(f"{out} ST", mine["st"], si["ST"]))
        assert (mine["s1_conf"] >= 0).all() and (mine["st_conf"] >= 0).all()
        if second:
            for j in range(d):
                for k in range(j + 1, d):
                    row = s2[
                        (s2["output"] == out)
                        & (s2["parameter_i"] == problem["names"][j])
                        & (s2["parameter_j"] == problem["names"][k])
                    ]
                    assert len(row) == 1
                    worst = max(worst, check_close(f"{out} S2[{j},{k}]", row["s2"], si["S2"][j, k]))
        # Convergence: SALib on the first m base rows.
        for m in sorted(set(conv[conv["output"] == out]["base_rows"])):
            sub = salib_sobol.analyze(
                problem, y[: m * per], calc_second_order=second, num_resamples=10, seed=1
            )
            c = conv[(conv["output"] == out) & (conv["base_rows"] == m)]
            c = c.set_index("parameter").loc[problem["names"]]
            worst = max(worst, check_close(f"{out} S1 at {m} rows", c["s1"], sub["S1"]))
            worst = max(worst, check_close(f"{out} ST at {m} rows", c["st"], sub["ST"]))
    print(f"sobol: {len(outputs)} outputs x {d} parameters match SALib (worst {worst:.2e})")


def check_morris(result_dir):
    block, problem, table = load(result_dir)
    d = problem["num_vars"]
    assert table.num_rows == block["trajectories"] * (d + 1)
    x = np.column_stack([table.column(n).to_numpy() for n in problem["names"]])
    ours = pq.read_table(result_dir / "sensitivity" / "morris.parquet").to_pandas()
    outputs = list(dict.fromkeys(ours["output"]))
    worst = 0.0
    for out in outputs:
        y = table.column(out).to_numpy(zero_copy_only=False).astype(float)
        si = salib_morris.analyze(problem, x, y, num_levels=block["levels"], num_resamples=10, seed=1)
        mine = ours[ours["output"] == out].set_index("parameter").loc[problem["names"]]
        for ours_key, theirs_key in [("mu", "mu"), ("mu_star", "mu_star"), ("sigma", "sigma")]:
            scale = max(1.0, float(np.max(np.abs(si[theirs_key]))))
            worst = max(
                worst,
                check_close(f"{out} {ours_key} (relative)", mine[ours_key] / scale,
                            np.asarray(si[theirs_key]) / scale),
            )
    print(f"morris: {len(outputs)} outputs x {d} parameters match SALib (worst relative {worst:.2e})")


if __name__ == "__main__":
    check_sobol(Path(sys.argv[1]))
    check_morris(Path(sys.argv[2]))
    print("2 passed, 0 failed")
