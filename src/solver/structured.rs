//! The eigenpairs of a contact configuration without rigid-body modes from
//! the model's structure, instead of a dense eigensolve.
//!
//! The bridge is modal (`M_b = diag m_j`, `K_b = diag m_j ω_j²`,
//! `C_b = diag 2 ξ_j ω_j m_j`), the vehicle has a handful of unknowns, and
//! each tire in contact joins them by a rank-one term `(k_t + μ c_t) b bᵀ`
//! with `b = [−φ_t; c_t]`. In the bridge's mass-normalised coordinates the
//! dynamic stiffness `D(μ) = μ² M + μ C + K` is
//!
//! ```text
//! D(μ) = [ Δ + Φ G Φᵀ   −Φ G Cᵀ ]      Δ = diag(μ² + 2 ξ_j ω_j μ + ω_j²)
//!        [ −C G Φᵀ       D_v(μ) ]      G = diag(k_t + μ c_t)
//! ```
//!
//! with `D_v` the vehicle standing on its tires on rigid ground (n_v × n_v),
//! `Φ` the tires' mode shapes (n_b × T), `C` their couplings to the
//! vehicle (n_v × T). Eliminating the vehicle and then the bridge
//! (Schur complement and the push-through identity):
//!
//! ```text
//! det D = det D_v · Π_j Δ_j · det(I_T + H W),
//! H = G − G Cᵀ D_v⁻¹ C G,   W = Φᵀ Δ⁻¹ Φ = Σ_j φ_j φ_jᵀ / Δ_j,
//! ```
//!
//! a T × T determinant (T = 2 for the half-car, 4 for the 3-D truck). Its
//! logarithmic derivative — `Σ Δ_j'/Δ_j + tr(D_v⁻¹ D_v') + tr(P⁻¹ P')` with
//! `P = I + H W` — costs O(n_b T²) per point, so the 2n eigenvalues come
//! from the Aberth–Ehrlich iteration on `det D` (Bini, *Numer. Algorithms*
//! 13, 1996), started next to the uncoupled bridge's poles (first-order
//! shifts) and the grounded vehicle's eigenvalues. Each eigenvector is in
//! closed form from the null vector `s` of `P` (`P s = 0`: `x_b = −Δ⁻¹ Φ s`,
//! `x_v = D_v⁻¹ C G Φᵀ x_b`), refined by one step of inverse iteration with
//! the same structured solve of `D(μ) x = r`, O(n_b T + n_v³). The pairs then pass the checks of the
//! quadratic path (`lti::assemble`: residual against the configuration's
//! own `K_F`, `C_F`, the left-vector normalisation, the expansion of a
//! state); any failure and the caller diagonalises densely.
//!
//! Why written here: no crate solves a structured polynomial eigenproblem,
//! and the dense alternatives are the cost of a fresh model (the Stage III
//! system of the 20 m T-beam deck: faer's 174 × 174 eigendecomposition,
//! ~170 M instructions; of the single girder: a 28 × 28 Francis QR and 14
//! complex LUs, ~0.86 M). Measured in docs/dev/perf-log.md ("Structured
//! Stage III").
//!
//! A bridge mode no tire in contact moves (`φ_tj` below rounding, e.g. an
//! even mode with every wheel at mid-span) is an eigenpair of its own,
//! `(p_j, e_j)`, and is divided out of the iteration.

use crate::linalg::modulus;
use crate::model::{ContactSet, Model};
use faer::c64;

const ZERO: c64 = c64 { re: 0.0, im: 0.0 };

/// Most tires in contact the structured solve takes (its per-tire sums
/// live on the stack); a truck with more is diagonalised densely.
const MAX_TIRES: usize = 16;
const ONE: c64 = c64 { re: 1.0, im: 0.0 };

/// The structure of one contact configuration (see the module doc).
pub(crate) struct Structure {
    nb: usize,
    nv: usize,
    t: usize,
    /// ω_j² and 2 ξ_j ω_j of every bridge mode.
    om2: Vec<f64>,
    c2: Vec<f64>,
    /// Indices of the bridge modes some tire moves, and of those none does.
    modes: Vec<usize>,
    uncoupled: Vec<usize>,
    /// φ̂_t(j) = φ_t(j)/√m_j over `modes`, row t (T × modes.len()), and
    /// mode by mode (`phit[c T + t]`).
    phi: Vec<f64>,
    phit: Vec<f64>,
    /// Per coupled mode the products φ̂_a φ̂_b over the pairs a ≤ b.
    pp: Vec<f64>,
    /// The vehicle on its tires on rigid ground: mass diagonal, stiffness
    /// and damping (n_v × n_v, row-major).
    mv: Vec<f64>,
    kv: Vec<f64>,
    cv: Vec<f64>,
    /// Couplings c_t (T × n_v, row t), tire stiffness (N/m) and damping (N·s/m).
    cpl: Vec<f64>,
    kt: Vec<f64>,
    ct: Vec<f64>,
    /// √ of the vehicle's mass diagonal (its flexible coordinates are `M_v^½ u_v`).
    sv: Vec<f64>,
    /// The grounded vehicle's eigenvalues ν_k and its resolvent's residues
    /// on the tires, `Cᵀ v_k v_kᵀ C / v_kᵀ(2 ν_k M_v + C_v) v_k` (packed
    /// a ≤ b per pole): `Cᵀ D_v(μ)⁻¹ C = Σ_k R_k / (μ − ν_k)` (Lancaster,
    /// *Lambda-matrices and vibrating systems*, 1966, for a symmetric
    /// pencil with distinct eigenvalues).
    nu: Vec<c64>,
    rv: Vec<c64>,
}

/// Scratch for one evaluation at μ.
struct Work {
    dv: Vec<c64>,
    piv: Vec<usize>,
    /// `D_v⁻¹ C`, column t at `t n_v`.
    y: Vec<c64>,
    h: Vec<c64>,
    hd: Vec<c64>,
    w: Vec<c64>,
    p: Vec<c64>,
    pd: Vec<c64>,
    pv: Vec<usize>,
    col: Vec<c64>,
    /// `1/Δ_j(μ)` of the coupled modes at the last [`Structure::bridge`].
    inv: Vec<c64>,
    /// [`Structure::solve`]'s: the vehicle part, per tire sums, per coupled mode.
    yv: Vec<c64>,
    cy: Vec<c64>,
    pu: Vec<c64>,
    u: Vec<c64>,
    /// Packed T × T: X, X', W, W'.
    xs: Vec<c64>,
    xd: Vec<c64>,
    ws: Vec<c64>,
    wd: Vec<c64>,
}

impl Structure {
    /// The structure of configuration `mask`, whose mass-normalised
    /// stiffness and damping have Frobenius norms `knorm`, `cnorm` (the
    /// scale of the test for modes no tire moves); None when it has
    /// rigid-body modes or the bridge is not modal with underdamped modes.
    pub(crate) fn of(model: &Model, mask: ContactSet, (knorm, cnorm): (f64, f64)) -> Option<Self> {
        let (n, nb) = (model.ndof, model.n_modes);
        let nv = n - nb;
        if model.rigid_modes(mask) != 0 || nv == 0 {
            return None;
        }
        let tires: Vec<usize> = (0..model.n_tires).filter(|&k| mask & (1 << k) != 0).collect();
        let t = tires.len();
        let kmat = model.stiffness(mask);
        let cmat = model.damping(mask);
        let sq: Vec<f64> = model.mass.iter().map(|m| m.sqrt()).collect();
        let mut phi_all = vec![0.0; t * nb];
        let mut cpl = vec![0.0; t * nv];
        for (r, &k) in tires.iter().enumerate() {
            let b = model.tire_vector(k);
            for j in 0..nb {
                phi_all[r * nb + j] = -b[j] / sq[j];
            }
            cpl[r * nv..(r + 1) * nv].copy_from_slice(&b[nb..]);
        }
        let kt: Vec<f64> = tires.iter().map(|&k| model.tires[k].stiffness).collect();
        let ct: Vec<f64> = tires.iter().map(|&k| model.tires[k].damping).collect();
        let (mut om2, mut c2) = (Vec::with_capacity(nb), Vec::with_capacity(nb));
        for j in 0..nb {
            let (om, xi) = (model.omega[j], model.xi[j]);
            if !(om > 0.0 && (0.0..1.0).contains(&xi)) {
                return None;
            }
            om2.push(om * om);
            c2.push(2.0 * xi * om);
        }
        // A mode no tire moves: the residual of (p_j, e_j) in D(p_j), the
        // tire column Σ_t g_t φ̂_t(j) [φ̂_t; c_t/√m_v], below rounding of the
        // configuration's scale (as `derived_eigen` keeps a base mode).
        let fro = |a: &[f64]| a.iter().map(|x| x * x).sum::<f64>().sqrt();
        let tnorm: Vec<f64> = (0..t)
            .map(|r| {
                let v: f64 = (0..nv).map(|i| (cpl[r * nv + i] / sq[nb + i]).powi(2)).sum();
                (fro(&phi_all[r * nb..(r + 1) * nb]).powi(2) + v).sqrt()
            })
            .collect();
        let (mut modes, mut uncoupled) = (Vec::new(), Vec::new());
        for j in 0..nb {
            let lam = model.omega[j]; // |p_j|
            let resid: f64 =
                (0..t).map(|r| modulus(c64::new(kt[r], ct[r] * lam)) * phi_all[r * nb + j].abs() * tnorm[r]).sum();
            if resid <= 1e-16 * (lam * lam + lam * cnorm + knorm) {
                uncoupled.push(j);
            } else {
                modes.push(j);
            }
        }
        let nc = modes.len();
        let phi: Vec<f64> =
            (0..t).flat_map(|r| modes.iter().map(move |&j| (r, j))).map(|(r, j)| phi_all[r * nb + j]).collect();
        if t > MAX_TIRES {
            return None;
        }
        let phit: Vec<f64> = (0..nc * t).map(|x| phi[(x % t) * nc + x / t]).collect();
        let npairs = t * (t + 1) / 2;
        let mut pp = vec![0.0; nc * npairs];
        for c in 0..nc {
            let mut q = 0;
            for a in 0..t {
                for b in a..t {
                    pp[c * npairs + q] = phi[a * nc + c] * phi[b * nc + c];
                    q += 1;
                }
            }
        }
        let sub = |a: &[f64]| -> Vec<f64> { (0..nv * nv).map(|x| a[(nb + x / nv) * n + nb + x % nv]).collect() };
        Some(Structure {
            nb,
            nv,
            t,
            om2,
            c2,
            modes,
            uncoupled,
            phi,
            phit,
            pp,
            mv: model.mass[nb..].to_vec(),
            kv: sub(&kmat),
            cv: sub(&cmat),
            cpl,
            kt,
            ct,
            sv: sq[nb..].to_vec(),
            nu: Vec::new(),
            rv: Vec::new(),
        })
    }

    fn work(&self) -> Work {
        let (nv, t) = (self.nv, self.t);
        Work {
            dv: vec![ZERO; nv * nv],
            piv: vec![0; nv],
            y: vec![ZERO; nv * t],
            h: vec![ZERO; t * t],
            hd: vec![ZERO; t * t],
            w: vec![ZERO; t * t],
            p: vec![ZERO; t * t],
            pd: vec![ZERO; t * t],
            pv: vec![0; t],
            col: vec![ZERO; nv.max(t)],
            inv: vec![ZERO; self.modes.len()],
            yv: vec![ZERO; nv],
            cy: vec![ZERO; t],
            pu: vec![ZERO; t],
            u: vec![ZERO; self.modes.len()],
            xs: vec![ZERO; t * (t + 1) / 2],
            xd: vec![ZERO; t * (t + 1) / 2],
            ws: vec![ZERO; t * (t + 1) / 2],
            wd: vec![ZERO; t * (t + 1) / 2],
        }
    }

    /// `Δ_j(μ) = μ² + 2 ξ_j ω_j μ + ω_j²` of bridge mode j.
    #[inline(always)]
    fn delta(&self, j: usize, mu: c64) -> c64 {
        mu * (mu + self.c2[j]) + self.om2[j]
    }

    #[inline(always)]
    fn g(&self, a: usize, mu: c64) -> c64 {
        c64::new(self.kt[a], 0.0) + mu * self.ct[a]
    }

    /// Factors `D_v(μ)` into `wk.dv`, forms `Y = D_v⁻¹ C` and
    /// `H = G − G Cᵀ Y G`; false when `D_v(μ)` is singular.
    #[inline(always)]
    fn vehicle(&self, mu: c64, wk: &mut Work) -> bool {
        let (nv, t) = (self.nv, self.t);
        for r in 0..nv {
            for c in 0..nv {
                let mut x = c64::new(self.kv[r * nv + c], 0.0) + mu * self.cv[r * nv + c];
                if r == c {
                    x += mu * mu * self.mv[r];
                }
                wk.dv[r * nv + c] = x;
            }
        }
        if !lu(&mut wk.dv, nv, &mut wk.piv) {
            return false;
        }
        for a in 0..t {
            let col = &mut wk.y[a * nv..(a + 1) * nv];
            for (x, c) in col.iter_mut().zip(&self.cpl[a * nv..(a + 1) * nv]) {
                *x = c64::new(*c, 0.0);
            }
            lu_solve(&wk.dv, nv, &wk.piv, col);
        }
        for a in 0..t {
            let ga = self.g(a, mu);
            for b in 0..t {
                let x: c64 = (0..nv).map(|i| wk.y[b * nv + i] * self.cpl[a * nv + i]).sum();
                wk.h[a * t + b] = if a == b { ga } else { ZERO } - ga * x * self.g(b, mu);
            }
        }
        true
    }

    /// `W = Σ_j φ̂_j φ̂_jᵀ / Δ_j` over the coupled modes into `wk.w`, and
    /// `P = I + H W` into `wk.p` (H from [`Self::vehicle`]); with
    /// `deriv`, also `W'` (`wk.wd`, packed a ≤ b) and `Σ Δ_j'/Δ_j` (returned).
    #[inline(always)]
    fn bridge(&self, mu: c64, wk: &mut Work, deriv: bool) -> c64 {
        let t = self.t;
        // The sums in registers for the half-car's and the 3-D truck's T
        // (their lengths known where `mode_sums` is inlined).
        let lb = match t {
            1 => self.sums_in::<1>(mu, wk, deriv),
            2 => self.sums_in::<3>(mu, wk, deriv),
            4 => self.sums_in::<10>(mu, wk, deriv),
            _ => self.mode_sums(mu, &mut wk.ws, &mut wk.wd, &mut wk.inv, deriv),
        };
        for a in 0..t {
            for b in 0..t {
                wk.w[a * t + b] = wk.ws[packed(t, a, b)];
            }
        }
        for a in 0..t {
            for b in 0..t {
                let mut pv = if a == b { ONE } else { ZERO };
                for k in 0..t {
                    pv += wk.h[a * t + k] * wk.w[k * t + b];
                }
                wk.p[a * t + b] = pv;
            }
        }
        lb
    }

    /// [`Self::mode_sums`] into `wk.ws`, `wk.wd` through stack arrays of
    /// the `NP = T (T + 1)/2` pairs.
    #[inline(always)]
    fn sums_in<const NP: usize>(&self, mu: c64, wk: &mut Work, deriv: bool) -> c64 {
        let (mut ws, mut wd) = ([ZERO; NP], [ZERO; NP]);
        let lb = self.mode_sums(mu, &mut ws, &mut wd, &mut wk.inv, deriv);
        wk.ws.copy_from_slice(&ws);
        wk.wd.copy_from_slice(&wd);
        lb
    }

    /// `W = Σ_j φ̂_j φ̂_jᵀ / Δ_j` (packed pairs) into `ws`, `1/Δ_j` into
    /// `inv`, and with `deriv` `W'` into `wd` and `Σ Δ_j'/Δ_j` (returned).
    #[inline(always)]
    fn mode_sums(&self, mu: c64, ws: &mut [c64], wd: &mut [c64], inv_out: &mut [c64], deriv: bool) -> c64 {
        let np = ws.len();
        ws.fill(ZERO);
        wd.fill(ZERO);
        let mut lb = ZERO;
        for (c, (&j, pp)) in self.modes.iter().zip(self.pp.chunks_exact(np.max(1))).enumerate() {
            let inv = recip(self.delta(j, mu));
            inv_out[c] = inv;
            for (w, &a) in ws.iter_mut().zip(pp) {
                *w += inv * a;
            }
            if deriv {
                let dd = (mu * 2.0 + self.c2[j]) * inv;
                lb += dd;
                let di = dd * inv;
                for (w, &a) in wd.iter_mut().zip(pp) {
                    *w -= di * a;
                }
            }
        }
        lb
    }

    /// The vehicle's side at μ through its resolvent's poles: fills `X`,
    /// `X'` (`wk.xs`, `wk.xd`), `H = G − G X G` and
    /// `H' = G' − G' X G − G X G' − G X' G` (`wk.h`, `wk.hd`), and returns
    /// `tr(D_v⁻¹ D_v') = Σ 1/(μ − ν_k)`.
    #[inline(always)]
    fn resolvent(&self, mu: c64, wk: &mut Work) -> c64 {
        let t = self.t;
        // As in `bridge`: the sums in registers for T = 1, 2, 4.
        let tr = match t {
            1 => self.poles_in::<1>(mu, wk),
            2 => self.poles_in::<3>(mu, wk),
            4 => self.poles_in::<10>(mu, wk),
            _ => self.pole_sums(mu, &mut wk.xs, &mut wk.xd),
        };
        for a in 0..t {
            let ga = self.g(a, mu);
            for b in 0..t {
                let gb = self.g(b, mu);
                let (x, xd) = (wk.xs[packed(t, a, b)], wk.xd[packed(t, a, b)]);
                let mut h = -(ga * x * gb);
                let mut hd = -(ga * xd * gb) - x * gb * self.ct[a] - ga * x * self.ct[b];
                if a == b {
                    h += ga;
                    hd += self.ct[a];
                }
                wk.h[a * t + b] = h;
                wk.hd[a * t + b] = hd;
            }
        }
        tr
    }

    /// [`Self::pole_sums`] into `wk.xs`, `wk.xd` through stack arrays of
    /// the `NP` pairs.
    #[inline(always)]
    fn poles_in<const NP: usize>(&self, mu: c64, wk: &mut Work) -> c64 {
        let (mut xs, mut xd) = ([ZERO; NP], [ZERO; NP]);
        let tr = self.pole_sums(mu, &mut xs, &mut xd);
        wk.xs.copy_from_slice(&xs);
        wk.xd.copy_from_slice(&xd);
        tr
    }

    /// `X = Σ R_k/(μ − ν_k)` into `xs` and `X' = −Σ R_k/(μ − ν_k)²` into
    /// `xd` (packed pairs); returns `Σ 1/(μ − ν_k)`.
    #[inline(always)]
    fn pole_sums(&self, mu: c64, xs: &mut [c64], xd: &mut [c64]) -> c64 {
        let np = xs.len();
        let mut tr = ZERO;
        xs.fill(ZERO);
        xd.fill(ZERO);
        for (k, &nu) in self.nu.iter().enumerate() {
            let rv = &self.rv[k * np..(k + 1) * np];
            let inv = recip(mu - nu);
            tr += inv;
            let inv2 = inv * inv;
            for ((x, d), r) in xs.iter_mut().zip(xd.iter_mut()).zip(rv) {
                *x += r * inv;
                *d -= r * inv2;
            }
        }
        tr
    }

    /// `f'/f` of `f(μ) = det D(μ) / Π_{j uncoupled} Δ_j(μ)` (module doc),
    /// the vehicle through its resolvent's poles (no factorisation); None
    /// where a factor is singular.
    #[inline(always)]
    fn log_derivative(&self, mu: c64, wk: &mut Work) -> Option<c64> {
        let t = self.t;
        let mut tr = self.resolvent(mu, wk);
        let lb = self.bridge(mu, wk, true);
        if t == 0 {
            return Some(tr + lb);
        }
        if t == 2 {
            // tr(P⁻¹ P') by the adjugate: the half-car's case, without
            // the general elimination below.
            let (h, hd, w, wd, p) = (&wk.h, &wk.hd, &wk.w, &wk.wd, &wk.p);
            let wdm = [wd[0], wd[1], wd[1], wd[2]];
            let mut pd = [ZERO; 4];
            for a in 0..2 {
                for b in 0..2 {
                    pd[a * 2 + b] =
                        hd[a * 2] * w[b] + hd[a * 2 + 1] * w[2 + b] + h[a * 2] * wdm[b] + h[a * 2 + 1] * wdm[2 + b];
                }
            }
            let det = p[0] * p[3] - p[1] * p[2];
            let num = p[3] * pd[0] - p[1] * pd[2] - p[2] * pd[1] + p[0] * pd[3];
            let l = tr + lb + num * recip(det);
            return (l.re.is_finite() && l.im.is_finite()).then_some(l);
        }
        // P' = H' W + H W'.
        for a in 0..t {
            for b in 0..t {
                let mut v = ZERO;
                for k in 0..t {
                    v += wk.hd[a * t + k] * wk.w[k * t + b] + wk.h[a * t + k] * wk.wd[packed(t, k, b)];
                }
                wk.pd[a * t + b] = v;
            }
        }
        if !lu(&mut wk.p, t, &mut wk.pv) {
            return None;
        }
        for c in 0..t {
            let col = &mut wk.col[..t];
            for (a, x) in col.iter_mut().enumerate() {
                *x = wk.pd[a * t + c];
            }
            lu_solve(&wk.p, t, &wk.pv, col);
            tr += col[c];
        }
        let l = tr + lb;
        (l.re.is_finite() && l.im.is_finite()).then_some(l)
    }

    /// The grounded vehicle's eigenvalues `nu` (all 2 n_v) into
    /// [`Self::nu`] with their residues [`Self::rv`]: each eigenvector by
    /// inverse iteration on `D_v(ν)`. False when two coincide or a vector fails.
    fn vehicle_poles(&mut self, nu: &[c64], wk: &mut Work) -> bool {
        let (nv, t) = (self.nv, self.t);
        let npairs = t * (t + 1) / 2;
        let mut rv = Vec::with_capacity(nu.len() * npairs);
        let mut polished: Vec<c64> = Vec::with_capacity(nu.len());
        for (k, &l0) in nu.iter().enumerate() {
            if nu[..k].iter().any(|&o| modulus(o - l0) <= 1e-8 * modulus(l0)) {
                return false;
            }
            // The QR eigenvalue is accurate to rounding of the matrix's
            // norm, not of ν; each is polished by the Newton step of the
            // symmetric pencil's Rayleigh functional,
            // ν ← ν − vᵀQ(ν)v / vᵀQ'(ν)v, with v by inverse iteration at ν.
            if k > 0 && l0.im != 0.0 && l0 == nu[k - 1].conj() {
                // The mirror of the pole before: conjugate ν and residues.
                polished.push(polished[k - 1].conj());
                let prev: Vec<c64> = rv[(k - 1) * npairs..k * npairs].iter().map(|r: &c64| r.conj()).collect();
                rv.extend(prev);
                continue;
            }
            let mut l = l0;
            let mut v: Vec<c64> = vec![ZERO; nv];
            let mut den = ZERO;
            for _ in 0..2 {
                if !self.vehicle(l, wk) {
                    return false;
                }
                for (i, x) in v.iter_mut().enumerate() {
                    *x = c64::new(1.0 + 0.37 * i as f64, 0.1 * (i % 3) as f64);
                }
                for _ in 0..2 {
                    lu_solve(&wk.dv, nv, &wk.piv, &mut v);
                    let n = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
                    if !(n.is_finite() && n > 0.0) {
                        return false;
                    }
                    v.iter_mut().for_each(|x| *x /= n);
                }
                // vᵀ Q(ν) v and vᵀ (2 ν M + C) v, transposes (not conjugates).
                let (mut q, mut d) = (ZERO, ZERO);
                for i in 0..nv {
                    let (mut qr, mut dr) = (v[i] * (l * l * self.mv[i]), v[i] * (l * (2.0 * self.mv[i])));
                    for j in 0..nv {
                        qr += v[j] * (c64::new(self.kv[i * nv + j], 0.0) + l * self.cv[i * nv + j]);
                        dr += v[j] * self.cv[i * nv + j];
                    }
                    q += v[i] * qr;
                    d += v[i] * dr;
                }
                den = d;
                let step = q / d;
                if !(step.re.is_finite() && step.im.is_finite()) {
                    return false;
                }
                if l.im == 0.0 {
                    l.re -= step.re;
                } else {
                    l -= step;
                }
            }
            polished.push(l);
            let floor = 1e-8 * (2.0 * modulus(l) * self.mv.iter().fold(0.0f64, |a, m| a.max(*m)));
            if modulus(den).is_nan() || modulus(den) <= floor {
                return false;
            }
            let cv: Vec<c64> = (0..t).map(|a| (0..nv).map(|i| v[i] * self.cpl[a * nv + i]).sum()).collect();
            let inv = recip(den);
            for a in 0..t {
                for b in a..t {
                    rv.push(cv[a] * cv[b] * inv);
                }
            }
        }
        self.nu = polished;
        self.rv = rv;
        true
    }

    /// Solves `D̂(μ) x = r` in place after [`Self::vehicle`] and
    /// [`Self::bridge`] at μ, with `P = I + H W` factored by [`lu`]:
    /// the bridge part in mass-normalised modal coordinates (all n_b
    /// modes), the vehicle part physical, by the elimination of the module
    /// doc. False on a non-finite result.
    #[inline(always)]
    fn solve(&self, mu: c64, x: &mut [c64], wk: &mut Work) -> bool {
        let (nb, nv, t) = (self.nb, self.nv, self.t);
        // y = D_v⁻¹ r_v; r̃ = r_b + Φ̂ G Cᵀ y.
        let Work { yv, cy, pu, u, .. } = wk;
        yv.copy_from_slice(&x[nb..]);
        lu_solve(&wk.dv, nv, &wk.piv, yv);
        for a in 0..t {
            cy[a] = (0..nv).map(|i| yv[i] * self.cpl[a * nv + i]).sum::<c64>() * self.g(a, mu);
        }
        // u = Δ⁻¹ r̃ on the coupled modes (an uncoupled one is x_j / Δ_j),
        // and Φ̂ᵀ u in the same pass: T independent sums.
        pu.fill(ZERO);
        for (c, (&j, ph)) in self.modes.iter().zip(self.phit.chunks_exact(t.max(1))).enumerate() {
            let mut r = x[j];
            for a in 0..t {
                r += cy[a] * ph[a];
            }
            let uc = r * wk.inv[c];
            u[c] = uc;
            for a in 0..t {
                pu[a] += uc * ph[a];
            }
        }
        for &j in &self.uncoupled {
            x[j] *= recip(self.delta(j, mu));
        }
        // x_b = u − Δ⁻¹ Φ̂ P⁻¹ H Φ̂ᵀ u, and G Φ̂ᵀ x_b in the same pass.
        let mut hpu = [ZERO; MAX_TIRES];
        for a in 0..t {
            hpu[a] = (0..t).map(|b| wk.h[a * t + b] * pu[b]).sum();
        }
        if t > 0 {
            lu_solve(&wk.p, t, &wk.pv, &mut hpu[..t]);
        }
        self.back_out(mu, &hpu[..t], Some((u, yv)), x, (&wk.inv, &wk.y));
        x.iter().all(|v| v.re.is_finite() && v.im.is_finite())
    }

    /// The last steps of [`Self::solve`] and of [`Self::closed_form`]: on
    /// the coupled modes `x_j = u_c − (Σ_a q_a φ̂_a(c)) / Δ_j`, then
    /// `x_v = y + Y G Φ̂ᵀ x_b`, with `(u, y)` zero when `uy` is None (the
    /// null vector: `q = s`); `inv` and `y` are `1/Δ_j` and `Y = D_v⁻¹ C`
    /// of [`Self::bridge`] and [`Self::vehicle`] at μ.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn back_out(&self, mu: c64, q: &[c64], uy: Option<(&[c64], &[c64])>, x: &mut [c64], (inv, y): (&[c64], &[c64])) {
        let (nb, nv, t) = (self.nb, self.nv, self.t);
        let mut px = [ZERO; MAX_TIRES];
        for (c, (&j, ph)) in self.modes.iter().zip(self.phit.chunks_exact(t.max(1))).enumerate() {
            let mut corr = ZERO;
            for a in 0..t {
                corr += q[a] * ph[a];
            }
            let xj = match uy {
                Some((u, _)) => u[c] - corr * inv[c],
                None => -(corr * inv[c]),
            };
            x[j] = xj;
            for a in 0..t {
                px[a] += xj * ph[a];
            }
        }
        // x_v = y + Y G Φ̂ᵀ x_b.
        for a in 0..t {
            px[a] *= self.g(a, mu);
        }
        for i in 0..nv {
            let mut v = uy.map_or(ZERO, |(_, yv)| yv[i]);
            for a in 0..t {
                v += y[a * nv + i] * px[a];
            }
            x[nb + i] = v;
        }
    }

    /// The starts of the iteration, one per root: every coupled bridge
    /// pole moved by its first-order shift `−φ̂ᵀ H(p) φ̂ / Δ'(p)`, and the
    /// grounded vehicle's eigenvalues; each within 0.3 of its distance to
    /// the nearest other pole. None when the vehicle's eigenvalues fail.
    fn starts(&mut self, wk: &mut Work) -> Option<Vec<c64>> {
        let (nv, t) = (self.nv, self.t);
        let nc = self.modes.len();
        let mut poles = Vec::with_capacity(2 * (nc + nv));
        for &j in &self.modes {
            let (om, c2) = (self.om2[j].sqrt(), self.c2[j]);
            let p = c64::new(-0.5 * c2, (om * om - 0.25 * c2 * c2).max(0.0).sqrt());
            poles.push(p);
            poles.push(p.conj());
        }
        // The grounded vehicle: [0 I; −M⁻¹K −M⁻¹C].
        let mut a = vec![0.0; 4 * nv * nv];
        for i in 0..nv {
            a[i * 2 * nv + nv + i] = 1.0;
            for k in 0..nv {
                a[(nv + i) * 2 * nv + k] = -self.kv[i * nv + k] / self.mv[i];
                a[(nv + i) * 2 * nv + nv + k] = -self.cv[i * nv + k] / self.mv[i];
            }
        }
        let nbp = poles.len();
        poles.extend(crate::linalg::real_eigenvalues(&mut a, 2 * nv)?);
        let nu = poles[nbp..].to_vec();
        if !self.vehicle_poles(&nu, wk) {
            return None;
        }
        let mut start = poles.clone();
        for (i, p) in poles.iter().enumerate() {
            let gap = poles
                .iter()
                .enumerate()
                .filter(|&(k, _)| k != i)
                .map(|(_, q)| (q - p).norm_sqr())
                .fold(p.norm_sqr(), f64::min)
                .sqrt();
            let cap = 0.3 * gap;
            let mut d = c64::new(0.0, 0.0);
            if i < nbp && p.im > 0.0 {
                // H(p) from the grounded vehicle's poles.
                let c = i / 2;
                self.resolvent(*p, wk);
                let mut q = ZERO;
                for a in 0..t {
                    for b in 0..t {
                        q += wk.h[a * t + b] * (self.phi[a * nc + c] * self.phi[b * nc + c]);
                    }
                }
                d = -q * recip(*p * 2.0 + self.c2[self.modes[c]]);
            }
            let dn = d.norm_sqr().sqrt();
            if dn.is_nan() || dn > cap || dn < 1e-6 * cap {
                // No usable estimate (or a vanishing one): a step off the pole.
                d = c64::new(0.0, 1e-3 * cap) + c64::new(1e-3 * cap, 0.0);
            }
            // The lower member of a conjugate pair mirrors the upper one's start.
            if p.im < 0.0 && i > 0 && poles[i - 1] == p.conj() {
                d = (start[i - 1] - poles[i - 1]).conj();
            }
            start[i] = p + d;
        }
        Some(start)
    }

    /// The eigenvalues of the configuration (all 2n, conjugates included),
    /// by the Aberth–Ehrlich iteration on `det D(μ)`; None if it does not
    /// converge.
    fn eigenvalues(&mut self) -> Option<Vec<c64>> {
        let mut wk = self.work();
        let start = self.starts(&mut wk)?;
        let paired = start.len() % 2 == 0 && pairs_up(&start);
        let mut roots = if paired { aberth(self, &start, true, &mut wk) } else { None };
        if roots.is_none() {
            roots = aberth(self, &start, false, &mut wk);
        }
        let mut all = roots?;
        for &j in &self.uncoupled {
            let (om, c2) = (self.om2[j].sqrt(), self.c2[j]);
            let p = c64::new(-0.5 * c2, (om * om - 0.25 * c2 * c2).max(0.0).sqrt());
            all.push(p);
            all.push(p.conj());
        }
        Some(all)
    }

    /// The null vector of `D(μ)` in closed form (module doc), after
    /// [`Self::vehicle`] and [`Self::bridge`] at μ: `s` with `P s = 0` by
    /// elimination with complete pivoting on a copy of `P`, then
    /// `x_b = −Δ⁻¹ Φ̂ s` on the coupled modes (zero on the others) and
    /// `x_v = Y G Φ̂ᵀ x_b`, normalised. False on a non-finite vector.
    #[inline(always)]
    fn closed_form(&self, mu: c64, v: &mut [c64], wk: &mut Work) -> bool {
        let (nb, t) = (self.nb, self.t);
        let mut s = [ZERO; MAX_TIRES];
        if t > 0 {
            let a = &mut wk.pd[..t * t];
            a.copy_from_slice(&wk.p[..t * t]);
            let mut cols = [0usize; MAX_TIRES];
            for (c, x) in cols[..t].iter_mut().enumerate() {
                *x = c;
            }
            // Gaussian elimination with complete pivoting: the last pivot
            // is the one that vanishes at an eigenvalue.
            for k in 0..t {
                let (mut pr, mut pc, mut best) = (k, k, -1.0);
                for i in k..t {
                    for j in k..t {
                        let m = a[i * t + j].norm_sqr();
                        if m > best {
                            (pr, pc, best) = (i, j, m);
                        }
                    }
                }
                if k + 1 == t {
                    break;
                }
                if !(best > 0.0 && best.is_finite()) {
                    return false;
                }
                if pr != k {
                    for j in 0..t {
                        a.swap(k * t + j, pr * t + j);
                    }
                }
                if pc != k {
                    for i in 0..t {
                        a.swap(i * t + k, i * t + pc);
                    }
                    cols.swap(k, pc);
                }
                let inv = recip(a[k * t + k]);
                for i in k + 1..t {
                    let l = a[i * t + k] * inv;
                    for j in k + 1..t {
                        let u = a[k * t + j];
                        a[i * t + j] -= l * u;
                    }
                }
            }
            // U z = 0 with z_last = 1, back-substituted; s = z unpermuted.
            let mut z = [ZERO; MAX_TIRES];
            z[t - 1] = ONE;
            for i in (0..t - 1).rev() {
                let mut r = ZERO;
                for j in i + 1..t {
                    r -= a[i * t + j] * z[j];
                }
                z[i] = r * recip(a[i * t + i]);
            }
            for k in 0..t {
                s[cols[k]] = z[k];
            }
        }
        v[..nb].fill(ZERO);
        self.back_out(mu, &s[..t], None, v, (&wk.inv, &wk.y));
        let n = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 0.0) {
            return false;
        }
        v.iter_mut().for_each(|x| *x /= n);
        true
    }

    /// Eigenvector of eigenvalue `mu` in the flexible coordinates `M^½ u`
    /// (length n): [`Self::closed_form`] and one step of inverse iteration
    /// with [`Self::solve`] (an uncoupled mode is its unit vector). False
    /// on a singular solve.
    #[inline(always)]
    fn vector(&self, mu: c64, v: &mut [c64], wk: &mut Work) -> bool {
        let nb = self.nb;
        if let Some(&j) = self.uncoupled.iter().find(|&&j| {
            let (om, c2) = (self.om2[j].sqrt(), self.c2[j]);
            let p = c64::new(-0.5 * c2, (om * om - 0.25 * c2 * c2).max(0.0).sqrt());
            mu == p || mu == p.conj()
        }) {
            v.fill(ZERO);
            v[j] = ONE;
            return true;
        }
        if !self.vehicle(mu, wk) {
            return false;
        }
        self.bridge(mu, wk, false);
        if !self.closed_form(mu, v, wk) {
            return false;
        }
        if self.t > 0 && !lu(&mut wk.p, self.t, &mut wk.pv) {
            return false;
        }
        // One step of inverse iteration from it: the closed form alone
        // left 1.4e-12 of scale in a three-axle configuration's response
        // (tests/structured.rs), one step 2.0e-13, as two from an arbitrary
        // vector did; a second changes nothing there.
        if !self.solve(mu, v, wk) {
            return false;
        }
        let n = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 0.0) {
            return false;
        }
        v.iter_mut().for_each(|x| *x /= n);
        // Physical vehicle coordinates to M_v^½ u_v.
        for (x, s) in v[nb..].iter_mut().zip(&self.sv) {
            *x *= *s;
        }
        true
    }

    /// The configuration's eigenpairs in the form of `lti::assemble` (its
    /// checks included), None when the iteration or a check fails.
    /// With the number of eigenvalues (conjugates counted) of modes no tire moves.
    pub(crate) fn spectrum(
        self,
        kf: &[f64],
        cf: &[f64],
        products: Option<&super::lti::Products>,
    ) -> Option<(super::lti::Spectral, usize)> {
        // Compiled with AVX2 where the CPU has it (as `linalg::real_eigenvalues`).
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = crate::simd::avx2() {
            return simd.vectorize(Spectrum { st: self, kf, cf, products });
        }
        self.spectrum_with(kf, cf, products)
    }

    #[inline(always)]
    fn spectrum_with(
        mut self,
        kf: &[f64],
        cf: &[f64],
        products: Option<&super::lti::Products>,
    ) -> Option<(super::lti::Spectral, usize)> {
        let all = self.eigenvalues()?;
        let mut wk = self.work();
        super::lti::assemble(&all, (kf, cf, products), self.nb + self.nv, |_, l, v| self.vector(l, v, &mut wk))
            .map(|sp| (sp, 2 * self.uncoupled.len()))
    }
}

/// [`Structure::spectrum`]'s call, run by `V3::vectorize`.
#[cfg(target_arch = "x86_64")]
struct Spectrum<'a> {
    st: Structure,
    kf: &'a [f64],
    cf: &'a [f64],
    products: Option<&'a super::lti::Products>,
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for Spectrum<'_> {
    type Output = Option<(super::lti::Spectral, usize)>;
    #[inline(always)]
    fn call(self) -> Self::Output {
        self.st.spectrum_with(self.kf, self.cf, self.products)
    }
}

/// LU factorisation with partial pivoting of a small complex matrix
/// (row-major n × n) in place; false on a zero or non-finite pivot. Inline,
/// without `linalg::clu_in_place`'s dispatch: these are 2 × 2 to 7 × 7,
/// factored some 40 times per configuration.
#[inline(always)]
fn lu(a: &mut [c64], n: usize, piv: &mut [usize]) -> bool {
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].norm_sqr();
        for i in k + 1..n {
            let v = a[i * n + k].norm_sqr();
            if v > best {
                (p, best) = (i, v);
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        piv[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let inv = recip(a[k * n + k]);
        for i in k + 1..n {
            let l = a[i * n + k] * inv;
            a[i * n + k] = l;
            for j in k + 1..n {
                let u = a[k * n + j];
                a[i * n + j] -= l * u;
            }
        }
    }
    true
}

/// Solves `A x = b` in place with the factor of [`lu`].
#[inline(always)]
fn lu_solve(a: &[c64], n: usize, piv: &[usize], b: &mut [c64]) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for i in 0..n {
        let mut s = b[i];
        for j in 0..i {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s * recip(a[i * n + i]);
    }
}

/// Index of the pair (a, b) in a packed upper triangle of order t.
#[inline]
fn packed(t: usize, a: usize, b: usize) -> usize {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    a * t - a * (a + 1) / 2 + b
}

/// Whether the starts come in conjugate pairs, upper one first, none real.
fn pairs_up(s: &[c64]) -> bool {
    (0..s.len()).step_by(2).all(|p| s[p].im > 0.0 && s[p + 1] == s[p].conj())
}

/// The Aberth–Ehrlich iteration (Gauss–Seidel order) for the roots of
/// `f = det D` from `start`, over conjugate pairs when `paired`: each root
/// steps by `N / (1 − N Σ_{k≠i} 1/(μ_i − μ_k))`, `N = f/f'`. A root whose
/// step fell below 1e-9 of its modulus takes one more step (the iteration
/// is cubic: that one is at rounding) and stays.
#[inline(always)]
fn aberth(st: &Structure, start: &[c64], paired: bool, wk: &mut Work) -> Option<Vec<c64>> {
    let mut roots: Vec<c64> = if paired { start.iter().step_by(2).copied().collect() } else { start.to_vec() };
    let nr = roots.len();
    let mut close = vec![false; nr];
    let mut done = vec![false; nr];
    for _ in 0..100 {
        for i in 0..nr {
            if done[i] {
                continue;
            }
            let z = roots[i];
            let l = st.log_derivative(z, wk)?;
            let mut s = ZERO;
            for (k, &r) in roots.iter().enumerate() {
                if k != i {
                    s += recip(z - r);
                }
                if paired {
                    s += recip(z - r.conj());
                }
            }
            let w = recip(l - s);
            if !(w.re.is_finite() && w.im.is_finite()) {
                return None;
            }
            roots[i] = z - w;
            let (wn, zn) = (w.norm_sqr(), z.norm_sqr());
            let small = wn <= 1e-18 * zn;
            done[i] = close[i] || wn <= 1.6e-31 * zn;
            close[i] = small;
        }
        if done.iter().all(|&d| d) {
            return Some(if paired { roots.iter().flat_map(|&r| [r, r.conj()]).collect() } else { roots });
        }
    }
    None
}

/// `1/x` as `x̄ / |x|²` (no overflow scaling: |x| stays within 1e-30…1e10 here).
#[inline]
fn recip(x: c64) -> c64 {
    let d = 1.0 / (x.re * x.re + x.im * x.im);
    c64::new(x.re * d, -x.im * d)
}
