"""The same three queries in Polars, and a check that DuckDB and Polars agree.

    python scripts/recipes/recipes.py DIR [EXPECTED_CONFIGS EXPECTED_HEIGHTS EXPECTED_LATERALS]

DIR holds a `bumpsweep run` and a `bumpsweep limit` of the same sweep. With
the expected row counts (CI passes them for sweeps/limit-study.toml) they
are asserted.
"""
import pathlib
import sys

import duckdb
import polars as pl

HERE = pathlib.Path(__file__).parent


def height_selection(d):
    return (
        pl.read_parquet(f"{d}/limits.parquet")
        .select(
            pl.col("bump.lateral").alias("lateral_m"),
            pl.col("vehicle.body_mass").alias("body_mass_kg"),
            pl.col("bridge.span").alias("span_m"),
            (100 * pl.col("limit_height_m")).round(1).alias("limit_cm"),
            (100 * pl.col("min_useful_height_m")).round(1).alias("useful_cm"),
            (100 * pl.col("recommended_height_m")).round(1).alias("recommended_cm"),
            "recommended_by",
            "status",
        )
        .sort("span_m", "body_mass_kg", "lateral_m")
    )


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
    return (
        summary(d)
        .group_by("lateral_m")
        .agg(
            pl.len().alias("scenarios"),
            pl.col("eta").max().alias("eta"),
            pl.col("peak_moment_Nm").max().alias("max_peak_moment_Nm"),
            pl.col("moment_utilisation").max().alias("max_utilisation"),
        )
        .sort("lateral_m")
        .collect()
    )


def duck(name, d):
    sql = (HERE / f"{name}.sql").read_text().replace("$DIR", str(d))
    return duckdb.sql(sql).pl()


def main():
    d = sys.argv[1]
    expected = [int(x) for x in sys.argv[2:5]] if len(sys.argv) >= 5 else None
    for i, (name, polars_fn) in enumerate(
        [("height_selection", height_selection), ("daf_vs_height", daf_vs_height), ("peak_by_lateral", peak_by_lateral)]
    ):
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
    print("recipes: DuckDB and Polars agree" + (" on the expected row counts" if expected else ""))


if __name__ == "__main__":
    main()
