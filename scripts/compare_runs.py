#!/usr/bin/env python3
"""Compares two `bumpsweep run` directories column by column, on every
dataset they both have (summary, girders, limits.parquet): per float column
the largest relative difference |a - b| / max(|a|, |b|) (0 = bit for bit)
and, in brackets, the largest difference relative to the column's scale
(its largest |value|: a least moment of -101 N·m beside peaks of 1.5 MN·m is
compared at the scale of the moments); per other column the number of rows
that differ. How a faster version is
checked against the one before it (the accuracy contract of
docs/dev/measuring.md#results-unchanged: peaks within 1e-12 of their scale).

    python3 scripts/compare_runs.py OLD_DIR NEW_DIR [--tol 1e-12] [--peaks-only]

Exit status 1 when a peak column (`peak_*`, `min_*`, `*_moment_Nm`,
`*_deflection_m`, `*_accel_m_s2`, `*_force_N`, `daf`, `*strain*`) differs by
more than --tol at its scale, or an integer/text column differs (a tire that
just touches 0 N may count one lift-off more in one version: such rows are
listed). Needs pyarrow.
"""
import math, os, sys, struct
import pyarrow.dataset as ds
import pyarrow.parquet as pq

args = [a for a in sys.argv[1:] if not a.startswith("--")]
tol = 1e-12
if "--tol" in sys.argv:
    tol = float(sys.argv[sys.argv.index("--tol") + 1])
    args = [a for a in args if a != sys.argv[sys.argv.index("--tol") + 1]]
old, new = args[0], args[1]

def tables(d):
    out = {}
    for name in ("summary", "girders"):
        p = os.path.join(d, name)
        if os.path.isdir(p) and any(f.endswith(".parquet") for _, _, fs in os.walk(p) for f in fs):
            t = ds.dataset(p, format="parquet").to_table()
            keys = [k for k in ("scenario_id", "girder") if k in t.column_names]
            out[name] = t.sort_by([(k, "ascending") for k in keys])
    p = os.path.join(d, "limits.parquet")
    if os.path.exists(p):
        out["limits"] = pq.read_table(p)
    return out

def is_peak(c):
    return (c.startswith(("peak_", "min_", "governing_peak", "decay_")) or c == "daf" or "strain" in c
            or c.endswith(("_moment_Nm", "_deflection_m", "_accel_m_s2", "_force_N")))

A, B = tables(old), tables(new)
bad = False
for name in sorted(set(A) & set(B)):
    a, b = A[name], B[name]
    if a.num_rows != b.num_rows:
        print(f"{name}: row counts differ ({a.num_rows} vs {b.num_rows})")
        bad = True
        continue
    worst = []
    same = 0
    for c in [c for c in a.column_names if c in b.column_names]:
        x, y = a[c].to_pylist(), b[c].to_pylist()
        if all(isinstance(v, float) or v is None for v in x + y) and any(isinstance(v, float) for v in x):
            r = 0.0
            d = 0.0
            scale = max([abs(u) for u in x + y if u is not None and math.isfinite(u)] or [0.0])
            for u, v in zip(x, y):
                if u is None or v is None or (math.isnan(u) and math.isnan(v)):
                    if (u is None) != (v is None):
                        r = d = math.inf
                    continue
                if struct.pack("<d", u) != struct.pack("<d", v):
                    r = max(r, abs(u - v) / max(abs(u), abs(v), 1e-300))
                    d = max(d, abs(u - v) / max(scale, 1e-300))
            if r == 0.0:
                same += 1
            else:
                worst.append((r, f"{c} [{d:.1e}]"))
                if is_peak(c) and d > tol:
                    bad = True
        else:
            n = sum(u != v for u, v in zip(x, y))
            if n == 0:
                same += 1
            else:
                ids = [i for i, (u, v) in enumerate(zip(x, y)) if u != v][:5]
                key = "scenario_id" if "scenario_id" in a.column_names else None
                rows = [a[key][i].as_py() for i in ids] if key else ids
                worst.append((math.inf, f"{c} ({n} rows, e.g. {rows})"))
                if c not in ("warnings",):
                    bad = True
    worst.sort(reverse=True)
    print(f"{name}: {a.num_rows} rows, {same} columns bit for bit" + (
        "; differing: " + ", ".join(f"{c} {r:.1e}" for r, c in worst) if worst else ""))
sys.exit(1 if bad else 0)
