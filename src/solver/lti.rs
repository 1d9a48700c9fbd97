//! Closed-form solution of one contact configuration.
//!
//! `M u'' + C u' + K u = F` is written in mass-normalised coordinates
//! `u = Φ η` (Φ M-orthonormal). The rigid-body modes of configurations with
//! fewer than two tires down (the body pivoting about its one grounded axle,
//! or in free flight) are known in closed form, have `K Φ_R = C Φ_R = 0`
//! exactly and move as `η_R = η_R0 + η_R1 τ + ½ f_R τ²`; Φ_F spans their
//! M-orthogonal complement. The flexible block is written first order,
//! `x' = A x + f` (balanced), and diagonalised once, `A = V D V⁻¹`; then every
//! affine output is, within the configuration,
//!
//! `Q(τ) = Q_c + p0 + p1 τ + p2 τ² + Re Σ_j w_j e^{λ_j τ}`
//!
//! with one term per eigenvalue of non-negative imaginary part (its
//! conjugate folded in). Events, peaks and bounds are all evaluated on this
//! expression: no time stepping is involved.

use super::driver::OnArc;
use crate::error::SolveError;
use crate::linalg::modulus;
use crate::model::ContactSet;
use crate::model::Model;
use crate::simd;
use faer::linalg::solvers::DenseSolveCore;
use faer::{c64, Mat};

/// One contact configuration diagonalised: everything that does not depend on the initial state.
#[derive(Debug, Clone)]
pub struct ModalSystem {
    /// Contact mask.
    pub mask: ContactSet,
    n: usize,
    m: usize,
    r: usize,
    phi_f: Vec<f64>, // n × m, column-major
    phi_r: Vec<f64>, // n × r, column-major
    /// `(Φ_Fᵀ M)ᵀ = M Φ_F` (n × m, row-major) and `Φ_Rᵀ M` (r × n, row-major):
    /// a state's modal coordinates (the first transposed, so that its m
    /// sums run side by side, [`simd::gemv2_t`]).
    phim_ft: Vec<f64>,
    phim_r: Vec<f64>,
    /// Without rigid modes Φ_F is diagonal (`M^-1/2`): its diagonal and
    /// that of `M Φ_F`, so that a state's change of coordinates is n
    /// products instead of n² (the same values: the other terms are zeros).
    diag: Option<(Vec<f64>, Vec<f64>)>,
    /// Moduli of the kept eigenvalues, their indices by increasing modulus,
    /// and the moduli in that order.
    labs: Vec<f64>,
    order: Vec<usize>,
    lsort: Vec<f64>,
    /// Whether `order` is the identity (a wide system, put in |λ| order at build).
    ordered: bool,
    /// Eigenvalues kept (Im ≥ 0), rad/s.
    pub lam: Vec<c64>,
    fac: Vec<f64>,
    v_half: Vec<c64>,    // 2m × h, column-major
    vinv_half: Vec<c64>, // h × 2m, row-major
    xp: Vec<f64>,        // 2m
    f_r: Vec<f64>,       // r
    /// Number of outputs.
    pub n_out: usize,
    konst: Vec<f64>, // n_out
    p: Vec<c64>,     // n_out × h
    ru: Vec<f64>,    // n_out × r
    rv: Vec<f64>,    // n_out × r
    /// Girder share of kinetic energy of each kept eigenpair.
    pub girder_share: Vec<f64>,
    /// `e^{λ_j Δ / 2^d}` for d = 0..=[`HALVINGS`], for the scan grid Δ of [`Self::set_grid`].
    pub halving: Halving,
    /// The grid Δ of `halving`, s.
    pub grid: f64,
    /// Which eigensolver produced the eigenpairs.
    pub eigensolver: Eigensolver,
    /// Of a [`Eigensolver::Derived`] system, the eigenpairs (conjugates
    /// counted) taken over unchanged from the base: modes the lifted tire
    /// does not move, to rounding; of a [`Eigensolver::Structured`] one,
    /// the bridge's modes no tire in contact moves, taken as they are.
    pub carried: usize,
    /// The configuration's response to a roll-off support, built on first use.
    arc: std::sync::OnceLock<ArcModal>,
}

/// How a configuration responds to the roll-off arc's support `z(t)`
/// (docs/model.md#roll-off): the modal forcing per unit `z` and `ż`
/// (conjugate factor folded in), the rigid-body forcing, and the outputs'
/// direct feedthrough.
#[derive(Debug, Clone)]
struct ArcModal {
    bz: Vec<c64>,
    bzd: Vec<c64>,
    rz: Vec<f64>,
    rzd: Vec<f64>,
    dz: Vec<f64>,
    dzd: Vec<f64>,
}

/// Degree of the Taylor polynomial of the arc's support on one segment.
/// With the segment at most 1/4 of the distance ρ to the support's branch
/// point and Cauchy's estimate on the circle of radius 3ρ/4 (where
/// `|√(R² − v² t²)| ≤ √3.5 R`), the neglected tail is below
/// `√3.5 R (1/3)^33 / (2/3) < 6e-16 R` (see [`arc_step`]).
pub const ARC_DEGREE: usize = 32;

/// Degree of a slow mode's Taylor polynomial on an arc segment
/// (`|λ| L < ARC_FAST / 4 = 4`: the tail is below `4^34 / 34!` ≈ 1e-18 of
/// the mode's size, the sum's terms at most `e^4` ≈ 55 times it).
const ARC_SLOW_DEGREE: usize = 33;

/// A mode with `|λ| ρ ≥ ARC_FAST` is written as its exponential plus a
/// polynomial particular solution, whose terms `C(k+m, m) m! / ((|λ| ρ)^m 4^k)`
/// (relative to the forcing's) then stay at most 1; a slower one as a
/// Taylor polynomial.
const ARC_FAST: f64 = 16.0;

/// Number of polynomial coefficients an arc segment carries per output:
/// the slow modes' and the rigid-body modes' (the forcing integrated twice).
pub const ARC_TERMS: usize = 1 + if ARC_SLOW_DEGREE > ARC_DEGREE + 2 { ARC_SLOW_DEGREE } else { ARC_DEGREE + 2 };

/// Longest segment on the roll-off arc from time `t0` (s) for a wheel of
/// radius `r` (m) rolling at `v` (m/s): 1/4 of the time `ρ = r/v − t0` left
/// to the branch point of `√(r² − (v t)²)`, which bounds the convergence of
/// the support's Taylor series about `t0`.
pub fn arc_step(r: f64, v: f64, t0: f64) -> f64 {
    (r / v - t0) / 4.0
}

/// Taylor coefficients `a_0..=a_ARC_DEGREE` of the arc's support
/// `z(t0 + τ) = h − R + √(R² − v² (t0 + τ)²)` in τ, by the recurrence of
/// the square root of a quadratic.
pub fn arc_taylor(h: f64, r: f64, v: f64, t0: f64) -> [f64; ARC_DEGREE + 1] {
    let x0 = v * t0;
    // P(τ) = p0 + p1 τ + p2 τ², P = S², S = Σ s_k τ^k.
    let p0 = (r - x0) * (r + x0);
    let (p1, p2) = (-2.0 * v * x0, -v * v);
    let mut sk = [0.0; ARC_DEGREE + 1];
    sk[0] = p0.sqrt();
    for k in 1..=ARC_DEGREE {
        let pk = match k {
            1 => p1,
            2 => p2,
            _ => 0.0,
        };
        let mut acc = pk;
        for i in 1..k {
            acc -= sk[i] * sk[k - i];
        }
        sk[k] = acc / (2.0 * sk[0]);
    }
    let mut a = sk;
    // h − R + s0 without the cancellation of R against s0 near t0 = 0.
    a[0] = h - x0 * x0 / (r + sk[0]);
    a
}

/// The eigensolver behind a [`ModalSystem`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Eigensolver {
    /// Francis QR eigenvalues, eigenvectors by inverse iteration on the quadratic problem.
    Quadratic,
    /// From the model's structure: modal bridge, small vehicle, low-rank
    /// tires (`solver/structured.rs`; configurations without rigid-body modes).
    Structured,
    /// Rank-one update of the configuration with one more tire down ([`ModalSystem::derived`]).
    Derived,
    /// faer's full eigendecomposition (large systems, and the fallback).
    Full,
}

/// Which eigensolvers [`ModalSystem::build`] may try.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Route {
    /// The rank-one update, the structured solve, the quadratic path, faer's.
    Auto,
    /// The rank-one update, the quadratic path, faer's.
    Quadratic,
    /// faer's full eigendecomposition only.
    Full,
}

/// `e^{λ_j Δ / 2^d}` for d = 0..=[`HALVINGS`], each level computed on first
/// use: a fresh scenario's bisections reach a few levels of its three
/// systems, so tabulating all 41 would be mostly wasted.
#[derive(Debug, Clone, Default)]
pub struct Halving {
    lam: Vec<c64>,
    dt: f64,
    levels: Vec<std::sync::OnceLock<Vec<c64>>>,
}

impl Halving {
    fn new(lam: &[c64], dt: f64) -> Self {
        Halving { lam: lam.to_vec(), dt, levels: (0..=HALVINGS).map(|_| std::sync::OnceLock::new()).collect() }
    }

    /// Number of levels (0 before [`ModalSystem::set_grid`]).
    pub fn len(&self) -> usize {
        self.levels.len()
    }

    /// Whether the table is empty (no grid set).
    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }

    /// Level `d`: `e^{λ_j Δ / 2^d}` for every kept eigenvalue.
    pub fn level(&self, d: usize) -> &[c64] {
        self.levels[d].get_or_init(|| {
            let w = self.dt / (1u64 << d) as f64;
            let mut z = vec![c64::new(0.0, 0.0); self.lam.len()];
            crate::cexp::cexp_all(&self.lam, w, &mut z);
            z
        })
    }
}

/// Largest flexible block (unknowns) for the quadratic-problem eigenvectors:
/// measured faster than the full eigendecomposition up to about 45, slower
/// beyond (its per-eigenvalue LU is O(m³); figures in docs/dev/perf-log.md).
pub const QUADRATIC_MAX: usize = 40;

/// Number of eigen terms from which [`Segment::eval`] sums in four lanes
/// (the space model's systems; the single girder's stay below it).
pub const WIDE: usize = 32;

/// Depth of the table of halved grid steps (Δ / 2^40 ≈ 2e-15 s at Δ = 2 ms).
pub const HALVINGS: usize = 40;

impl ModalSystem {
    /// Diagonalises configuration `mask` of `model`, with the model's output functionals.
    pub fn new(model: &Model, mask: ContactSet) -> Result<Self, SolveError> {
        Self::new_with(model, mask, true)
    }

    /// As [`Self::new`]; `quadratic = false` forces faer's full
    /// eigendecomposition instead of the quadratic-problem path (for tests).
    pub fn new_with(model: &Model, mask: ContactSet, quadratic: bool) -> Result<Self, SolveError> {
        Self::build(model, mask, if quadratic { Route::Auto } else { Route::Full }, None)
    }

    /// As [`Self::new`] by eigensolver `solver` alone where it applies
    /// (for tests that compare them): `Structured` or `Derived` as `new`
    /// (the structured solve first), `Quadratic` skips the structured
    /// solve, `Full` is faer's eigendecomposition.
    pub fn new_by(model: &Model, mask: ContactSet, solver: Eigensolver) -> Result<Self, SolveError> {
        let route = match solver {
            Eigensolver::Structured | Eigensolver::Derived => Route::Auto,
            Eigensolver::Quadratic => Route::Quadratic,
            Eigensolver::Full => Route::Full,
        };
        Self::build(model, mask, route, None)
    }

    /// As [`Self::new`], the eigenpairs updated from `base`, a diagonalised
    /// configuration of the same model with exactly one more tire down and
    /// no rigid-body mode (the Stage III system, for Stage II and every
    /// single lift-off; on a wide model also a one-tire-up configuration
    /// without rigid-body modes, for two tires up): a rank-one update instead of an eigensolve
    /// (see `derived_eigen`). Falls back on [`Self::new`]'s eigensolve
    /// when `base` does not qualify or any check on the update fails;
    /// [`Self::eigensolver`] says which ran.
    pub fn derived(model: &Model, mask: ContactSet, base: &ModalSystem) -> Result<Self, SolveError> {
        Self::build(model, mask, Route::Auto, Some(base))
    }

    fn build(model: &Model, mask: ContactSet, route: Route, base: Option<&ModalSystem>) -> Result<Self, SolveError> {
        let n = model.ndof;
        let force = model.force(0.0);
        let mass = model.mass.clone();
        let s: Vec<f64> = mass.iter().map(|x| x.sqrt()).collect();
        let r = model.rigid_modes(mask);
        let m = n - r;
        let eig_err = |why: String| SolveError::Eigen { mask, why };
        let Flexible { kf, ctil, phi_f, phi_r } = Flexible::of(model, mask, &s, r);
        let f_f: Vec<f64> = (0..m).map(|c| (0..n).map(|i| phi_f[c * n + i] * force[i]).sum()).collect();
        let f_r: Vec<f64> = (0..r).map(|c| (0..n).map(|i| phi_r[c * n + i] * force[i]).sum()).collect();
        // Static particular solution K_F ξ_p = f_F (Cholesky: K_F is positive definite).
        let xi_p = crate::linalg::SpdFactor::new(&kf, m)
            .ok_or_else(|| eig_err("flexible stiffness not positive definite".into()))?
            .solve(&f_f);
        let (spectrum, eigensolver, carried) =
            Self::eigenpairs(model, mask, (route, base), (&kf, &ctil), (&s, &phi_f), (m, r))?;
        let (lam, fac, v_half, vinv_half) = by_modulus_when_wide(spectrum, m);
        let h = lam.len();
        let mut xp = vec![0.0; 2 * m];
        xp[..m].copy_from_slice(&xi_p[..m]);
        let girder_share = girder_share(model, &mass, &v_half, &phi_f, (m, r), h);
        let (n_out, konst, p, ru, rv) = project_outputs(model, mask, (&phi_f, &phi_r), &v_half, &xp, (m, r, h));
        clear_avx_state();
        // Φ_Fᵀ M by rows of M (row-major n × m), without a division per entry.
        let mut phim_ft = Vec::with_capacity(n * m);
        for (i, mi) in mass.iter().enumerate() {
            phim_ft.extend((0..m).map(|c| phi_f[c * n + i] * mi));
        }
        let diag = (r == 0)
            .then(|| ((0..n).map(|i| phi_f[i * n + i]).collect(), (0..n).map(|i| phim_ft[i * n + i]).collect()));
        let phim_r: Vec<f64> = (0..r * n).map(|x| phi_r[x] * mass[x % n]).collect();
        let labs: Vec<f64> = lam.iter().map(|&l| modulus(l)).collect();
        let mut order: Vec<usize> = (0..h).collect();
        order.sort_by(|&a, &b| labs[a].total_cmp(&labs[b]));
        let lsort: Vec<f64> = order.iter().map(|&j| labs[j]).collect();
        let ordered = order.iter().enumerate().all(|(k, &j)| k == j);
        Ok(ModalSystem {
            mask,
            n,
            m,
            r,
            phi_f,
            phi_r,
            phim_ft,
            diag,
            phim_r,
            labs,
            order,
            lsort,
            ordered,
            lam,
            fac,
            v_half,
            vinv_half,
            xp,
            f_r,
            n_out,
            konst,
            p,
            ru,
            rv,
            girder_share,
            halving: Halving::default(),
            grid: 0.0,
            eigensolver,
            carried,
            arc: std::sync::OnceLock::new(),
        })
    }

    /// The flexible system's eigenpairs (half spectrum): derived from `base`
    /// by a rank-one update, or by the quadratic eigensolver, or the full
    /// first-order one; with the eigensolver that ran and the modes carried
    /// over from the base.
    #[allow(clippy::type_complexity)]
    fn eigenpairs(
        model: &Model,
        mask: ContactSet,
        (route, base): (Route, Option<&ModalSystem>),
        (kf, ctil): (&[f64], &[f64]),
        (s, phi_f): (&[f64], &[f64]),
        (m, r): (usize, usize),
    ) -> Result<(Spectral, Eigensolver, usize), SolveError> {
        let n = model.ndof;
        // First-order flexible system, balanced as x = [ξ; ξ'/d] with d_i = √K_F,ii,
        // so that both off-diagonal blocks are of the size of the frequencies
        // (the eigenvalues are unchanged; their accuracy no longer suffers from
        // the spread of the girder's ω_n²).
        let om: Vec<f64> = (0..m).map(|i| kf[i * m + i].sqrt()).collect();
        let a = |i: usize, j: usize| {
            if i < m {
                if j == m + i {
                    om[i]
                } else {
                    0.0
                }
            } else if j < m {
                -kf[(i - m) * m + j] / om[i - m]
            } else {
                -ctil[(i - m) * m + j - m] * om[j - m] / om[i - m]
            }
        };
        // Physical first-order coordinates are D x with D = diag(1, d).
        let dscale = |i: usize| if i < m { 1.0 } else { om[i - m] };
        let mut carried = 0;
        // The rank-one update serves every size (its cost is O(m³) against
        // the full eigensolve's much larger constant: the space model's
        // lift-offs, docs/dev/perf-log.md); the quadratic-problem path only
        // up to QUADRATIC_MAX.
        let fast = if route != Route::Full {
            // The wide checks' products from the model's structure (no rigid mode).
            let products = (m > QUADRATIC_MAX).then(|| Products::of(model, mask, s)).flatten();
            // A base with the same tires down and one more.
            let derived =
                base.filter(|b| b.n == n && mask & !b.mask == 0 && (b.mask & !mask).count_ones() == 1).and_then(|b| {
                    let k = (b.mask & !mask).trailing_zeros() as usize;
                    let t = &model.tires[k];
                    derived_eigen(
                        b,
                        (model.tire_vector(k), t.stiffness, t.damping),
                        s,
                        phi_f,
                        (kf, ctil, products.as_ref()),
                        (m, r),
                    )
                });
            let derived = derived.map(|(sp, kept)| {
                carried = kept;
                (sp, Eigensolver::Derived)
            });
            // Without rigid-body modes, from the model's structure.
            let fro = |a: &[f64]| a.iter().map(|x| x * x).sum::<f64>().sqrt();
            let structured = match derived {
                Some(d) => Some(d),
                None if r == 0 && route == Route::Auto => {
                    super::structured::Structure::of(model, mask, (fro(kf), fro(ctil)))
                        .and_then(|st| st.spectrum(kf, ctil, products.as_ref()))
                        .map(|(sp, kept)| {
                            carried = kept;
                            (sp, Eigensolver::Structured)
                        })
                }
                None => None,
            };
            match structured {
                Some(sp) => Some(sp),
                None if m <= QUADRATIC_MAX => {
                    let mut ar: Vec<f64> = (0..4 * m * m).map(|x| a(x / (2 * m), x % (2 * m))).collect();
                    crate::linalg::real_eigenvalues(&mut ar, 2 * m)
                        .and_then(|all| quadratic_eigen(&all, kf, ctil, m))
                        .map(|sp| (sp, Eigensolver::Quadratic))
                }
                None => None,
            }
        } else {
            None
        };
        let (spectrum, eigensolver) = match fast {
            Some(sp) => sp,
            None => (full_eigen(&Mat::<f64>::from_fn(2 * m, 2 * m, a), m, &dscale, mask)?, Eigensolver::Full),
        };
        Ok((spectrum, eigensolver, carried))
    }
    /// Sets the scan grid `dt` (s) of the table of its halvings, so that
    /// bisection inside a grid interval costs one multiply per mode.
    pub fn set_grid(&mut self, dt: f64) {
        self.grid = dt;
        self.halving = Halving::new(&self.lam, dt);
    }

    /// Number of rigid-body modes (the response has a quadratic part when > 0).
    pub fn rigid(&self) -> usize {
        self.r
    }

    /// Number of kept eigenvalues.
    pub fn half(&self) -> usize {
        self.lam.len()
    }

    /// Prepares the closed-form response from displacements `u0` and velocities `v0`.
    pub fn start(&self, u0: &[f64], v0: &[f64], seg: &mut Segment) {
        self.coords(u0, v0, seg);
        seg.arc_terms = 0;
        self.weights(seg);
    }

    /// [`Self::start`]'s modal and rigid-body coordinates of the state, without the weights.
    fn coords(&self, u0: &[f64], v0: &[f64], seg: &mut Segment) {
        let (n, m, h) = (self.n, self.m, self.lam.len());
        seg.x0.clear();
        seg.x0.resize(2 * m, 0.0);
        if let Some((_, pm)) = &self.diag {
            // `0.0 +`: the sum over the zeros of the full product starts at +0.
            for c in 0..m {
                seg.x0[c] = 0.0 + pm[c] * u0[c];
                seg.x0[m + c] = 0.0 + pm[c] * v0[c];
            }
        } else {
            let (a, b) = seg.x0.split_at_mut(m);
            simd::gemv2_t(&self.phim_ft, &u0[..n], &v0[..n], a, b);
        }
        for (x, p) in seg.x0.iter_mut().zip(&self.xp) {
            *x -= p;
        }
        seg.c.clear();
        let wide = h >= WIDE;
        for j in 0..h {
            let row = &self.vinv_half[j * 2 * m..(j + 1) * 2 * m];
            let acc = if wide {
                simd::dot_cr4(row, &seg.x0)
            } else {
                let mut acc = c64::new(0.0, 0.0);
                for (a, x) in row.iter().zip(&seg.x0) {
                    acc += a * x;
                }
                acc
            };
            seg.c.push(acc * self.fac[j]);
        }
        self.start_rest(u0, v0, seg);
    }

    /// [`Self::start`]'s rigid-body coordinates and bookkeeping, after the modal ones.
    fn start_rest(&self, u0: &[f64], v0: &[f64], seg: &mut Segment) {
        let (n, r, h) = (self.n, self.r, self.lam.len());
        seg.er0.clear();
        seg.er1.clear();
        for c in 0..r {
            let ph = &self.phim_r[c * n..(c + 1) * n];
            seg.er0.push((0..n).map(|i| ph[i] * u0[i]).sum());
            seg.er1.push((0..n).map(|i| ph[i] * v0[i]).sum());
        }
        seg.h = h;
        seg.n_out = self.n_out;
        seg.lam.clear();
        seg.lam.extend_from_slice(&self.lam);
        seg.labs.clear();
        seg.labs.extend_from_slice(&self.labs);
        seg.order.clear();
        seg.order.extend_from_slice(&self.order);
        seg.lsort.clear();
        seg.lsort.extend_from_slice(&self.lsort);
        seg.ordered = self.ordered;
    }

    /// The segment's weights by output and its rigid-body polynomial, from
    /// its modal and rigid coordinates.
    fn weights(&self, seg: &mut Segment) {
        let (r, h) = (self.r, self.lam.len());
        seg.poly.clear();
        seg.konst.clear();
        // The weights by output, each a plain map over the modes (vectorised).
        // Every element is written below: the buffers are only resized (a
        // group's segments keep their lengths, so nothing is zeroed first).
        let len = self.n_out * h;
        for v in [&mut seg.w, &mut seg.w1, &mut seg.w2] {
            v.resize(len, c64::new(0.0, 0.0));
        }
        seg.wabs.resize(len, 0.0);
        let rows = seg.w.chunks_exact_mut(h).zip(seg.w1.chunks_exact_mut(h)).zip(seg.w2.chunks_exact_mut(h));
        for (((w, w1), w2), (p, wa)) in rows.zip(self.p.chunks_exact(h).zip(seg.wabs.chunks_exact_mut(h))) {
            simd::weights(p, &seg.c, &self.lam, w, w1, w2, wa);
        }
        for q in 0..self.n_out {
            let (mut p0, mut p1, mut p2) = (0.0, 0.0, 0.0);
            for c in 0..r {
                let (gu, gv) = (self.ru[q * r + c], self.rv[q * r + c]);
                p0 += gu * seg.er0[c] + gv * seg.er1[c];
                p1 += gu * seg.er1[c] + gv * self.f_r[c];
                p2 += 0.5 * gu * self.f_r[c];
            }
            seg.poly.push([p0, p1, p2]);
            seg.konst.push(self.konst[q]);
        }
    }

    /// As [`Self::start`], on the roll-off arc: the bumped tires in contact
    /// follow the support `z(t0 + τ)` of `arc` (docs/model.md#roll-off),
    /// written as its Taylor polynomial about `arc.t0` ([`arc_taylor`]; the
    /// segment must not be longer than [`arc_step`]). The response is then
    /// exact for that polynomial forcing: a fast mode is its exponential
    /// plus a polynomial particular solution, a slow one (`|λ| ρ < ARC_FAST`)
    /// a Taylor polynomial, and the rigid-body modes integrate the forcing
    /// twice; every output gains the polynomial `arc_terms` coefficients.
    pub(crate) fn start_arc(&self, model: &Model, arc: &OnArc, u0: &[f64], v0: &[f64], seg: &mut Segment) {
        // The weights come last, from the coefficients the arc's forcing changes.
        self.coords(u0, v0, seg);
        let (r, h, nt) = (self.r, self.lam.len(), ARC_TERMS);
        let am = self.arc.get_or_init(|| self.arc_modal(model));
        let (rad, v) = (arc.law.tire_radius, arc.law.speed);
        let a = arc_taylor(arc.h, rad, v, arc.t0);
        let rho = rad / v - arc.t0;
        // The support's rate, term by term: ż_k = (k + 1) a_{k+1}.
        let ad = |k: usize| if k < ARC_DEGREE { (k + 1) as f64 * a[k + 1] } else { 0.0 };
        let zero = c64::new(0.0, 0.0);
        // Every coefficient is written below: the buffers are only resized.
        seg.mp.resize(h * nt, zero);
        seg.mlen.resize(h, 0);
        let adk: [f64; ARC_DEGREE + 1] = std::array::from_fn(ad);
        for (j, mp) in seg.mp.chunks_exact_mut(nt).enumerate() {
            let lam = self.lam[j];
            let (bz, bzd) = (am.bz[j], am.bzd[j]);
            if modulus(lam) * rho >= ARC_FAST {
                let inv = c64::new(1.0, 0.0) / lam;
                let mut next = zero;
                for k in (0..=ARC_DEGREE).rev() {
                    next = (next * (k + 1) as f64 - (bz * a[k] + bzd * adk[k])) * inv;
                    mp[k] = next;
                }
                mp[ARC_DEGREE + 1..].fill(zero);
                seg.mlen[j] = ARC_DEGREE + 1;
                seg.c[j] -= mp[0];
            } else {
                mp[0] = seg.c[j];
                for k in 0..ARC_SLOW_DEGREE {
                    let g = if k <= ARC_DEGREE { bz * a[k] + bzd * adk[k] } else { zero };
                    mp[k + 1] = (lam * mp[k] + g) * (1.0 / (k + 1) as f64);
                }
                mp[ARC_SLOW_DEGREE + 1..].fill(zero);
                seg.mlen[j] = ARC_SLOW_DEGREE + 1;
                seg.c[j] = zero;
            }
        }
        // Real and imaginary parts apart, so that the sums over the modes below vectorise.
        seg.mp_re.clear();
        seg.mp_re.extend(seg.mp.iter().map(|x| x.re));
        seg.mp_im.clear();
        seg.mp_im.extend(seg.mp.iter().map(|x| x.im));
        seg.rp.clear();
        seg.rp.resize(r * nt, 0.0);
        for c in 0..r {
            for k in 0..=ARC_DEGREE {
                let f = am.rz[c] * a[k] + am.rzd[c] * adk[k];
                seg.rp[c * nt + k + 2] = f / ((k + 1) * (k + 2)) as f64;
            }
        }
        seg.hp.resize(self.n_out * nt, 0.0);
        seg.hb.clear();
        let len = arc_step(rad, v, arc.t0);
        for (q, hq) in seg.hp.chunks_exact_mut(nt).enumerate() {
            hq.fill(0.0);
            // Re(p_qj m_jk) summed over the modes, a mode's row at a time (contiguous).
            for (j, pq) in self.p[q * h..(q + 1) * h].iter().enumerate() {
                let l = seg.mlen[j];
                let (mr, mi) = (&seg.mp_re[j * nt..j * nt + l], &seg.mp_im[j * nt..j * nt + l]);
                for ((hk, r), i) in hq[..l].iter_mut().zip(mr).zip(mi) {
                    *hk += pq.re * r - pq.im * i;
                }
            }
            for c in 0..r {
                let (gu, gv, rp) = (self.ru[q * r + c], self.rv[q * r + c], &seg.rp[c * nt..(c + 1) * nt]);
                for k in 0..nt {
                    let rd = if k + 1 < nt { (k + 1) as f64 * rp[k + 1] } else { 0.0 };
                    hq[k] += gu * rp[k] + gv * rd;
                }
            }
            for k in 0..=ARC_DEGREE {
                hq[k] += am.dz[q] * a[k] + am.dzd[q] * adk[k];
            }
            for order in 2..=4 {
                seg.hb.push(poly_bound(hq, order, len));
            }
        }
        self.weights(seg);
        seg.arc_terms = nt;
        seg.arc_len = len;
    }

    /// The configuration's [`ArcModal`].
    fn arc_modal(&self, model: &Model) -> ArcModal {
        let (n, m, r, h) = (self.n, self.m, self.r, self.lam.len());
        let (ez, ezd) = model.arc_forcing(self.mask);
        let project = |e: &[f64]| -> (Vec<c64>, Vec<f64>) {
            let ff: Vec<f64> = (0..m).map(|c| (0..n).map(|i| self.phi_f[c * n + i] * e[i]).sum()).collect();
            let b = (0..h)
                .map(|j| {
                    let row = &self.vinv_half[j * 2 * m..(j + 1) * 2 * m];
                    let mut acc = c64::new(0.0, 0.0);
                    for i in 0..m {
                        acc += row[m + i] * ff[i];
                    }
                    acc * self.fac[j]
                })
                .collect();
            let rr = (0..r).map(|c| (0..n).map(|i| self.phi_r[c * n + i] * e[i]).sum()).collect();
            (b, rr)
        };
        let ((bz, rz), (bzd, rzd)) = (project(&ez), project(&ezd));
        let (dz, dzd) = model.arc_feedthrough(self.mask);
        ArcModal { bz, bzd, rz, rzd, dz, dzd }
    }

    /// The weights `w_{q,j}` of one kept eigenvalue `j` in outputs `qs`
    /// from displacements `u0` and velocities `v0`: what [`Self::start`]
    /// puts in `seg.w[q * h + j]` (the same coefficient `c_j`, by the same
    /// sums), without the other modes and outputs — the bridge-mode signal's
    /// one evaluation per solve.
    pub fn pair_weights(&self, u0: &[f64], v0: &[f64], j: usize, qs: &[usize]) -> Vec<c64> {
        let (n, m, h) = (self.n, self.m, self.lam.len());
        let mut x0 = vec![0.0; 2 * m];
        if let Some((_, pm)) = &self.diag {
            for c in 0..m {
                x0[c] = 0.0 + pm[c] * u0[c];
                x0[m + c] = 0.0 + pm[c] * v0[c];
            }
        } else {
            let (a, b) = x0.split_at_mut(m);
            simd::gemv2_t(&self.phim_ft, &u0[..n], &v0[..n], a, b);
        }
        for (x, p) in x0.iter_mut().zip(&self.xp) {
            *x -= p;
        }
        let row = &self.vinv_half[j * 2 * m..(j + 1) * 2 * m];
        let acc = if h >= WIDE {
            simd::dot_cr4(row, &x0)
        } else {
            row.iter().zip(&x0).fold(c64::new(0.0, 0.0), |acc, (a, x)| acc + a * x)
        };
        let c = acc * self.fac[j];
        qs.iter().map(|&q| self.p[q * h + j] * c).collect()
    }

    /// Displacements and velocities at time `tau` of segment `seg`, with `z_j = e^{λ_j τ}`.
    pub fn state(&self, seg: &Segment, tau: f64, z: &[c64], u: &mut [f64], v: &mut [f64]) {
        let (n, m, r, h) = (self.n, self.m, self.r, self.lam.len());
        let mut y = self.xp.clone();
        // Zipped slices, no bounds checks: the loops vectorise (same sums, same order).
        for (j, ((c, zj), col)) in seg.c.iter().zip(&z[..h]).zip(self.v_half.chunks_exact(2 * m)).enumerate() {
            let mut coef = c * zj;
            if seg.arc_terms > 0 {
                coef += horner_c(&seg.mp[j * seg.arc_terms..(j + 1) * seg.arc_terms], tau);
            }
            simd::axpy_re(&mut y, col, coef);
        }
        u.fill(0.0);
        v.fill(0.0);
        let (u, v) = (&mut u[..n], &mut v[..n]);
        if let Some((d, _)) = &self.diag {
            for i in 0..n {
                u[i] = 0.0 + d[i] * y[i];
                v[i] = 0.0 + d[i] * y[m + i];
            }
        } else {
            for (c, ph) in self.phi_f.chunks_exact(n).enumerate() {
                simd::axpy2(u, v, ph, y[c], y[m + c]);
            }
        }
        for c in 0..r {
            let ph = &self.phi_r[c * n..(c + 1) * n];
            let mut e = seg.er0[c] + seg.er1[c] * tau + 0.5 * self.f_r[c] * tau * tau;
            let mut ed = seg.er1[c] + self.f_r[c] * tau;
            if seg.arc_terms > 0 {
                let rp = &seg.rp[c * seg.arc_terms..(c + 1) * seg.arc_terms];
                e += horner_d(rp, 0, tau);
                ed += horner_d(rp, 1, tau);
            }
            for i in 0..n {
                u[i] += ph[i] * e;
                v[i] += ph[i] * ed;
            }
        }
    }
}

/// Eigenvalues kept (Im ≥ 0), their weights, right eigenvectors (2m × h,
/// column-major) and the matching rows of V⁻¹ (h × 2m), in physical first-order coordinates.
pub(crate) type Spectral = (Vec<c64>, Vec<f64>, Vec<c64>, Vec<c64>);

/// Indices of the eigenvalues with Im ≥ 0 and their weights (2 for a
/// conjugate pair, 1 for a real one); None if they do not pair up.
fn classify(all: &[c64]) -> Option<(Vec<usize>, Vec<f64>)> {
    let mut keep = Vec::new();
    let mut fac = Vec::new();
    let (mut pairs, mut reals) = (0, 0);
    for (j, l) in all.iter().enumerate() {
        let tol = 1e-12 * modulus(*l);
        if l.im > tol {
            keep.push(j);
            fac.push(2.0);
            pairs += 1;
        } else if l.im.abs() <= tol {
            keep.push(j);
            fac.push(1.0);
            reals += 1;
        }
    }
    (2 * pairs + reals == all.len()).then_some((keep, fac))
}

/// The fast path: the eigenvalues `all` (all 2m, of the balanced
/// first-order matrix, by [`crate::linalg::real_eigenvalues`]), then each eigenvector from the
/// quadratic problem `(λ² + λ C + K) v = 0` (inverse iteration at the
/// computed λ). The m × m complex LUs are written out
/// ([`crate::linalg::clu_in_place`]): faer's general LU and matrix set-up
/// cost ~5× the arithmetic at these sizes.
// This, `derived_eigen`, `assemble` and `full_eigen` stay out of line so
// that profiles show the stages of a diagonalisation apart (called once per
// system, the calls cost nothing).
#[inline(never)]
fn quadratic_eigen(all: &[c64], kf: &[f64], cf: &[f64], m: usize) -> Option<Spectral> {
    let zero = c64::new(0.0, 0.0);
    let mut lu = vec![zero; m * m];
    let mut piv = vec![0usize; m];
    assemble(all, (kf, cf, None), m, |_, l, v| {
        for (r, ((lr, kr), cr)) in lu.chunks_exact_mut(m).zip(kf.chunks_exact(m)).zip(cf.chunks_exact(m)).enumerate() {
            for ((x, &k), &c) in lr.iter_mut().zip(kr).zip(cr) {
                *x = c64::new(k, 0.0) + l * c;
            }
            lr[r] += l * l;
        }
        if !crate::linalg::clu_in_place(&mut lu, m, &mut piv) {
            return false;
        }
        for (i, x) in v.iter_mut().enumerate() {
            *x = c64::new(1.0 + 0.37 * i as f64, 0.1 * (i % 3) as f64);
        }
        for _ in 0..2 {
            crate::linalg::clu_solve(&lu, m, &piv, v);
            if !normalise(v) {
                return false;
            }
        }
        true
    })
}

/// The flexible block of one contact configuration in mass-normalised
/// coordinates of the complement of its rigid-body modes.
struct Flexible {
    /// Stiffness `K_F` (m × m row-major, symmetrised).
    kf: Vec<f64>,
    /// Damping `C_F` (m × m row-major, symmetrised).
    ctil: Vec<f64>,
    /// Flexible modes Φ_F (u = Φ_F ξ), column c at `c n ..`.
    phi_f: Vec<f64>,
    /// Mass-normalised rigid-body modes Φ_R, column c at `c n ..`.
    phi_r: Vec<f64>,
}

impl Flexible {
    /// The flexible block of configuration `mask` of `model`, with `s` the
    /// square roots of the mass diagonal and `r` its rigid-body modes.
    fn of(model: &Model, mask: ContactSet, s: &[f64], r: usize) -> Self {
        let n = model.ndof;
        let m = n - r;
        let kmat = model.stiffness(mask);
        let cmat = model.damping(mask);
        if r == 0 {
            // Mass normalisation and symmetrisation in one pass, without
            // faer's matrices (the same operations as below with Q = I:
            // the same bits; their set-up was most of this on the single girder).
            // Entry (j, i) is entry (i, j) to the bit (the sum and the
            // product commute exactly), so each pair is formed once.
            let sym = |a: &[f64]| -> Vec<f64> {
                let mut out = vec![0.0; n * n];
                for i in 0..n {
                    for j in i..n {
                        let x = 0.5 * (a[i * n + j] / (s[i] * s[j]) + a[j * n + i] / (s[j] * s[i]));
                        out[i * n + j] = x;
                        out[j * n + i] = x;
                    }
                }
                out
            };
            let mut phi_f = vec![0.0; n * n];
            for (i, si) in s.iter().enumerate() {
                phi_f[i * n + i] = 1.0 / si;
            }
            return Flexible { kf: sym(&kmat), ctil: sym(&cmat), phi_f, phi_r: Vec::new() };
        }
        // Mass-normalised rigid modes and an orthonormal basis of their complement.
        let rigid = model.rigid_basis(mask);
        let mut rt = Mat::<f64>::zeros(n, r);
        for (c, v) in rigid.iter().enumerate() {
            for i in 0..n {
                rt[(i, c)] = s[i] * v[i];
            }
        }
        let q = rt.qr().compute_Q();
        // Q's first r columns span the rigid modes; the rest is the flexible complement.
        // In the mass-normalised complement coordinates ξ (u = Φ_F ξ, Φ_F = M^-1/2 Q_F,
        // M-orthonormal) the flexible block is ξ'' + C_F ξ' + K_F ξ = f_F. No
        // undamped eigenproblem is solved: faer's symmetric solver loses relative
        // accuracy on such graded matrices above n = 128 (measured: residual 25×
        // the smallest eigenvalue at n = 134), and the first-order eigensolve
        // does not need one.
        let ktil = Mat::<f64>::from_fn(n, n, |i, j| kmat[i * n + j] / (s[i] * s[j]));
        let ctil_full = Mat::<f64>::from_fn(n, n, |i, j| cmat[i * n + j] / (s[i] * s[j]));
        let qf = q.subcols(r, m).to_owned();
        let (kf, cf) = (qf.transpose() * &ktil * &qf, qf.transpose() * &ctil_full * &qf);
        let kf: Vec<f64> = (0..m * m).map(|x| 0.5 * (kf[(x / m, x % m)] + kf[(x % m, x / m)])).collect();
        let ctil: Vec<f64> = (0..m * m).map(|x| 0.5 * (cf[(x / m, x % m)] + cf[(x % m, x / m)])).collect();
        let phi_f: Vec<f64> =
            (0..m).flat_map(|c| (0..n).map(move |i| (c, i))).map(|(c, i)| q[(i, r + c)] / s[i]).collect();
        let phi_r: Vec<f64> = (0..r).flat_map(|c| (0..n).map(move |i| (c, i))).map(|(c, i)| q[(i, c)] / s[i]).collect();
        Flexible { kf, ctil, phi_f, phi_r }
    }
}

/// A wide system's modes in |λ| order: the bounds walk the modes in that
/// order (see `Slack`), and in it they read contiguous memory instead of
/// gathering. Below WIDE the eigensolver's order is kept (the single
/// girder's sums, and so its results, stay bit for bit).
fn by_modulus_when_wide(spectrum: Spectral, m: usize) -> Spectral {
    let (lam, fac, v_half, vinv_half) = spectrum;
    let h = lam.len();
    if h < WIDE {
        return (lam, fac, v_half, vinv_half);
    }
    let mut by: Vec<usize> = (0..h).collect();
    by.sort_by(|&a, &b| modulus(lam[a]).total_cmp(&modulus(lam[b])));
    // Mode j's column of V and row of V⁻¹ are both its j-th block of 2m,
    // copied slice by slice (a flat-mapped iterator was 10 % of a fresh
    // deck scenario).
    let blocks = |v: &[c64]| {
        let mut out = Vec::with_capacity(v.len());
        for &j in &by {
            out.extend_from_slice(&v[j * 2 * m..(j + 1) * 2 * m]);
        }
        out
    };
    (
        by.iter().map(|&j| lam[j]).collect::<Vec<_>>(),
        by.iter().map(|&j| fac[j]).collect::<Vec<_>>(),
        blocks(&v_half),
        blocks(&vinv_half),
    )
}

/// Girder share of kinetic energy of each of the `h` eigenpairs (velocity ∝ λ Φ_F η).
/// Without rigid modes (`r == 0`) Φ_F is diagonal and each displacement
/// takes its one non-zero product: the other terms of the full sum are
/// exact zeros, so the energies are the same to the bit, for n instead of
/// n·m products (measured in docs/dev/perf-log.md, "Fresh scenarios").
fn girder_share(
    model: &Model,
    mass: &[f64],
    v_half: &[c64],
    phi_f: &[f64],
    (m, r): (usize, usize),
    h: usize,
) -> Vec<f64> {
    let (n, nm) = (model.ndof, model.n_modes);
    // The girder's share of Σ m_i |u_i|² over one pair's displacements u_i.
    let share = |u: &mut dyn FnMut(usize) -> c64| {
        let (mut tot, mut gir) = (0.0, 0.0);
        for i in 0..n {
            let e = mass[i] * u(i).norm_sqr();
            tot += e;
            if i < nm {
                gir += e;
            }
        }
        if tot > 0.0 {
            gir / tot
        } else {
            0.0
        }
    };
    if r > 0 && h >= WIDE {
        // The space model's configurations with rigid-body modes: U = Φ_F V
        // (n × m real by m × h complex) as one real product with
        // [Re V | Im V] (faer's GEMM, sequential) instead of n·m products
        // per pair (6 % of a fresh deck scenario).
        let ph = Mat::<f64>::from_fn(n, m, |i, x| phi_f[x * n + i]);
        let v = Mat::<f64>::from_fn(m, 2 * h, |x, c| {
            let z = v_half[(c % h) * 2 * m + x];
            if c < h {
                z.re
            } else {
                z.im
            }
        });
        let mut u = Mat::<f64>::zeros(n, 2 * h);
        faer::linalg::matmul::matmul(&mut u, faer::Accum::Replace, &ph, &v, 1.0, faer::Par::Seq);
        return (0..h).map(|c| share(&mut |i| c64::new(u[(i, c)], u[(i, h + c)]))).collect();
    }
    (0..h)
        .map(|c| {
            let col = &v_half[c * 2 * m..c * 2 * m + m];
            share(&mut |i| {
                let mut ui = c64::new(0.0, 0.0);
                if r == 0 {
                    ui += col[i] * phi_f[i * n + i];
                } else {
                    for (x, ph) in col.iter().zip(phi_f.chunks_exact(n)) {
                        ui += *x * ph[i];
                    }
                }
                ui
            })
        })
        .collect()
}

/// The outputs of configuration `mask` projected on the modal solution:
/// their number, constants, modal coefficients (n_out × h) and rigid-body
/// displacement and velocity coefficients (n_out × r).
#[allow(clippy::type_complexity)]
fn project_outputs(
    model: &Model,
    mask: ContactSet,
    (phi_f, phi_r): (&[f64], &[f64]),
    v_half: &[c64],
    xp: &[f64],
    (m, r, h): (usize, usize, usize),
) -> (usize, Vec<f64>, Vec<c64>, Vec<f64>, Vec<f64>) {
    let n = model.ndof;
    let outs = model.outputs(mask);
    let n_out = outs.rows.len();
    let mut konst = vec![0.0; n_out];
    let mut p = vec![c64::new(0.0, 0.0); n_out * h];
    let mut ru = vec![0.0; n_out * r];
    let mut rv = vec![0.0; n_out * r];
    for (qi, row) in outs.rows.iter().enumerate() {
        // G T_F: [g_u Φ_F, g_v Φ_F]. Without rigid modes Φ_F is diagonal:
        // `0.0 + g φ` is what the full sum gives, its other terms being
        // exact zeros (the same bits, signed zeros included).
        let mut gt = vec![0.0; 2 * m];
        for (c, ph) in phi_f.chunks_exact(n).enumerate().take(m) {
            let (mut su, mut sv) = (0.0, 0.0);
            if r == 0 {
                su += row.row[c] * ph[c];
                sv += row.row[n + c] * ph[c];
            } else {
                for ((gu, gv), p) in row.row[..n].iter().zip(&row.row[n..2 * n]).zip(ph) {
                    su += gu * p;
                    sv += gv * p;
                }
            }
            gt[c] = su;
            gt[m + c] = sv;
        }
        konst[qi] = row.constant + gt.iter().zip(xp).map(|(g, x)| g * x).sum::<f64>();
        for c in 0..h {
            let col = &v_half[c * 2 * m..(c + 1) * 2 * m];
            // In the vector kernel's partial sums: on the space model
            // n_out × h × 2m = 28 × 87 × 174 products per configuration
            // (10 % of a fresh deck scenario as a running sum), on the
            // single girder 9 × 14 × 28.
            p[qi * h + c] = simd::dot_cr4(col, &gt);
        }
        for c in 0..r {
            ru[qi * r + c] = (0..n).map(|i| row.row[i] * phi_r[c * n + i]).sum();
            rv[qi * r + c] = (0..n).map(|i| row.row[n + i] * phi_r[c * n + i]).sum();
        }
    }
    (n_out, konst, p, ru, rv)
}

/// The eigenpairs of a configuration from those of `base`, which has one
/// more tire down (tire `k`), without an eigensolve: removing the tire
/// changes the first-order matrix by a rank-one term, `A = A_base + e wᵀ`
/// with `e = [0; b̃]`, `w = [k_t b̃; c_t b̃]` and `b̃ = M^-1/2 b` (b the tire's
/// penetration vector), so the new eigenvalues are the roots of
/// `1 + Σ_j (wᵀ r_j)(l_jᵀ e) / (λ_j − μ)` over the base's eigenpairs
/// ([`crate::linalg::secular_roots`]), `r` of them at zero when the vehicle
/// gains rigid-body modes, and each eigenvector is `Σ_j r_j (l_jᵀ e) / (λ_j − μ)`,
/// taken into this configuration's flexible coordinates (`phi_f`). A base
/// mode the tire does not touch (`b̃ᵀ ξ_j` below rounding) is kept as it is.
/// Every pair then passes the same checks against this configuration's own
/// `K_F`, `C_F` as the inverse-iteration path ([`assemble`]); None — and the
/// caller diagonalises from scratch — if any fails. It serves every size:
/// on the space model (m = 86–87, where the alternative is faer's full
/// eigendecomposition) one configuration costs 34 M instructions against
/// 168 M (callgrind, the 20 m T-beam deck; docs/dev/perf-log.md).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn derived_eigen(
    base: &ModalSystem,
    tire: (&[f64], f64, f64),
    s: &[f64],
    phi_f: &[f64],
    (kf, cf, products): (&[f64], &[f64], Option<&Products>),
    (m, r): (usize, usize),
) -> Option<(Spectral, usize)> {
    let n = base.n;
    if base.r != 0 || base.m != n || m + r != n {
        return None;
    }
    let (b, kt, ct) = tire;
    let bt: Vec<f64> = b.iter().zip(s).map(|(b, s)| b / s).collect();
    let bnorm = bt.iter().map(|x| x * x).sum::<f64>().sqrt();
    let fro = |a: &[f64]| a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (knorm, cnorm) = (fro(kf), fro(cf));
    // Every eigenvalue of the base, conjugates included: poles, residues,
    // and the displacement part of r_j (l_jᵀ e), or the kept modes.
    let mut poles = Vec::with_capacity(2 * n);
    let mut res = Vec::with_capacity(2 * n);
    let mut ys: Vec<c64> = Vec::with_capacity(2 * n * n);
    let mut kept: Vec<(c64, usize, bool)> = Vec::new();
    // Each pole's index in `poles`, and whether its conjugate follows it.
    let mut groups: Vec<(usize, bool)> = Vec::new();
    for j in 0..base.lam.len() {
        let col = &base.v_half[j * 2 * n..(j + 1) * 2 * n];
        let row = &base.vinv_half[j * 2 * n..(j + 1) * 2 * n];
        let (mut bx, mut bv, mut beta, mut nx) = (c64::new(0.0, 0.0), c64::new(0.0, 0.0), c64::new(0.0, 0.0), 0.0);
        for i in 0..n {
            bx += col[i] * bt[i];
            bv += col[n + i] * bt[i];
            beta += row[n + i] * bt[i];
            nx += col[i].norm_sqr();
        }
        let l = base.lam[j];
        let a = (bx * kt + bv * ct) * beta;
        // The base pair's residual in this configuration's quadratic
        // problem, (k_t + λ c_t) b̃ (b̃ᵀ ξ_j), below rounding: kept.
        let resid = modulus(c64::new(kt, 0.0) + l * ct) * bnorm * modulus(bx);
        let scale = nx.sqrt() * (l.norm_sqr() + modulus(l) * cnorm + knorm);
        let conj = base.fac[j] == 2.0;
        if a == c64::new(0.0, 0.0) || resid <= 1e-16 * scale {
            kept.push((l, j, false));
            if conj {
                kept.push((l.conj(), j, true));
            }
            continue;
        }
        groups.push((poles.len(), conj));
        poles.push(l);
        res.push(a);
        ys.extend(col[..n].iter().map(|x| x * beta));
        if conj {
            poles.push(l.conj());
            res.push(a.conj());
            ys.extend(col[..n].iter().map(|x| (x * beta).conj()));
        }
    }
    let roots = crate::linalg::secular_roots(&poles, &res, 2 * r)?;
    let mut all: Vec<c64> = roots.iter().map(|&(p, d)| poles[p] + d).collect();
    all.extend(kept.iter().map(|k| k.0));
    let nroots = roots.len();
    // Base coordinates are M^1/2 u; this configuration's are Φ_Fᵀ M u = Q_Fᵀ M^1/2 u.
    let qf: Vec<f64> = phi_f.chunks_exact(n).flat_map(|ph| ph.iter().zip(s).map(|(p, s)| p * s)).collect();
    // A wide system (the space model) forms every root's vector at once:
    // Ξ = Y T with T_qj = 1/(λ_q − μ_j) ([`pair_product`]), then V = Q_Fᵀ Ξ,
    // as matrix products (faer's GEMM, sequential inside the sweep's pool) instead of
    // a vector sum and a projection per root: the same sums in another
    // order, ~7 M → ~1 M cycles per lift-off configuration of the 20 m
    // T-beam deck (docs/dev/perf-log.md).
    // Only the roots `assemble` keeps (Im ≥ 0 by `classify`'s tolerance)
    // are asked for: a conjugate's vector is never formed. `col[j]` is
    // root j's column, or None (then the sum below serves).
    let col: Vec<Option<usize>> = {
        let mut k = 0;
        (0..nroots)
            .map(|j| {
                let l = all[j];
                (l.im >= -1e-12 * modulus(l)).then(|| {
                    k += 1;
                    k - 1
                })
            })
            .collect()
    };
    let nk = col.iter().flatten().count();
    let wide_v = (m > QUADRATIC_MAX).then(|| {
        let asked: Vec<(usize, c64)> = (0..nroots).filter(|&j| col[j].is_some()).map(|j| roots[j]).collect();
        let xr = pair_product(&ys, n, &groups, &poles, &asked);
        if r == 0 {
            // Without rigid-body modes Q_F = I: V = Ξ (a lift-off of the
            // deck's 3-D truck on three tires; the product was an eighth of it).
            return xr;
        }
        let q = Mat::<f64>::from_fn(m, n, |k, i| qf[k * n + i]);
        let mut v = Mat::<f64>::zeros(m, 2 * nk);
        faer::linalg::matmul::matmul(&mut v, faer::Accum::Replace, &q, &xr, 1.0, faer::Par::Seq);
        v
    });
    let mut xi = vec![c64::new(0.0, 0.0); n];
    assemble(&all, (kf, cf, products), m, |j, _, v| {
        if let (Some(w), Some(&Some(c))) = (&wide_v, col.get(j)) {
            for (k, x) in v.iter_mut().enumerate() {
                *x = c64::new(w[(k, c)], w[(k, nk + c)]);
            }
            return normalise(v);
        }
        xi.fill(c64::new(0.0, 0.0));
        if j < nroots {
            let (p, d) = roots[j];
            for (q, y) in ys.chunks_exact(n).enumerate() {
                let t = c64::new(1.0, 0.0) / ((poles[q] - poles[p]) - d);
                crate::simd::cadd_scaled(&mut xi, y, t);
            }
        } else {
            let (_, jb, conj) = kept[j - nroots];
            for (x, y) in xi.iter_mut().zip(&base.v_half[jb * 2 * n..jb * 2 * n + n]) {
                *x = if conj { y.conj() } else { *y };
            }
        }
        if r == 0 {
            // Q_F = I, as above.
            v.copy_from_slice(&xi);
        } else {
            for (x, q) in v.iter_mut().zip(qf.chunks_exact(n)) {
                *x = xi.iter().zip(q).map(|(x, q)| *x * *q).sum();
            }
        }
        normalise(v)
    })
    .map(|sp| (sp, kept.len()))
}

/// `[Re Ξ | Im Ξ]` (n × 2 nk) of the rank-one update's eigenvectors,
/// `Ξ = Y T` with `T_qc = 1/(λ_q − μ_c)` for the roots `roots` (`(p, d)`:
/// `μ = λ_p + d`), `Y`'s column q at `ys[q n ..]`, `groups` each pole's
/// index and whether its conjugate follows it.
///
/// One real product: a pole and its conjugate have conjugate y, and
/// `y t₁ + ȳ t₂ = Re y (t₁ + t₂) + Im y · i(t₁ − t₂)`, so with `A = Re Y`,
/// `B = Im Y` over the pairs, `U = t₁ + t₂`, `W = i(t₁ − t₂)` (a single
/// pole: `U = t`, `W = i t`), `Ξ = A U + B W = [A | B] [[Re U, Im U];
/// [Re W, Im W]]`: half the arithmetic of the complex product `Y T` (an
/// eighth of a lift-off configuration of the deck).
fn pair_product(ys: &[c64], n: usize, groups: &[(usize, bool)], poles: &[c64], roots: &[(usize, c64)]) -> Mat<f64> {
    let nk = roots.len();
    let tq = |q: usize, c: usize| {
        let (p, d) = roots[c];
        // 1/x as x̄/|x|²: the pole gaps here never approach overflow.
        let x = (poles[q] - poles[p]) - d;
        x.conj() * (1.0 / x.norm_sqr())
    };
    let g = groups.len();
    let ab = Mat::<f64>::from_fn(n, 2 * g, |i, k| {
        let y = ys[groups[k % g].0 * n + i];
        if k < g {
            y.re
        } else {
            y.im
        }
    });
    let mut uw = Mat::<f64>::zeros(2 * g, 2 * nk);
    for (k, &(q, paired)) in groups.iter().enumerate() {
        for c in 0..nk {
            let t1 = tq(q, c);
            let (u, w) = if paired {
                let t2 = tq(q + 1, c);
                (t1 + t2, c64::new(0.0, 1.0) * (t1 - t2))
            } else {
                (t1, c64::new(0.0, 1.0) * t1)
            };
            uw[(k, c)] = u.re;
            uw[(k, nk + c)] = u.im;
            uw[(g + k, c)] = w.re;
            uw[(g + k, nk + c)] = w.im;
        }
    }
    let mut xr = Mat::<f64>::zeros(n, 2 * nk);
    faer::linalg::matmul::matmul(&mut xr, faer::Accum::Replace, &ab, &uw, 1.0, faer::Par::Seq);
    xr
}

/// Products with a wide configuration's mass-normalised stiffness and
/// damping `K_F`, `C_F` (no rigid-body mode: `K_F = S⁻¹ K S⁻¹`, `S = M^½`)
/// from the model's tire-free matrices, sparse (the bridge's modes are
/// uncoupled without tires; the vehicle's block is small), and its tires in
/// contact, rank one each: `K = K₀ + Σ k_t b_t b_tᵀ`. For [`assemble`]'s
/// residual check and left vectors on the space model: O(nnz + T m) per
/// vector where the dense product is O(m²) (two 174 × 174 × 174 products
/// per configuration of the 20 m T-beam deck, a fifth of a lift-off's
/// cost). The same model data as `K_F`, `C_F`, only summed in another
/// order; independent of every eigensolve.
pub(crate) struct Products {
    m: usize,
    /// `(row, column, K₀ entry, C₀ entry)` of the nonzeros, mass-normalised.
    nz: Vec<(usize, usize, f64, f64)>,
    /// Per tire in contact: `S⁻¹ b_t`, `k_t`, `c_t`.
    tires: Vec<(Vec<f64>, f64, f64)>,
}

impl Products {
    /// Configuration `mask` of `model` (`s`: the square roots of the mass
    /// diagonal); None with rigid-body modes.
    pub(crate) fn of(model: &Model, mask: ContactSet, s: &[f64]) -> Option<Self> {
        let n = model.ndof;
        if model.rigid_modes(mask) != 0 {
            return None;
        }
        let (k0, c0) = model.tire_free();
        let mut nz = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (k, c) = (k0[i * n + j], c0[i * n + j]);
                if k != 0.0 || c != 0.0 {
                    nz.push((i, j, k / (s[i] * s[j]), c / (s[i] * s[j])));
                }
            }
        }
        let tires = (0..model.n_tires)
            .filter(|&k| mask & (1 << k) != 0)
            .map(|k| {
                let b: Vec<f64> = model.tire_vector(k).iter().zip(s).map(|(b, s)| b / s).collect();
                (b, model.tires[k].stiffness, model.tires[k].damping)
            })
            .collect();
        Some(Products { m: n, nz, tires })
    }

    /// `(K_F X, C_F X)` for real `X` (m × cols).
    fn apply(&self, x: &Mat<f64>) -> (Mat<f64>, Mat<f64>) {
        let (m, cols) = (self.m, x.ncols());
        let (mut kx, mut cx) = (Mat::<f64>::zeros(m, cols), Mat::<f64>::zeros(m, cols));
        for c in 0..cols {
            let xc = x.col(c).try_as_col_major().expect("an owned matrix's column").as_slice();
            let kc = kx.col_mut(c).try_as_col_major_mut().expect("an owned matrix's column").as_slice_mut();
            for &(i, j, k, _) in &self.nz {
                kc[i] += k * xc[j];
            }
            let cc = cx.col_mut(c).try_as_col_major_mut().expect("an owned matrix's column").as_slice_mut();
            for &(i, j, _, d) in &self.nz {
                cc[i] += d * xc[j];
            }
            for (b, kt, ct) in &self.tires {
                let w: f64 = b.iter().zip(xc).map(|(b, x)| b * x).sum();
                let kc = kx.col_mut(c).try_as_col_major_mut().expect("an owned matrix's column").as_slice_mut();
                for (y, b) in kc.iter_mut().zip(b) {
                    *y += kt * w * b;
                }
                if *ct != 0.0 {
                    let cc = cx.col_mut(c).try_as_col_major_mut().expect("an owned matrix's column").as_slice_mut();
                    for (y, b) in cc.iter_mut().zip(b) {
                        *y += ct * w * b;
                    }
                }
            }
        }
        (kx, cx)
    }
}

/// `v / |v|` in place; false (v left as it was) when `|v|` is zero or not finite.
fn normalise(v: &mut [c64]) -> bool {
    let n = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    if !(n.is_finite() && n > 0.0) {
        return false;
    }
    v.iter_mut().for_each(|x| *x /= n);
    true
}

/// The eigenpairs kept from `all` (the 2m eigenvalues) with their
/// eigenvectors `v` of the quadratic problem, from `vector(index in all, λ,
/// v)`; since C and K are symmetric, each left eigenvector follows in closed
/// form, `l = [(λ + C) v; v]`, so that `V⁻¹` needs no inversion. None when
/// eigenvalues nearly coincide or any check on accuracy fails: the residual
/// `|(λ² + λ C + K) v|`, the normalisation `lᵀ r`, and the expansion of an
/// arbitrary state.
#[inline(never)]
pub(crate) fn assemble(
    all: &[c64],
    (kf, cf, products): (&[f64], &[f64], Option<&Products>),
    m: usize,
    vector: impl FnMut(usize, c64, &mut [c64]) -> bool,
) -> Option<Spectral> {
    // Compiled with AVX2 where the CPU has it, `vector` inlined (as
    // `linalg::real_eigenvalues`): the same operations, so the same bits.
    #[cfg(target_arch = "x86_64")]
    if let Some(s) = crate::simd::avx2() {
        return s.vectorize(Assemble { all, kf, cf, products, m, vector });
    }
    assemble_with(all, (kf, cf, products), m, vector)
}

/// [`assemble`]'s call, run by `V3::vectorize`.
#[cfg(target_arch = "x86_64")]
struct Assemble<'a, F> {
    all: &'a [c64],
    kf: &'a [f64],
    cf: &'a [f64],
    products: Option<&'a Products>,
    m: usize,
    vector: F,
}

#[cfg(target_arch = "x86_64")]
impl<F: FnMut(usize, c64, &mut [c64]) -> bool> pulp::NullaryFnOnce for Assemble<'_, F> {
    type Output = Option<Spectral>;
    #[inline(always)]
    fn call(self) -> Self::Output {
        assemble_with(self.all, (self.kf, self.cf, self.products), self.m, self.vector)
    }
}

#[inline(always)]
fn assemble_with(
    all: &[c64],
    (kf, cf, products): (&[f64], &[f64], Option<&Products>),
    m: usize,
    mut vector: impl FnMut(usize, c64, &mut [c64]) -> bool,
) -> Option<Spectral> {
    let (keep, fac) = classify(all)?;
    let h = keep.len();
    for x in 0..h {
        for y in 0..x {
            let (p, q) = (all[keep[x]], all[keep[y]]);
            if (p - q).norm_sqr() <= 1e-12 * p.norm_sqr().max(q.norm_sqr()) {
                return None;
            }
        }
    }
    let norm = |a: &[f64]| a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (knorm, cnorm) = (norm(kf), norm(cf));
    let lam: Vec<c64> =
        keep.iter().map(|&j| if fac_is_real(all[j]) { c64::new(all[j].re, 0.0) } else { all[j] }).collect();
    let zero = c64::new(0.0, 0.0);
    // Filled column by column in storage order (not zeroed first: the
    // memset was ~1 % of a fresh scenario).
    let mut v_half = Vec::with_capacity(2 * m * h);
    let mut vinv_half = Vec::with_capacity(h * 2 * m);
    let mut v = vec![zero; m];
    let mut cv = vec![zero; m];
    // A wide system (the space model) forms all its vectors first and
    // their products with K_F and C_F as two real matrix products (faer's
    // GEMM, sequential: this runs inside the sweep's pool), [Re V | Im V]:
    // the same checks, ~6× faster than a matrix-vector product per pair,
    // which was the largest part of a lift-off configuration.
    let wide = m > QUADRATIC_MAX;
    let (mut vall, mut kvm, mut cvm) = (Vec::new(), Mat::<f64>::zeros(0, 0), Mat::<f64>::zeros(0, 0));
    if wide {
        vall = vec![zero; m * h];
        for (c, &l) in lam.iter().enumerate() {
            if !vector(keep[c], l, &mut vall[c * m..(c + 1) * m]) {
                return None;
            }
        }
        let vr =
            Mat::<f64>::from_fn(m, 2 * h, |i, j| if j < h { vall[j * m + i].re } else { vall[(j - h) * m + i].im });
        if let Some(p) = products.filter(|p| p.m == m) {
            (kvm, cvm) = p.apply(&vr);
        } else {
            let km = Mat::<f64>::from_fn(m, m, |i, j| kf[i * m + j]);
            let cm = Mat::<f64>::from_fn(m, m, |i, j| cf[i * m + j]);
            kvm = Mat::<f64>::zeros(m, 2 * h);
            cvm = Mat::<f64>::zeros(m, 2 * h);
            faer::linalg::matmul::matmul(&mut kvm, faer::Accum::Replace, &km, &vr, 1.0, faer::Par::Seq);
            faer::linalg::matmul::matmul(&mut cvm, faer::Accum::Replace, &cm, &vr, 1.0, faer::Par::Seq);
        }
    }
    for (c, &l) in lam.iter().enumerate() {
        let mut res = 0.0;
        if wide {
            v.copy_from_slice(&vall[c * m..(c + 1) * m]);
            for r in 0..m {
                let kv = c64::new(kvm[(r, c)], kvm[(r, h + c)]);
                let cr = c64::new(cvm[(r, c)], cvm[(r, h + c)]);
                cv[r] = cr;
                res += (kv + l * cr + l * l * v[r]).norm_sqr();
            }
        } else {
            if !vector(keep[c], l, &mut v) {
                return None;
            }
            for (r, (kr, cr_row)) in kf.chunks_exact(m).zip(cf.chunks_exact(m)).enumerate() {
                let mut kv = zero;
                let mut cr = zero;
                for ((x, &a), &b) in v.iter().zip(kr).zip(cr_row) {
                    kv += x * a;
                    cr += x * b;
                }
                cv[r] = cr;
                res += (kv + l * cr + l * l * v[r]).norm_sqr();
            }
        }
        let res = f64::sqrt(res);
        if res.is_nan() || res > 1e-10 * (l.norm_sqr() + modulus(l) * cnorm + knorm) {
            return None;
        }
        // lᵀ r = vᵀ(λ + C)v + λ vᵀv (transposes, not conjugates).
        let mut vtv = zero;
        let mut vcv = zero;
        for i in 0..m {
            vtv += v[i] * v[i];
            vcv += v[i] * cv[i];
        }
        let denom = l * vtv * 2.0 + vcv;
        if modulus(denom).is_nan() || modulus(denom) <= 1e-8 * (2.0 * modulus(l) + cnorm) {
            return None;
        }
        // Column c of V and row c of V⁻¹: [v; λ v] and [(λ v + C v); v] / denom.
        v_half.extend_from_slice(&v);
        v_half.extend(v.iter().map(|x| l * x));
        vinv_half.extend(v.iter().zip(&cv).map(|(x, cx)| (l * x + cx) / denom));
        vinv_half.extend(v.iter().map(|x| x / denom));
    }
    // The expansion must reproduce an arbitrary state: Σ fac Re(r (l·y)) = y.
    // A wide system (the space model) is checked in the balanced
    // coordinates of `ModalSystem::eigenpairs` (velocity i scaled by
    // d_i = √K_F,ii), each component against its own scale: in the physical
    // ones its velocities span the deck's frequency range (some 10³), and a
    // correct basis reproduces a state of unit velocities only to ~5e-9
    // (measured on the 20 m T-beam deck; 1e-11 balanced, as the full
    // eigensolve). A narrow one keeps the physical test.
    let d: Vec<f64> =
        (0..2 * m).map(|i| if i < m || m <= QUADRATIC_MAX { 1.0 } else { kf[(i - m) * (m + 1)].sqrt() }).collect();
    let y: Vec<f64> = (0..2 * m).map(|i| (1.0 + ((i * 7) % 5) as f64 * 0.3) * d[i]).collect();
    let mut back = vec![0.0; 2 * m];
    for ((row, col), f) in vinv_half.chunks_exact(2 * m).zip(v_half.chunks_exact(2 * m)).zip(&fac) {
        let coef: c64 = row.iter().zip(&y).map(|(a, b)| a * b).sum();
        for (b, x) in back.iter_mut().zip(col) {
            *b += f * (x * coef).re;
        }
    }
    let err = back.iter().zip(&y).zip(&d).map(|((b, y), d)| (b - y).abs() / d).fold(0.0, f64::max);
    let ymax = y.iter().zip(&d).fold(0.0f64, |a, (b, d)| a.max((b / d).abs()));
    (err <= 1e-9 * ymax).then_some((lam, fac, v_half, vinv_half))
}

/// The robust path: faer's full eigendecomposition and an explicit inverse.
#[inline(never)]
fn full_eigen(a: &Mat<f64>, m: usize, dscale: &dyn Fn(usize) -> f64, mask: ContactSet) -> Result<Spectral, SolveError> {
    let eig_err = |why: String| SolveError::Eigen { mask, why };
    let eig = a.eigen().map_err(|e| eig_err(format!("{e:?}")))?;
    let u = eig.U();
    let sv = eig.S();
    let all: Vec<c64> = sv.column_vector().iter().copied().collect();
    let (keep, fac) = classify(&all).ok_or_else(|| eig_err("eigenvalues do not pair as conjugates".into()))?;
    // Each kept eigenpair must satisfy A u = λ u to working accuracy (a cheap
    // guard against a silently inaccurate eigensolver; see the note above).
    let anorm = (0..2 * m).map(|i| (0..2 * m).map(|k| a[(i, k)].powi(2)).sum::<f64>()).sum::<f64>().sqrt();
    for &j in &keep {
        let mut res = 0.0f64;
        let mut un = 0.0f64;
        for i in 0..2 * m {
            let mut acc = -all[j] * u[(i, j)];
            for k in 0..2 * m {
                acc += u[(k, j)] * a[(i, k)];
            }
            res += acc.norm_sqr();
            un += u[(i, j)].norm_sqr();
        }
        if res.sqrt() > 1e-9 * anorm * un.sqrt() {
            return Err(eig_err(format!(
                "inaccurate eigenpair λ = {} (residual {:.1e})",
                all[j],
                res.sqrt() / (anorm * un.sqrt())
            )));
        }
    }
    let lu = u.partial_piv_lu();
    let vinv = lu.inverse();
    // Conditioning check: V⁻¹ V must be the identity to working accuracy.
    let prod = &vinv * u;
    let mut err = 0.0f64;
    for i in 0..2 * m {
        for j in 0..2 * m {
            let e = prod[(i, j)] - if i == j { c64::new(1.0, 0.0) } else { c64::new(0.0, 0.0) };
            err = err.max(modulus(e));
        }
    }
    if err.is_nan() || err >= 1e-6 {
        return Err(eig_err(format!(
            "eigenvectors nearly dependent (|V⁻¹V - I| = {err:.1e}): a mode is close to critical damping"
        )));
    }
    let h = keep.len();
    let lam: Vec<c64> =
        keep.iter().map(|&j| if fac_is_real(all[j]) { c64::new(all[j].re, 0.0) } else { all[j] }).collect();
    let mut v_half = vec![c64::new(0.0, 0.0); 2 * m * h];
    let mut vinv_half = vec![c64::new(0.0, 0.0); h * 2 * m];
    for (c, &j) in keep.iter().enumerate() {
        for i in 0..2 * m {
            v_half[c * 2 * m + i] = u[(i, j)] * dscale(i);
            vinv_half[c * 2 * m + i] = vinv[(j, i)] / dscale(i);
        }
    }
    clear_avx_state();
    Ok((lam, fac, v_half, vinv_half))
}

pub use crate::linalg::clear_avx_state;

/// `x^d` by repeated squaring, the same products in the same order as
/// `f64::powi` (compiler-builtins' `__powidf2`), but inlined: the call was measurable in a sweep.
#[inline]
fn ipow(mut x: f64, mut d: u32) -> f64 {
    let mut r = 1.0;
    loop {
        if d & 1 != 0 {
            r *= x;
        }
        d >>= 1;
        if d == 0 {
            return r;
        }
        x *= x;
    }
}

fn fac_is_real(l: c64) -> bool {
    l.im.abs() <= 1e-12 * modulus(l)
}

/// Bound on how far a closed-form output strays from its chord on an interval
/// of width `w`: split the modes (by |λ|) into slow ones, bounded through
/// their curvature (`w²/8 Σ |w_j| |λ_j|² |z_j|`), and fast ones, bounded by
/// their amplitude (twice `Σ |w_j| |z_j|`), at the split that gives the least.
#[derive(Debug, Clone, Default)]
pub struct Slack {
    fast: Vec<f64>,
    slow: Vec<f64>,
    poly: f64,
    /// Below this `w²/8` every mode is best bounded by its curvature (the
    /// last split wins), so [`Self::at`] skips the search: the deep nodes of
    /// a branch and bound, most of its calls. Set with a margin of 1e-9 below
    /// the crossing, so the shortcut returns the very value the search would.
    all_slow: f64,
}

impl Slack {
    /// The bound for width `w`, s.
    #[inline]
    pub fn at(&self, w: f64) -> f64 {
        let c2 = w * w / 8.0;
        if c2 <= self.all_slow {
            let h = self.fast.len() - 1;
            return (2.0 * self.fast[h] + c2 * self.slow[h]) + c2 * self.poly;
        }
        let mut best = f64::INFINITY;
        for k in 0..self.fast.len() {
            best = best.min(2.0 * self.fast[k] + c2 * self.slow[k]);
        }
        best + c2 * self.poly
    }
}

/// The closed-form response of one configuration from one initial state.
#[derive(Debug, Clone, Default)]
pub struct Segment {
    x0: Vec<f64>,
    c: Vec<c64>,
    er0: Vec<f64>,
    er1: Vec<f64>,
    /// Kept eigenvalues.
    pub lam: Vec<c64>,
    /// Number of kept eigenvalues.
    pub h: usize,
    /// Number of outputs.
    pub n_out: usize,
    /// Weights `w_{q,j}` (n_out × h).
    pub w: Vec<c64>,
    /// `w λ` and `w λ²`: the weights of the first and second derivatives
    /// (the branch and bound's concavity tests and the polish evaluate them
    /// at every node; multiplying by λ there cost a fifth of a sweep).
    w1: Vec<c64>,
    w2: Vec<c64>,
    /// Their moduli.
    pub wabs: Vec<f64>,
    /// Moduli of the eigenvalues.
    pub labs: Vec<f64>,
    /// Eigenvalue indices by increasing modulus.
    pub order: Vec<usize>,
    /// The moduli in that order (`labs[order[k]]`).
    lsort: Vec<f64>,
    /// Whether `order` is the identity (the modes are in |λ| order).
    ordered: bool,
    /// Rigid-body polynomial `[p0, p1, p2]` per output.
    pub poly: Vec<[f64; 3]>,
    /// Constant (static) part per output.
    pub konst: Vec<f64>,
    /// On the roll-off arc ([`ModalSystem::start_arc`]): polynomial
    /// coefficients per output (0 elsewhere), the output's part that the
    /// exponentials do not carry, `hp[q·arc_terms + k]` of `τ^k`; the
    /// segment's longest length, s; the modes' polynomials `mp` (h × terms)
    /// and the rigid-body modes' `rp` (r × terms) for the state.
    pub arc_terms: usize,
    pub arc_len: f64,
    hp: Vec<f64>,
    /// [`Segment::arc_bound`]s of orders 2, 3, 4 per output.
    hb: Vec<f64>,
    mp: Vec<c64>,
    mp_re: Vec<f64>,
    mp_im: Vec<f64>,
    /// Number of coefficients of each mode's polynomial that can be nonzero.
    mlen: Vec<usize>,
    rp: Vec<f64>,
}

/// `Σ_k |c_k| k!/(k − order)! len^(k − order)`: a bound on the `order`-th
/// derivative of `Σ_k c_k τ^k` over `0 ≤ τ ≤ len`.
fn poly_bound(c: &[f64], order: usize, len: f64) -> f64 {
    let mut acc = 0.0;
    for k in (order..c.len()).rev() {
        acc = acc * len + falling(k, order) * c[k].abs();
    }
    acc
}

/// The falling factorial `k (k − 1) ⋯ (k − d + 1)` (1 for d = 0), from a
/// table for the polynomials of an arc segment.
#[inline]
fn falling(k: usize, d: usize) -> f64 {
    FALLING[d][k]
}

/// [`falling`] for d ≤ 4 and k < [`ARC_TERMS`].
const FALLING: [[f64; ARC_TERMS]; 5] = {
    let mut t = [[0.0; ARC_TERMS]; 5];
    let mut d = 0;
    while d < 5 {
        let mut k = 0;
        while k < ARC_TERMS {
            let mut f = 1.0;
            let mut i = 0;
            while i < d {
                f *= if k >= i { (k - i) as f64 } else { 0.0 };
                i += 1;
            }
            t[d][k] = f;
            k += 1;
        }
        d += 1;
    }
    t
};

/// `Σ_k c_k τ^k` (complex coefficients), by Horner's rule.
fn horner_c(c: &[c64], tau: f64) -> c64 {
    c.iter().rev().fold(c64::new(0.0, 0.0), |acc, x| acc * tau + x)
}

/// The `d`-th derivative at `tau` of `Σ_k c_k τ^k`, by Horner's rule.
fn horner_d(c: &[f64], d: u32, tau: f64) -> f64 {
    if d == 0 {
        return c.iter().rev().fold(0.0, |acc, x| acc * tau + x);
    }
    let d = d as usize;
    let mut acc = 0.0;
    for k in (d..c.len()).rev() {
        let f = if d < 5 && k < ARC_TERMS { falling(k, d) } else { (0..d).map(|i| (k - i) as f64).product() };
        acc = acc * tau + f * c[k];
    }
    acc
}

impl Segment {
    /// Fills `z` with `e^{λ_j τ}`.
    pub fn exps(&self, tau: f64, z: &mut Vec<c64>) {
        z.clear();
        z.resize(self.lam.len(), c64::new(0.0, 0.0));
        self.exps_into(tau, z);
    }

    /// Writes `e^{λ_j τ}` into `z` (of length at least h).
    pub fn exps_into(&self, tau: f64, z: &mut [c64]) {
        crate::cexp::cexp_all(&self.lam, tau, z);
    }

    /// The `d`-th time derivative at `tau` of output `q`'s static and
    /// rigid-body part (the constant and the polynomial).
    #[inline]
    fn poly_part(&self, q: usize, d: u32, tau: f64) -> f64 {
        let [p0, p1, p2] = self.poly[q];
        let rigid = match d {
            0 => self.konst[q] + p0 + tau * (p1 + tau * p2),
            1 => p1 + 2.0 * p2 * tau,
            2 => 2.0 * p2,
            _ => 0.0, // the rigid-body part is quadratic in τ
        };
        if self.arc_terms == 0 {
            rigid
        } else {
            rigid + horner_d(&self.hp[q * self.arc_terms..(q + 1) * self.arc_terms], d, tau)
        }
    }

    /// Bound on `|P^{(order)}(τ)|` (order 2 to 4) of output `q`'s arc
    /// polynomial over the segment `0 ≤ τ ≤ arc_len` (0 off the arc).
    #[inline]
    pub fn arc_bound(&self, q: usize, order: u32) -> f64 {
        if self.arc_terms == 0 {
            return 0.0;
        }
        self.hb[q * 3 + order as usize - 2]
    }

    /// Bound on the second derivative of output `q`'s `d`-th derivative's
    /// polynomial part over the segment (the curvature term of the chord
    /// bound): `2|p2|` of the rigid-body part for d = 0, plus the arc's.
    #[inline]
    pub fn poly_curv(&self, q: usize, d: u32) -> f64 {
        let rigid = if d == 0 { 2.0 * self.poly[q][2].abs() } else { 0.0 };
        if self.arc_terms == 0 {
            rigid
        } else {
            rigid + self.arc_bound(q, d + 2)
        }
    }

    /// The size of output `q`'s arc polynomial's `d`-th derivative at τ = 0 (0 off the arc).
    pub fn arc_scale(&self, q: usize, d: u32) -> f64 {
        if self.arc_terms == 0 {
            return 0.0;
        }
        horner_d(&self.hp[q * self.arc_terms..(q + 1) * self.arc_terms], d, 0.0).abs()
    }

    /// The `d`-th time derivative of output `q` at `tau`, with `z = e^{λ τ}`.
    #[inline]
    pub fn eval(&self, q: usize, d: u32, tau: f64, z: &[c64]) -> f64 {
        let w = &self.w[q * self.h..(q + 1) * self.h];
        let mut s = self.poly_part(q, d, tau);
        match d {
            0..=2 if self.h >= WIDE => {
                // Four partial sums (vectorised): a large system's sums
                // dominate its solve. Below WIDE terms the one running sum
                // is kept, so the single-girder results stay bit for bit.
                let wd = match d {
                    0 => w,
                    1 => &self.w1[q * self.h..(q + 1) * self.h],
                    _ => &self.w2[q * self.h..(q + 1) * self.h],
                };
                s += simd::dot_re4(wd, &z[..self.h]);
            }
            0 => s = simd::dot_re_seq(s, w, z),
            1 | 2 => {
                let wd = if d == 1 { &self.w1 } else { &self.w2 };
                s = simd::dot_re_seq(s, &wd[q * self.h..(q + 1) * self.h], z);
            }
            _ => {
                for ((a, b), l) in w.iter().zip(&z[..self.h]).zip(&self.lam) {
                    let mut t = a * b;
                    for _ in 0..d {
                        t *= l;
                    }
                    s += t.re;
                }
            }
        }
        s
    }

    /// The first and second time derivatives of output `q` at `tau`, with
    /// `z = e^{λ τ}`: [`Self::eval`] with d = 1 and 2 (the same sums, so the
    /// same values to the bit) in one pass over `z`.
    #[inline]
    pub fn eval12(&self, q: usize, tau: f64, z: &[c64]) -> (f64, f64) {
        let (s1, s2) = (self.poly_part(q, 1, tau), self.poly_part(q, 2, tau));
        let (w1, w2) = (&self.w1[q * self.h..(q + 1) * self.h], &self.w2[q * self.h..(q + 1) * self.h]);
        if self.h >= WIDE {
            let (a, b) = simd::dot_re4_2(w1, w2, &z[..self.h]);
            (s1 + a, s2 + b)
        } else {
            simd::dot_re_seq2(s1, s2, w1, w2, z)
        }
    }

    /// Bound on `|Q^{(d)}(τ) - (static + polynomial)|` for all τ ≥ `tau`, given `|z_j(tau)|` in `za`.
    pub fn envelope(&self, q: usize, d: u32, za: &[f64]) -> f64 {
        let w = &self.wabs[q * self.h..(q + 1) * self.h];
        let mut s = 0.0;
        for ((w, l), a) in w.iter().zip(&self.labs).zip(&za[..self.h]) {
            s += w * ipow(*l, d) * a;
        }
        s
    }

    /// [`Self::envelope`] at `|z_j| = 1` (τ = 0), without a buffer of ones.
    pub fn envelope_unit(&self, q: usize, d: u32) -> f64 {
        let w = &self.wabs[q * self.h..(q + 1) * self.h];
        let mut s = 0.0;
        for j in 0..self.h {
            s += w[j] * ipow(self.labs[j], d) * 1.0;
        }
        s
    }

    /// How far the `d`-th derivative of output `q` can stray, on an interval
    /// of width `width` starting at a τ where `|z_j| = za[j]`, from the chord
    /// through its end values (see [`Slack`]); `buf` is scratch space.
    pub fn slack(&self, q: usize, d: u32, za: &[f64], width: f64, buf: &mut Vec<f64>) -> f64 {
        // The same sums, in the same order, as `slack_table_into(q, d, za, ..)` then `at(width)`,
        // in a caller's buffer: this runs for every grid step and event.
        // buf = [fast (h + 1) | amp_k |λ_k|² (h)], each amplitude formed once.
        let h = self.order.len();
        self.sorted_amps(q, d, za, buf);
        let (fast, curv) = buf.split_at_mut(h + 1);
        for k in (0..h).rev() {
            fast[k] += fast[k + 1];
        }
        let c2 = width * width / 8.0;
        let mut slow = 0.0;
        let mut best = f64::INFINITY;
        for k in 0..h {
            best = best.min(2.0 * fast[k] + c2 * slow);
            slow += curv[k];
        }
        best = best.min(2.0 * fast[h] + c2 * slow);
        best + c2 * self.poly_curv(q, d)
    }

    /// `buf = [amp_0 .. amp_{h-1}, 0, amp_0 |λ_0|², ..]` in |λ| order, with
    /// `amp_k = |w_{q,j}| |z_j| |λ_j|^d` for `j = order[k]`: the terms of
    /// [`Self::slack`] and [`Self::slack_table_into`].
    #[inline]
    fn sorted_amps(&self, q: usize, d: u32, za: &[f64], buf: &mut Vec<f64>) {
        let w = &self.wabs[q * self.h..(q + 1) * self.h];
        let h = self.order.len();
        // Every element but amp[h] is written below.
        buf.resize(2 * h + 1, 0.0);
        buf[h] = 0.0;
        let (amp, curv) = buf.split_at_mut(h + 1);
        if self.ordered {
            // The modes are in |λ| order (a wide system): plain loops.
            let (amp, curv) = (&mut amp[..h], &mut curv[..h]);
            if d == 0 {
                for (((a, c), (&w, &z)), &l) in
                    amp.iter_mut().zip(curv.iter_mut()).zip(w.iter().zip(za)).zip(&self.lsort)
                {
                    *a = w * z;
                    *c = *a * l * l;
                }
            } else {
                for (((a, c), (&w, &z)), &l) in
                    amp.iter_mut().zip(curv.iter_mut()).zip(w.iter().zip(za)).zip(&self.lsort)
                {
                    *a = w * z * ipow(l, d);
                    *c = *a * l * l;
                }
            }
            return;
        }
        for (k, (&j, &l)) in self.order.iter().zip(&self.lsort).enumerate() {
            let a = if d == 0 { w[j] * za[j] } else { w[j] * za[j] * ipow(l, d) };
            amp[k] = a;
            curv[k] = a * l * l;
        }
    }

    /// The [`Slack`] bound of the `d`-th derivative of output `q` from a τ
    /// where `|z_j| = za[j]`, into `out` (its storage reused).
    pub fn slack_table_into(&self, q: usize, d: u32, za: &[f64], out: &mut Slack) {
        // fast[k] = Σ_{i ≥ k} amp_i, slow[k] = Σ_{i < k} amp_i |λ_i|², in |λ| order.
        let h = self.order.len();
        self.sorted_amps(q, d, za, &mut out.fast);
        let (fast, slow) = (&mut out.fast, &mut out.slow);
        slow.clear();
        slow.resize(h + 1, 0.0);
        for k in 0..h {
            slow[k + 1] = slow[k] + fast[h + 1 + k];
        }
        fast.truncate(h + 1);
        for k in (0..h).rev() {
            fast[k] += fast[k + 1];
        }
        out.poly = self.poly_curv(q, d);
        // Split k beats the last one while 2 fast[k] + c2 slow[k] < c2 slow[h].
        out.all_slow = simd::min_ratio(&fast[..h], slow) * (1.0 - 1e-9);
        if out.all_slow.is_nan() || out.all_slow < 0.0 {
            out.all_slow = 0.0;
        }
    }

    /// Whether the response has a rigid-body (polynomial) part for output `q`.
    pub fn has_poly(&self, q: usize) -> bool {
        let p = self.poly[q];
        p[1] != 0.0 || p[2] != 0.0 || self.arc_terms > 0
    }
}
