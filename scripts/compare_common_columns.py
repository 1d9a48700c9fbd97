#!/usr/bin/env python3
"""Compares two `bumpsweep run` directories on the summary columns they share,
bit for bit (floats by their IEEE bytes), and names the columns only the
second has: how a version that adds columns is checked against an older one.

    python3 scripts/compare_common_columns.py OLD_DIR NEW_DIR   (needs pyarrow)
"""
import sys, struct, pyarrow.dataset as ds
a = ds.dataset(sys.argv[1] + "/summary", format="parquet").to_table().sort_by("scenario_id")
b = ds.dataset(sys.argv[2] + "/summary", format="parquet").to_table().sort_by("scenario_id")
common = [c for c in a.column_names if c in b.column_names]
extra = [c for c in b.column_names if c not in a.column_names]
assert a.num_rows == b.num_rows, (a.num_rows, b.num_rows)
key = lambda v: struct.pack("<d", v) if isinstance(v, float) else v
bad = [c for c in common if [key(v) for v in a[c].to_pylist()] != [key(v) for v in b[c].to_pylist()]]
print(("bit-identical" if not bad else "DIFFER " + ",".join(bad)) + f": {a.num_rows} rows, {len(common)} common columns; new columns {extra}")
