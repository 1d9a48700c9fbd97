"""The same three queries in Polars, and a check that DuckDB and Polars agree.

    python scripts/recipes/recipes.py DIR [EXPECTED_CONFIGS EXPECTED_HEIGHTS EXPECTED_LATERALS [AXIS,AXIS...]]

DIR holds a `bumpsweep run` and, for the height table and the utilisation
by lateral position, a `bumpsweep limit` of the same sweep (without it only
the DAF recipe runs, and says so). Any sweep works: the configurations are
keyed by the swept parameters the run has (the columns with a dot in their
name, in the sweep's axis order), and the utilisation is the one on the
limit's basis (limits.parquet `moment_basis`: "total" uses
`total_moment_utilisation`, "vehicle" `moment_utilisation`). With the
expected row counts (CI passes them for the bundled sweeps) they are
asserted; with the expected axes (comma-separated, "" for none) so are the
swept parameters found.
"""
import json
import pathlib
import sys

import duckdb
import polars as pl

HERE = pathlib.Path(__file__).parent


def swept_axes(columns):
    """The swept parameters among a table's columns: their names are dotted paths."""
    return [c for c in columns if "." in c]


def manifest_axes(d):
    """The swept parameters the manifest lists (`sweep.KEY`, the height excluded), if there is one."""
    m = pathlib.Path(d, "manifest.json")
    if not m.exists():
        return None
    sweep = json.loads(m.read_text()).get("sweep", {})
    return sorted(k[len("sweep."):] for k in sweep if k.startswith("sweep.") and k != "sweep.bump.height")


def limits(d):
    return pl.read_parquet(f"{d}/limits.parquet")


def basis(d):
    """The limit's moment basis and the summary column of the utilisation on it."""
    b = limits(d)["moment_basis"][0]
    return b, ("moment_utilisation" if b == "vehicle" else "total_moment_utilisation")


def cm(column):
    """A height (m, never negative) in cm to 0.1 cm, a tie rounded away from
    zero as DuckDB's round() does (Polars' round() takes a tie to even: a
    bisected 4.25 cm would read 4.2 in one recipe and 4.3 in the other)."""
    return ((100 * pl.col(column)) * 10 + 0.5).floor() / 10


def height_selection(d):
    t = limits(d)
    cols = swept_axes(t.columns) + ["criterion"]
    out = t.select(
        *cols,
        "moment_basis",
        cm("limit_height_m").alias("limit_cm"),
        cm("min_useful_height_m").alias("useful_cm"),
        cm("recommended_height_m").alias("recommended_cm"),
        "recommended_by",
        "status",
    )
    # DuckDB's ORDER BY ALL: every column in order, nulls last.
    return out.sort(out.columns, nulls_last=True)


def summary(d):
    # Predicate pushdown: the float statistics let Polars skip row groups.
    return pl.scan_parquet(f"{d}/summary/**/*.parquet").filter(pl.col("status") == "ok")


def daf_vs_height(d):
    return (
        summary(d)
        .group_by("bump_height_m")
        .agg(
            pl.len().alias("scenarios"),
            pl.col("daf").mean().alias("mean_daf"),
            pl.col("daf").min().alias("min_daf"),
            pl.col("daf").max().alias("max_daf"),
        )
        .sort("bump_height_m")
        .collect()
    )


def peak_by_lateral(d):
    b, util = basis(d)
    return (
        summary(d)
        .group_by("lateral_m")
        .agg(
            pl.len().alias("scenarios"),
            pl.col("eta").max().alias("eta"),
            pl.col("peak_moment_Nm").max().alias("max_peak_moment_Nm"),
            pl.col(util).max().alias("max_utilisation"),
            pl.lit(b).alias("moment_basis"),
        )
        .sort("lateral_m")
        .collect()
    )


def check_basis(d, table):
    """The utilisation is the limit's: on "total", dead + vehicle over the design moment,
    here recomputed from other columns (design = peak / moment_utilisation)."""
    b, _ = basis(d)
    s = summary(d).filter(pl.col("moment_utilisation") > 0)
    ratio = (pl.col("total_peak_moment_Nm") * pl.col("moment_utilisation") / pl.col("peak_moment_Nm"))
    want = (ratio if b == "total" else pl.col("moment_utilisation")).max().alias("want")
    got = table.join(s.group_by("lateral_m").agg(want).collect(), on="lateral_m", how="left")
    # No design moment: no utilisation on either basis.
    assert got.filter(pl.col("want").is_null())["max_utilisation"].is_null().all(), got
    known = got.filter(pl.col("want").is_not_null())
    worst = ((known["max_utilisation"] - known["want"]).abs() / known["want"]).max()
    assert worst is None or worst <= 1e-12, f"utilisation not on the {b!r} basis: {worst}"


def duck(name, d):
    sql = (HERE / f"{name}.sql").read_text().replace("$DIR", str(d))
    return duckdb.sql(sql).pl()


def main():
    d = sys.argv[1]
    expected = [int(x) for x in sys.argv[2:5]] if len(sys.argv) >= 5 else None
    expected_axes = sys.argv[5] if len(sys.argv) >= 6 else None
    have_limits = pathlib.Path(d, "limits.parquet").exists()
    recipes = [("height_selection", height_selection, 0), ("daf_vs_height", daf_vs_height, 1), ("peak_by_lateral", peak_by_lateral, 2)]
    if have_limits:
        axes = swept_axes(limits(d).columns)
        print(f"swept parameters (configuration keys): {', '.join(axes) or 'none (the height alone)'}; "
              f"moment basis {basis(d)[0]!r}")
        from_manifest = manifest_axes(d)
        if from_manifest is not None:
            assert sorted(axes) == from_manifest, f"limits.parquet axes {axes}, manifest {from_manifest}"
        if expected_axes is not None:
            want = [a for a in expected_axes.split(",") if a]
            assert axes == want, f"axes {axes}, expected {want}"
    else:
        print(f"{d} has no limits.parquet (no `bumpsweep limit` run): height_selection and peak_by_lateral, "
              "which need the limit's configurations and moment basis, are skipped")
        recipes = [r for r in recipes if r[0] == "daf_vs_height"]
    for name, polars_fn, i in recipes:
        a, b = duck(name, d), polars_fn(d)
        print(f"== {name}: {a.height} rows (DuckDB), {b.height} rows (Polars)")
        print(b.head(6))
        assert a.height == b.height, f"{name}: DuckDB {a.height} rows, Polars {b.height}"
        assert a.columns == b.columns, f"{name}: columns differ: {a.columns} / {b.columns}"
        for col in a.columns:
            if a[col].dtype.is_numeric():
                diff = (a[col].cast(pl.Float64) - b[col].cast(pl.Float64)).abs().max()
                assert diff is None or diff <= 1e-9 * max(1.0, float(b[col].abs().max() or 0)), (name, col, diff)
            else:
                assert a[col].to_list() == b[col].to_list(), (name, col)
        if expected:
            assert a.height == expected[i], f"{name}: {a.height} rows, expected {expected[i]}"
        if name == "peak_by_lateral":
            check_basis(d, b)
    print("recipes: DuckDB and Polars agree" + (" on the expected row counts" if expected else ""))


if __name__ == "__main__":
    main()
