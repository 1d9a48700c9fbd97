#!/usr/bin/env python3
"""`bumpsweep sensitivity` against SALib on the same points: reads a
saltelli run's summary (DIR/summary) and its DIR/sensitivity.parquet, feeds
SALib's sobol.analyze (calc_second_order=False: the same Saltelli 2010 S1
and Jansen 1999 ST, on the output centred by its mean) every (output,
configuration) group, and checks that the point estimates agree to 1e-9
(absolute, indices are O(1)) and that the 95 % half-widths agree within a
factor 2 (SALib's are 1.96 bootstrap standard deviations of its own
resamples, ours half the percentile interval of ours).

    python3 scripts/check_salib.py DIR
"""
import sys

import numpy as np
import pyarrow.dataset as ds
import pyarrow.parquet as pq
from SALib.analyze import sobol

d = sys.argv[1]
summary = ds.dataset(f"{d}/summary", format="parquet").to_table().to_pandas()
sens = pq.read_table(f"{d}/sensitivity.parquet").to_pandas()
params = list(dict.fromkeys(sens["parameter"]))
k = len(params)
n = int(summary["sample"].max() + 1) // (k + 2)
meta = {"output", "parameter", "S1", "S1_conf", "ST", "ST_conf", "censored_share"}
config = [c for c in sens.columns if c not in meta]
problem = {"num_vars": k, "names": params, "bounds": [[0.0, 1.0]] * k}
worst = {"S1": 0.0, "ST": 0.0}
ratios = []
groups = 0
for key, g in summary.groupby(config):
    g = g.sort_values("sample")
    assert len(g) == n * (k + 2) and (g["status"] == "ok").all(), "a whole design of ok rows per configuration"
    for out in dict.fromkeys(sens["output"]):
        f = g[out].to_numpy().reshape(k + 2, n)  # blocks A, B, AB1 … ABk
        # SALib's order without second-order indices: per base row A, AB1 … ABk, B.
        y = np.column_stack([f[0]] + [f[2 + i] for i in range(k)] + [f[1]]).ravel()
        si = sobol.analyze(problem, y, calc_second_order=False, num_resamples=1000, seed=1)
        key = key if isinstance(key, tuple) else (key,)
        mine = sens[(sens["output"] == out) & np.logical_and.reduce([sens[c] == v for c, v in zip(config, key)])]
        for i, p in enumerate(params):
            row = mine[mine["parameter"] == p].iloc[0]
            for s in ("S1", "ST"):
                worst[s] = max(worst[s], abs(row[s] - si[s][i]))
                ratios.append(row[f"{s}_conf"] / si[f"{s}_conf"][i])
        groups += 1
print(f"{groups} (configuration, output) groups, {k} parameters, N = {n}")
print(f"largest |ours - SALib|: S1 {worst['S1']:.2e}, ST {worst['ST']:.2e}")
print(f"half-width ratio ours / SALib: {min(ratios):.2f} to {max(ratios):.2f} (median {np.median(ratios):.2f})")
assert worst["S1"] < 1e-9 and worst["ST"] < 1e-9, worst
assert 0.5 < min(ratios) and max(ratios) < 2.0, (min(ratios), max(ratios))
print("ok")
