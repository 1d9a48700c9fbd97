#!/usr/bin/env python3
"""How far each eigensolver path's eigenvalues are from the truth, per
contact configuration: reads the JSON lines of
`cargo run --release --example eigen_accuracy -- SCENARIO.toml`, refines
every eigenvalue of the quadratic problem Q(λ) v = (λ² M + λ C + K) v = 0 by
Newton on the Rayleigh functional, with Q(λ) evaluated in long double
(x86-64: 64-bit mantissa, ε ≈ 1.1e-19), and prints, per path, the largest
|λ_path − λ_ref| / |λ_ref| and the largest |λ_path − λ_ref| / max|λ|.

    python3 scripts/eigen_accuracy.py eig.jsonl

The right vector of each eigenvalue comes from double precision (the
smallest singular vector of Q(λ)); the Newton step
δ = −vᵀQ(λ)v / vᵀQ'(λ)v (transposes: M, C, K are symmetric) is then accurate
to second order in that vector's error, so the refined value is good to far
better than double's 1e-16 for any eigenvalue that is not ill-conditioned.
Zero eigenvalues of rigid-body modes are skipped. Needs numpy.
"""
import json, sys
import numpy as np

LD = np.clongdouble


def refine(lam, M, C, K, ml, Cl, Kl):
    lam = complex(lam)
    for _ in range(3):
        Q = lam * lam * M + lam * C + K
        _, _, vh = np.linalg.svd(Q)
        v = vh[-1].conj()  # Q v ≈ 0
        vl = v.astype(LD)
        ll = LD(lam)
        # vᵀMv, vᵀCv, vᵀKv in long double (M is diagonal).
        vmv = np.sum(ml * vl * vl)
        vcv = vl @ (Cl @ vl)
        vkv = vl @ (Kl @ vl)
        q = ll * ll * vmv + ll * vcv + vkv
        dq = 2 * ll * vmv + vcv
        step = -q / dq
        lam_ld = ll + step
        lam = complex(lam_ld)
        if abs(step) <= 1e-18 * abs(lam_ld):
            break
    return lam_ld


def main():
    worst = {}
    for line in open(sys.argv[1]):
        d = json.loads(line)
        n = d["n"]
        M = np.diag(np.array(d["mass"], dtype=float))
        K = np.array(d["k"], dtype=float).reshape(n, n)
        C = np.array(d["c"], dtype=float).reshape(n, n)
        ml, Kl, Cl = np.array(d["mass"], dtype=np.longdouble), K.astype(np.longdouble), C.astype(np.longdouble)
        paths = {"full": d["full"], "default": d["default"][1]}
        if d["derived"] is not None:
            paths["derived " + d["derived"][0]] = d["derived"][1]
        top = max(abs(complex(*l)) for l in d["full"])
        out = []
        for name, lams in paths.items():
            rel, sc = 0.0, 0.0
            at = None
            for re, im in lams:
                lam = complex(re, im)
                if abs(lam) <= 1e-9 * top:
                    continue
                ref = refine(lam, M, C, K, ml, Cl, Kl)
                e = abs(LD(lam) - ref)
                r = float(e / abs(ref))
                if r > rel:
                    rel, at = r, lam
                sc = max(sc, float(e / top))
            out.append(f"{name}: {rel:.1e} of its value (at |λ| = {abs(at) if at else 0:.3g}), {sc:.1e} of max|λ|")
            w = worst.setdefault(name, [0.0, 0.0])
            w[0], w[1] = max(w[0], rel), max(w[1], sc)
        print(f"mask {d['mask']:#b} (rigid {d['rigid']}): " + "; ".join(out))
    for name, (r, s) in worst.items():
        print(f"worst {name}: {r:.1e} of its value, {s:.1e} of max|λ|")


main()
