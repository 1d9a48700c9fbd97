//! Model assembly: from a [`Scenario`] to the matrices of the coupled
//! girder–vehicle system (MODEL.md sections 3–5) and the affine output
//! functionals of section 7.
//!
//! Unknowns `u = [q_1..q_N, z_b, theta, z_1..z_K]` (displacements positive
//! downward, from the unstressed reference state). In every contact
//! configuration the system is linear and time invariant,
//! `M u'' + C u' + K u = F`; a configuration is a bit mask of the tires in
//! contact (bit k: axle k+1).

pub mod distribution;

use crate::error::SolveError;
use crate::scenario::{Axle, ContactLaw, MomentMethod, Scenario};
use std::f64::consts::PI;

/// Index of each recovered output in [`Outputs`].
pub mod out {
    /// Deflection at the studied section, m.
    pub const DEFLECTION: usize = 0;
    /// Bending moment at the studied section, N·m (sagging positive).
    pub const MOMENT: usize = 1;
    /// Band-limited acceleration at the studied section, m/s².
    pub const ACCEL: usize = 2;
    /// First tire force, N (then one per axle).
    pub const TIRE0: usize = 3;
}

/// An affine functional `row · [u; v] + constant` of the state.
#[derive(Debug, Clone, PartialEq)]
pub struct Affine {
    /// Coefficients on `[u; v]` (length `2 n`).
    pub row: Vec<f64>,
    /// Constant term.
    pub constant: f64,
}

impl Affine {
    /// Evaluates the functional on displacements `u` and velocities `v`.
    pub fn eval(&self, u: &[f64], v: &[f64]) -> f64 {
        let n = u.len();
        let mut s = self.constant;
        for j in 0..n {
            s += self.row[j] * u[j] + self.row[n + j] * v[j];
        }
        s
    }
}

/// The outputs of one contact configuration: deflection, moment,
/// acceleration, then K tire forces, K tire penetrations (m) and K tire
/// force laws `kt δ + ct δ'` (N, whether the tire is in contact or not).
#[derive(Debug, Clone)]
pub struct Outputs {
    /// All functionals, indexed by [`out`] constants and [`Model::pen_index`].
    pub rows: Vec<Affine>,
}

/// The assembled coupled model of one scenario.
#[derive(Debug, Clone)]
pub struct Model {
    /// Number of girder modes N.
    pub n_modes: usize,
    /// Number of axles K.
    pub n_axles: usize,
    /// Number of unknowns N + 2 + K.
    pub ndof: usize,
    /// Span, m.
    pub span: f64,
    /// Girder EI, N·m².
    pub ei: f64,
    /// Girder mass per length, kg/m.
    pub mbar: f64,
    /// Transverse distribution coefficient of the studied girder.
    pub eta: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Empty-girder circular frequencies ω_n, rad/s.
    pub omega: Vec<f64>,
    /// Modal damping ratios ξ_n.
    pub xi: Vec<f64>,
    /// Diagonal of the mass matrix (generalised masses `mbar L / (2 eta)` for the modes).
    pub mass: Vec<f64>,
    /// Axle positions along the span, m (outside [0, L]: on rigid ground).
    pub axle_x: Vec<f64>,
    /// Axles.
    pub axles: Vec<Axle>,
    /// Mode shapes under each axle, `phi_axle[k][n]` (zero off the bridge).
    pub phi_axle: Vec<Vec<f64>>,
    /// Mode shapes at the studied section.
    pub phi_out: Vec<f64>,
    /// Bumped axles, 0-based.
    pub bumped: Vec<usize>,
    /// Obstacle height, m.
    pub height: f64,
    /// Moment recovery method.
    pub moment_method: MomentMethod,
    /// Contact law.
    pub contact: ContactLaw,
    /// Acceleration band limit, Hz.
    pub accel_cutoff_hz: f64,
    /// Neutral axis to bottom fibre, m.
    pub y_bottom: Option<f64>,
    /// Studied section, m.
    pub x_out: f64,
    k0: Vec<f64>,
    c0: Vec<f64>,
}

/// Static moment at `x` of a simply supported beam of span `l` under a unit load at `a`.
pub fn static_moment_influence(l: f64, x: f64, a: f64) -> f64 {
    if a <= 0.0 || a >= l {
        0.0
    } else if a <= x {
        a * (l - x) / l
    } else {
        x * (l - a) / l
    }
}

impl Model {
    /// Assembles the model of a validated scenario.
    pub fn new(sc: &Scenario) -> Self {
        let nm = sc.bridge.modes;
        let k_ax = sc.vehicle.axles.len();
        let n = nm + 2 + k_ax;
        let l = sc.bridge.span;
        let ei = sc.bridge.ei;
        let mbar = sc.bridge.mass_per_length;
        let eta = distribution::coefficient(&sc.deck, sc.bump.lateral, sc.vehicle.track);
        let omega: Vec<f64> = (1..=nm).map(|j| (j as f64 * PI / l).powi(2) * (ei / mbar).sqrt()).collect();
        let xi: Vec<f64> = omega.iter().map(|w| sc.bridge.damping.ratio(*w)).collect();
        let gen_mass = mbar * l / (2.0 * eta);
        let mut mass = vec![gen_mass; nm];
        mass.push(sc.vehicle.body_mass);
        mass.push(sc.vehicle.pitch_inertia);
        mass.extend(sc.vehicle.axles.iter().map(|a| a.mass));
        let axle_x = sc.axle_positions();
        let shape = |x: f64| -> Vec<f64> {
            (1..=nm).map(|j| if x <= 0.0 || x >= l { 0.0 } else { (j as f64 * PI * x / l).sin() }).collect()
        };
        let phi_axle: Vec<Vec<f64>> = axle_x.iter().map(|x| shape(*x)).collect();
        let phi_out = shape(sc.output.x);

        let mut k0 = vec![0.0; n * n];
        let mut c0 = vec![0.0; n * n];
        for j in 0..nm {
            k0[j * n + j] = omega[j] * omega[j] * gen_mass;
            c0[j * n + j] = 2.0 * xi[j] * omega[j] * gen_mass;
        }
        for (k, a) in sc.vehicle.axles.iter().enumerate() {
            // Suspension acts on y_k - z_k = z_b + a_k theta - z_k.
            let d = [(nm, 1.0), (nm + 1, a.offset), (nm + 2 + k, -1.0)];
            for &(r, dr) in &d {
                for &(c, dc) in &d {
                    k0[r * n + c] += a.suspension_stiffness * dr * dc;
                    c0[r * n + c] += a.suspension_damping * dr * dc;
                }
            }
        }
        Model {
            n_modes: nm,
            n_axles: k_ax,
            ndof: n,
            span: l,
            ei,
            mbar,
            eta,
            gravity: sc.solver.gravity,
            omega,
            xi,
            mass,
            axle_x,
            axles: sc.vehicle.axles.clone(),
            phi_axle,
            phi_out,
            bumped: sc.bump.axles.clone(),
            height: sc.bump.height,
            moment_method: sc.solver.moment,
            contact: sc.solver.contact,
            accel_cutoff_hz: sc.output.accel_cutoff_hz,
            y_bottom: sc.bridge.y_bottom,
            x_out: sc.output.x,
            k0,
            c0,
        }
    }

    /// Mask with every tire in contact.
    pub fn all_contact(&self) -> u32 {
        (1u32 << self.n_axles) - 1
    }

    /// Index of the penetration output of axle `k` in [`Outputs::rows`].
    pub fn pen_index(&self, k: usize) -> usize {
        out::TIRE0 + self.n_axles + k
    }

    /// Index of the force-law output `kt δ + ct δ'` of axle `k` in
    /// [`Outputs::rows`]: the tire force while in contact, and what decides
    /// when a free, still compressed tire carries load again (MODEL.md section 5).
    pub fn law_index(&self, k: usize) -> usize {
        out::TIRE0 + 2 * self.n_axles + k
    }

    /// The tire vector `b_k = [-phi(x_k); 0; 0; e_k]`: penetration = b_k · u + r_k.
    pub fn tire_vector(&self, k: usize) -> Vec<f64> {
        let n = self.ndof;
        let mut b = vec![0.0; n];
        for j in 0..self.n_modes {
            b[j] = -self.phi_axle[k][j];
        }
        b[self.n_modes + 2 + k] = 1.0;
        b
    }

    fn add_tires(&self, base: &[f64], mask: u32, coef: impl Fn(&Axle) -> f64) -> Vec<f64> {
        let n = self.ndof;
        let mut m = base.to_vec();
        for k in 0..self.n_axles {
            if mask & (1 << k) == 0 {
                continue;
            }
            let c = coef(&self.axles[k]);
            if c == 0.0 {
                continue;
            }
            let b = self.tire_vector(k);
            let nz: Vec<usize> = (0..n).filter(|&j| b[j] != 0.0).collect();
            for &r in &nz {
                for &cc in &nz {
                    m[r * n + cc] += c * b[r] * b[cc];
                }
            }
        }
        m
    }

    /// Stiffness matrix (row-major n × n) of contact configuration `mask`.
    pub fn stiffness(&self, mask: u32) -> Vec<f64> {
        self.add_tires(&self.k0, mask, |a| a.tire_stiffness)
    }

    /// Damping matrix (row-major n × n) of contact configuration `mask`.
    pub fn damping(&self, mask: u32) -> Vec<f64> {
        self.add_tires(&self.c0, mask, |a| a.tire_damping)
    }

    /// Load vector: gravity, plus the obstacle's `-kt r b_k` when `obstacle` is true.
    pub fn force(&self, obstacle: bool) -> Vec<f64> {
        let nm = self.n_modes;
        let mut f = vec![0.0; self.ndof];
        f[nm] = self.mass[nm] * self.gravity;
        for k in 0..self.n_axles {
            f[nm + 2 + k] = self.axles[k].mass * self.gravity;
        }
        if obstacle {
            for &k in &self.bumped {
                let b = self.tire_vector(k);
                let kt = self.axles[k].tire_stiffness;
                for j in 0..self.ndof {
                    f[j] -= kt * self.height * b[j];
                }
            }
        }
        f
    }

    /// Static displacements of configuration `mask` (all its stiffness must be positive definite).
    pub fn static_solution(&self, mask: u32, obstacle: bool) -> Result<Vec<f64>, SolveError> {
        let n = self.ndof;
        let k = self.stiffness(mask);
        let f = self.force(obstacle);
        let km = faer::Mat::<f64>::from_fn(n, n, |i, j| k[i * n + j]);
        let fm = faer::Mat::<f64>::from_fn(n, 1, |i, _| f[i]);
        let llt = km.llt(faer::Side::Lower).map_err(|_| SolveError::Singular { what: "static stiffness" })?;
        let x = faer::linalg::solvers::Solve::solve(&llt, &fm);
        let out: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
        crate::solver::lti::clear_avx_state();
        if out.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::Singular { what: "static stiffness" });
        }
        Ok(out)
    }

    /// First natural frequency of the empty girder, Hz.
    pub fn f1_bridge_hz(&self) -> f64 {
        self.omega[0] / (2.0 * PI)
    }

    /// Converts a moment to bottom-fibre strain (None without `y_bottom`).
    pub fn strain(&self, moment: f64) -> Option<f64> {
        self.y_bottom.map(|y| moment * y / self.ei)
    }

    /// The output functionals of configuration `mask` (obstacle gone, r = 0).
    pub fn outputs(&self, mask: u32) -> Outputs {
        let n = self.ndof;
        let nm = self.n_modes;
        let kmat = self.stiffness(mask);
        let cmat = self.damping(mask);
        let f = self.force(false);
        let zero = || Affine { row: vec![0.0; 2 * n], constant: 0.0 };
        // Modal acceleration q_j'' = (F_j - C_j·v - K_j·u) / M_j (F_j = 0 for girder modes).
        let accel_row = |j: usize| -> Affine {
            let mut a = zero();
            for c in 0..n {
                a.row[c] = -kmat[j * n + c] / self.mass[j];
                a.row[n + c] = -cmat[j * n + c] / self.mass[j];
            }
            a.constant = f[j] / self.mass[j];
            a
        };
        let mut rows = Vec::with_capacity(3 + 3 * self.n_axles);

        let mut defl = zero();
        defl.row[..nm].copy_from_slice(&self.phi_out);
        rows.push(defl);

        let tires: Vec<Affine> = (0..self.n_axles)
            .map(|k| {
                let mut t = zero();
                if mask & (1 << k) != 0 {
                    let b = self.tire_vector(k);
                    for j in 0..n {
                        t.row[j] = self.axles[k].tire_stiffness * b[j];
                        t.row[n + j] = self.axles[k].tire_damping * b[j];
                    }
                }
                t
            })
            .collect();

        let curv: Vec<f64> =
            (0..nm).map(|j| self.ei * ((j + 1) as f64 * PI / self.span).powi(2) * self.phi_out[j]).collect();
        let mut moment = zero();
        match self.moment_method {
            MomentMethod::Modal => moment.row[..nm].copy_from_slice(&curv),
            MomentMethod::ModeAcceleration => {
                for (k, t) in tires.iter().enumerate() {
                    let s = self.eta * static_moment_influence(self.span, self.x_out, self.axle_x[k]);
                    if s != 0.0 {
                        for c in 0..2 * n {
                            moment.row[c] += s * t.row[c];
                        }
                    }
                }
                for j in 0..nm {
                    let w2 = self.omega[j] * self.omega[j];
                    let a = accel_row(j);
                    let g = curv[j] / w2;
                    for c in 0..2 * n {
                        moment.row[c] -= g * a.row[c];
                    }
                    moment.constant -= g * a.constant;
                    moment.row[n + j] -= g * 2.0 * self.xi[j] * self.omega[j];
                }
            }
        }
        rows.push(moment);

        let mut acc = zero();
        for j in 0..nm {
            if self.omega[j] / (2.0 * PI) <= self.accel_cutoff_hz {
                let a = accel_row(j);
                for c in 0..2 * n {
                    acc.row[c] += self.phi_out[j] * a.row[c];
                }
                acc.constant += self.phi_out[j] * a.constant;
            }
        }
        rows.push(acc);
        rows.extend(tires);
        for k in 0..self.n_axles {
            let mut p = zero();
            p.row[..n].copy_from_slice(&self.tire_vector(k));
            rows.push(p);
        }
        for k in 0..self.n_axles {
            let mut law = zero();
            let b = self.tire_vector(k);
            for j in 0..n {
                law.row[j] = self.axles[k].tire_stiffness * b[j];
                law.row[n + j] = self.axles[k].tire_damping * b[j];
            }
            rows.push(law);
        }
        Outputs { rows }
    }

    /// Tire forces in a static state with the obstacle in place (Stage I), N.
    pub fn stage1_tire_forces(&self, u: &[f64]) -> Vec<f64> {
        (0..self.n_axles)
            .map(|k| {
                let b = self.tire_vector(k);
                let r = if self.bumped.contains(&k) { self.height } else { 0.0 };
                let d: f64 = b.iter().zip(u).map(|(x, y)| x * y).sum::<f64>() + r;
                self.axles[k].tire_stiffness * d
            })
            .collect()
    }

    /// Moment at the studied section in a static state under tire forces `t` and modal displacements `u`.
    pub fn static_moment(&self, u: &[f64], tire_forces: &[f64]) -> f64 {
        match self.moment_method {
            MomentMethod::Modal => (0..self.n_modes)
                .map(|j| self.ei * ((j + 1) as f64 * PI / self.span).powi(2) * self.phi_out[j] * u[j])
                .sum(),
            MomentMethod::ModeAcceleration => tire_forces
                .iter()
                .enumerate()
                .map(|(k, t)| self.eta * t * static_moment_influence(self.span, self.x_out, self.axle_x[k]))
                .sum(),
        }
    }

    /// Deflection at the studied section for modal displacements `u`, m.
    pub fn deflection(&self, u: &[f64]) -> f64 {
        (0..self.n_modes).map(|j| self.phi_out[j] * u[j]).sum()
    }

    /// Number of rigid-body modes of configuration `mask`: the body's bounce and
    /// pitch are held only by tires in contact (axle offsets are distinct).
    pub fn rigid_modes(&self, mask: u32) -> usize {
        2usize.saturating_sub(mask.count_ones() as usize)
    }

    /// Rigid-body displacement modes of configuration `mask` (columns, length n each):
    /// girder still, every suspension and contact tire unstressed.
    pub fn rigid_basis(&self, mask: u32) -> Vec<Vec<f64>> {
        let nm = self.n_modes;
        let n = self.ndof;
        let body_mode = |zb: f64, th: f64| -> Vec<f64> {
            let mut v = vec![0.0; n];
            v[nm] = zb;
            v[nm + 1] = th;
            for k in 0..self.n_axles {
                v[nm + 2 + k] = zb + self.axles[k].offset * th;
            }
            v
        };
        match mask.count_ones() {
            0 => vec![body_mode(1.0, 0.0), body_mode(0.0, 1.0)],
            1 => {
                let s = mask.trailing_zeros() as usize;
                // Pitch about the contact axle: z_b + a_s theta = 0.
                vec![body_mode(-self.axles[s].offset, 1.0)]
            }
            _ => vec![],
        }
    }
}
