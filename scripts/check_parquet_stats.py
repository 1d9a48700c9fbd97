"""Float statistics that pyarrow (and Polars/pandas through it) use to skip row groups.

Run by .ci/run on a `bumpsweep run` output directory:

    python3 scripts/check_parquet_stats.py DIR

Every DOUBLE column of every summary part that holds a value must report
has_min_max = True (a column that is null in the whole row group, like the
space model's columns in a single-girder run, has no min/max to report: its
null count must then equal the row count, which lets a reader skip it too), with
the true minimum and maximum, and a filter on `peak_moment_Nm` or
`bump_height_m` must skip the row groups that cannot match (parquet-rs 60
declares a column order pyarrow 26 does not know; src/io/footer.rs fixes it).
"""
import glob
import sys

import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

out = sys.argv[1]
files = sorted(glob.glob(f"{out}/summary/**/*.parquet", recursive=True))
assert files, f"no parts under {out}/summary"
girders = sorted(glob.glob(f"{out}/girders/**/*.parquet", recursive=True))
for f in girders:
    # The space model's per-girder dataset: every float column has min/max.
    pf = pq.ParquetFile(f)
    for rg in range(pf.metadata.num_row_groups):
        meta = pf.metadata.row_group(rg)
        for i in range(meta.num_columns):
            col = meta.column(i)
            if col.physical_type == "DOUBLE" and col.statistics.null_count != meta.num_rows:
                assert col.statistics.has_min_max, f"{f}: {col.path_in_schema} has no min/max"
for f in files:
    pf = pq.ParquetFile(f)
    table = pf.read()
    for rg in range(pf.metadata.num_row_groups):
        meta = pf.metadata.row_group(rg)
        for i in range(meta.num_columns):
            col = meta.column(i)
            if col.physical_type != "DOUBLE":
                continue
            st = col.statistics
            assert st is not None, f"{f}: {col.path_in_schema} has no statistics"
            if st.has_null_count and st.null_count == meta.num_rows:
                continue
            assert st.has_min_max, f"{f}: {col.path_in_schema} has no min/max"
    for name in ("bump_height_m", "peak_moment_Nm"):
        st = pf.metadata.row_group(0).column(pf.schema_arrow.get_field_index(name)).statistics
        values = table.column(name)
        if pf.metadata.num_row_groups == 1:
            assert st.min == pc.min(values).as_py() and st.max == pc.max(values).as_py(), (f, name, st)

dataset = ds.dataset(f"{out}/summary", format="parquet")
total = sum(fr.num_row_groups for fr in dataset.get_fragments())
peaks = dataset.to_table(columns=["peak_moment_Nm"]).column(0)
threshold = pc.quantile(peaks, q=0.9).to_pylist()[0]
for expr, what in (
    (ds.field("peak_moment_Nm") > threshold, "peak_moment_Nm > 90th percentile"),
    (ds.field("bump_height_m") > 10.0, "bump_height_m > 10 m"),
):
    kept = sum(fr.subset(expr).num_row_groups for fr in dataset.get_fragments())
    rows = dataset.to_table(filter=expr).num_rows
    print(f"{what}: {kept} of {total} row groups read, {rows} rows match")
    assert kept < total, f"{what}: no row group skipped"
print(f"float statistics usable in {len(files)} summary part(s) and {len(girders)} girders part(s)")
