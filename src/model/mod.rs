//! Model assembly: a bridge model ([`bridge`]) and a vehicle model
//! ([`vehicle`]) joined by the vehicle's tires into the coupled system of
//! docs/model.md, with the affine output functionals of docs/model.md#recovered.
//!
//! Unknowns `u = [q_1..q_N; vehicle DOFs]` (the bridge's modal coordinates,
//! then e.g. `z_b, θ, z_1..z_K` of the half-car; displacements positive
//! downward, from the unstressed reference state). In every contact
//! configuration the system is linear and time invariant,
//! `M u'' + C u' + K u = F`; a configuration is a [`ContactSet`] of the tires
//! in contact (bit k: tire k). A new bridge model implements
//! [`bridge::Bridge`], a new vehicle [`vehicle::Vehicle`]; nothing here
//! changes.

pub mod bridge;
pub mod deck;
pub mod vehicle;

/// The η methods, on the ground floor (the parser uses them too).
pub use crate::distribution;

pub use crate::contact_set::ContactSet;
use crate::error::SolveError;
use crate::scenario::{BridgeSpec, ContactLaw, MomentMethod, Scenario, VehicleSpec};
use bridge::{Bridge, SineGirder};
use std::f64::consts::PI;
use std::sync::Arc;
use vehicle::{FullCar, HalfCar, Tire, Vehicle};

/// A recovered output of the coupled model: one row of [`Outputs`]
/// (an affine functional of the state), named by what it measures.
/// Members are probed by rank (0: the studied `deck.girder`, see
/// [`bridge::Bridge::member`]); tires by their index in [`Model::tires`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Probe {
    /// Deflection of member rank `m` at the studied section, m.
    Deflection(usize),
    /// Bending moment of member rank `m` at the studied section, N·m (sagging positive).
    Moment(usize),
    /// Band-limited acceleration of member rank `m` at the studied section, m/s².
    Accel(usize),
    /// Force of tire `k`, N (0 while it is off the deck).
    TireForce(usize),
    /// Penetration of tire `k` into the deck (or ground), m, whether in contact or not.
    Penetration(usize),
    /// The force law `kt δ + ct δ'` of tire `k`, N, whether in contact or
    /// not: the tire force while in contact, and what decides when a free,
    /// still compressed tire carries load again (docs/model.md).
    ForceLaw(usize),
    /// Body roll, rad (a vehicle that rolls, [`vehicle::Vehicle::roll_dof`]).
    Roll,
}

/// Outputs per probed member (deflection, moment, acceleration).
const PER_MEMBER: usize = 3;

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

/// The outputs of one contact configuration: deflection, moment and
/// acceleration of every probed member (the studied one first), then the
/// tire forces, penetrations (m) and force laws `kt δ + ct δ'` (N, whether
/// the tire is in contact or not).
#[derive(Debug, Clone)]
pub struct Outputs {
    /// All functionals, in the order of [`Model::output`].
    pub rows: Vec<Affine>,
}

/// The assembled coupled model of one scenario: a bridge model and a
/// vehicle model joined by their tires.
#[derive(Debug, Clone)]
pub struct Model {
    /// The bridge as modal coordinates (the first [`Self::n_modes`] unknowns).
    pub bridge: Arc<dyn Bridge>,
    /// The vehicle (the remaining unknowns).
    pub vehicle: Arc<dyn Vehicle>,
    /// Number of bridge modal coordinates N.
    pub n_modes: usize,
    /// Number of tires.
    pub n_tires: usize,
    /// Number of unknowns (bridge plus vehicle).
    pub ndof: usize,
    /// Span, m.
    pub span: f64,
    /// Load share of the bridge model's coordinates (η of the single girder).
    pub eta: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Empty-bridge circular frequencies, rad/s.
    pub omega: Vec<f64>,
    /// Modal damping ratios.
    pub xi: Vec<f64>,
    /// Diagonal of the mass matrix (generalised masses, then the vehicle's).
    pub mass: Vec<f64>,
    /// Wheel points along the span, per tire, m (outside [0, L]: on rigid ground).
    pub axle_x: Vec<f64>,
    /// The tires.
    pub tires: Vec<Tire>,
    /// Tire vectors `b_k = [−φ(x_k, y_k); coupling_k]`, built once.
    b_tire: Vec<Vec<f64>>,
    /// Tires under the obstacle in Stage I, 0-based.
    pub bumped: Vec<usize>,
    /// How the obstacle releases the bumped tires.
    pub release: crate::scenario::Release,
    /// Moment recovery method.
    pub moment_method: MomentMethod,
    /// Contact law.
    pub contact: ContactLaw,
    /// Acceleration band limit, Hz.
    pub accel_cutoff_hz: f64,
    /// Neutral axis to bottom fibre, m.
    pub y_bottom: Option<f64>,
    k0: Vec<f64>,
    c0: Vec<f64>,
    /// Cholesky factor of the all-contact stiffness (Stage I and the final
    /// static state share it; independent of the obstacle height, so a
    /// height group factors it once).
    static_llt: std::sync::Arc<std::sync::OnceLock<Option<crate::linalg::SpdFactor>>>,
}

pub use bridge::static_moment_influence;

impl Model {
    /// Builds the model of a validated scenario from its spec types: the
    /// bridge of [`Scenario::bridge_model`] (the single girder of
    /// docs/model.md with its η, or the harmonic deck) and the vehicle of
    /// [`Scenario::vehicle_model`] (the half-car, or the 3-D truck). An
    /// error when an assumption of the physics does not hold.
    pub fn build(sc: &Scenario) -> Result<Self, SolveError> {
        let bridge: Arc<dyn Bridge> = match &sc.bridge_model {
            BridgeSpec::Girder(method) => {
                let eta = distribution::coefficient(
                    method,
                    &sc.deck.positions,
                    sc.deck.girder,
                    sc.bump.lateral,
                    sc.vehicle.track,
                );
                // The equivalent beam's mass is m̄ L / 2η (the parser refuses η ≤ 0 too, naming the key).
                if eta.is_nan() || eta <= 0.0 {
                    return Err(SolveError::Model {
                        what: format!("girder {} carries no share of the truck (η = {eta:.4})", sc.deck.girder + 1),
                    });
                }
                Arc::new(SineGirder::new(sc, eta))
            }
            BridgeSpec::Deck(_) => deck::HarmonicDeck::shared(sc)?,
        };
        let vehicle: Arc<dyn Vehicle> = match sc.vehicle_model {
            VehicleSpec::HalfCar => Arc::new(HalfCar::new(sc)),
            VehicleSpec::FullCar => Arc::new(FullCar::new(sc)?),
        };
        if sc.solver.moment == MomentMethod::ModeAcceleration {
            let points: Vec<(f64, f64)> = vehicle.tires().iter().map(|t| (t.x, t.y)).collect();
            bridge.prepare(&points)?;
        }
        Ok(Self::assemble(sc, bridge, vehicle))
    }

    /// Joins `bridge` and `vehicle` through the vehicle's tires (docs/model.md):
    /// `M = diag(bridge, vehicle)`, the suspension block, and per tire in
    /// contact `kt b bᵀ`, `ct b bᵀ` with `b = [−φ(x, y); coupling]`.
    pub fn assemble(sc: &Scenario, bridge: Arc<dyn Bridge>, vehicle: Arc<dyn Vehicle>) -> Self {
        let nm = bridge.n_modes();
        let nv = vehicle.n_dofs();
        let n = nm + nv;
        let omega = bridge.omega().to_vec();
        let xi = bridge.xi().to_vec();
        let mut mass = bridge.modal_mass().to_vec();
        mass.extend_from_slice(vehicle.mass());
        let tires = vehicle.tires().to_vec();
        let b_tire: Vec<Vec<f64>> = tires
            .iter()
            .map(|t| {
                let mut b = vec![0.0; n];
                for (j, phi) in bridge.shape_at(t.x, t.y).into_iter().enumerate() {
                    b[j] = -phi;
                }
                for &(i, c) in &t.coupling {
                    b[nm + i] = c;
                }
                b
            })
            .collect();
        let mut k0 = vec![0.0; n * n];
        let mut c0 = vec![0.0; n * n];
        for j in 0..nm {
            k0[j * n + j] = omega[j] * omega[j] * mass[j];
            c0[j * n + j] = 2.0 * xi[j] * omega[j] * mass[j];
        }
        let (kv, cv) = (vehicle.stiffness(), vehicle.damping());
        for r in 0..nv {
            for c in 0..nv {
                k0[(nm + r) * n + nm + c] = kv[r * nv + c];
                c0[(nm + r) * n + nm + c] = cv[r * nv + c];
            }
        }
        Model {
            n_modes: nm,
            n_tires: tires.len(),
            ndof: n,
            span: bridge.span(),
            eta: bridge.load_share(),
            gravity: sc.solver.gravity,
            omega,
            xi,
            mass,
            axle_x: tires.iter().map(|t| t.x).collect(),
            bumped: (0..tires.len()).filter(|&k| tires[k].bumped).collect(),
            release: sc.bump.release,
            tires,
            b_tire,
            moment_method: sc.solver.moment,
            contact: sc.solver.contact,
            accel_cutoff_hz: sc.output.accel_cutoff_hz,
            y_bottom: bridge.y_bottom(bridge.member(0)),
            bridge,
            vehicle,
            k0,
            c0,
            static_llt: Default::default(),
        }
    }

    /// Mask with every tire in contact.
    pub fn all_contact(&self) -> ContactSet {
        if self.n_tires >= 64 {
            ContactSet::MAX
        } else {
            (1 << self.n_tires) - 1
        }
    }

    /// Number of members probed at the studied section (rank 0: `deck.girder`).
    pub fn n_members(&self) -> usize {
        self.bridge.members()
    }

    /// Index of output `p` in [`Outputs::rows`]: each member's deflection,
    /// moment and acceleration by rank, then the tires' forces,
    /// penetrations and force laws, then the body roll.
    pub fn output(&self, p: Probe) -> usize {
        let tires = PER_MEMBER * self.n_members();
        match p {
            Probe::Deflection(m) => PER_MEMBER * m,
            Probe::Moment(m) => PER_MEMBER * m + 1,
            Probe::Accel(m) => PER_MEMBER * m + 2,
            Probe::TireForce(k) => tires + k,
            Probe::Penetration(k) => tires + self.n_tires + k,
            Probe::ForceLaw(k) => tires + 2 * self.n_tires + k,
            Probe::Roll => {
                debug_assert!(self.vehicle.roll_dof().is_some(), "body roll of a vehicle that cannot roll");
                tires + 3 * self.n_tires
            }
        }
    }

    /// The tire whose force output has index `q` (None for any other output).
    pub fn tire_of_output(&self, q: usize) -> Option<usize> {
        q.checked_sub(self.output(Probe::TireForce(0))).filter(|&k| k < self.n_tires)
    }

    /// Number of output functionals.
    pub fn n_outputs(&self) -> usize {
        PER_MEMBER * self.n_members() + 3 * self.n_tires + usize::from(self.vehicle.roll_dof().is_some())
    }

    /// The tire vector `b_k = [−φ(x_k, y_k); coupling_k]`: penetration = b_k · u + r_k.
    pub fn tire_vector(&self, k: usize) -> &[f64] {
        &self.b_tire[k]
    }

    fn add_tires(&self, base: &[f64], mask: ContactSet, coef: impl Fn(&Tire) -> f64) -> Vec<f64> {
        let n = self.ndof;
        let mut m = base.to_vec();
        for k in 0..self.n_tires {
            if mask & (1 << k) == 0 {
                continue;
            }
            let c = coef(&self.tires[k]);
            if c == 0.0 {
                continue;
            }
            let b = self.tire_vector(k);
            let nz: Vec<usize> = (0..n).filter(|&j| b[j] != 0.0).collect();
            for &r in &nz {
                // (c b_r) b_cc, as `c * b[r] * b[cc]` associates: the same bits.
                let (row, cr) = (&mut m[r * n..(r + 1) * n], c * b[r]);
                for &cc in &nz {
                    row[cc] += cr * b[cc];
                }
            }
        }
        m
    }

    /// The stiffness and damping matrices without any tire (row-major
    /// n × n): [`Self::stiffness`] and [`Self::damping`] of no contact,
    /// borrowed.
    pub(crate) fn tire_free(&self) -> (&[f64], &[f64]) {
        (&self.k0, &self.c0)
    }

    /// Stiffness matrix (row-major n × n) of contact configuration `mask`.
    pub fn stiffness(&self, mask: ContactSet) -> Vec<f64> {
        self.add_tires(&self.k0, mask, |t| t.stiffness)
    }

    /// Damping matrix (row-major n × n) of contact configuration `mask`.
    pub fn damping(&self, mask: ContactSet) -> Vec<f64> {
        self.add_tires(&self.c0, mask, |t| t.damping)
    }

    /// Load vector: gravity, plus the obstacle's `-kt h b_k` under every
    /// bumped tire for an obstacle of height `height` (m; 0: no obstacle).
    pub fn force(&self, height: f64) -> Vec<f64> {
        let nm = self.n_modes;
        let mut f = vec![0.0; self.ndof];
        for (i, g) in self.vehicle.gravity(self.gravity).into_iter().enumerate() {
            f[nm + i] = g;
        }
        // Height 0 adds exactly nothing (x − 0·b is x for every finite x here).
        if height != 0.0 {
            for &k in &self.bumped {
                let b = self.tire_vector(k);
                let kt = self.tires[k].stiffness;
                for j in 0..self.ndof {
                    f[j] -= kt * height * b[j];
                }
            }
        }
        f
    }

    /// Static displacements of configuration `mask` with an obstacle of
    /// height `height` (m; 0: none) under the bumped tires (all its
    /// stiffness must be positive definite).
    pub fn static_solution(&self, mask: ContactSet, height: f64) -> Result<Vec<f64>, SolveError> {
        let n = self.ndof;
        let factor = || crate::linalg::SpdFactor::new(&self.stiffness(mask), n);
        let fresh;
        let llt = if mask == self.all_contact() {
            self.static_llt.get_or_init(factor).as_ref()
        } else {
            fresh = factor();
            fresh.as_ref()
        };
        let llt = llt.ok_or(SolveError::Singular { what: "static stiffness" })?;
        let out = llt.solve(&self.force(height));
        if out.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::Singular { what: "static stiffness" });
        }
        Ok(out)
    }

    /// First natural frequency of the empty bridge, Hz.
    pub fn f1_bridge_hz(&self) -> f64 {
        self.omega[0] / (2.0 * PI)
    }

    /// Converts a moment to bottom-fibre strain (None without `y_bottom`).
    pub fn strain(&self, moment: f64) -> Option<f64> {
        self.y_bottom.map(|y| moment * y / self.bridge.flexural_rigidity(0))
    }

    /// The output functionals of configuration `mask` (obstacle gone, r = 0).
    pub fn outputs(&self, mask: ContactSet) -> Outputs {
        self.output_rows(mask, &self.force(0.0), None)
    }

    /// The generalised force `e_z z(t) + e_ż ż(t)` (N per m and per m/s of
    /// the support) that a roll-off arc's support `z(t)` under the bumped
    /// tires in contact (`mask`) adds to the DOFs: `(e_z, e_ż)`, each of
    /// length `ndof` (docs/model.md#roll-off).
    pub fn arc_forcing(&self, mask: ContactSet) -> (Vec<f64>, Vec<f64>) {
        let n = self.ndof;
        let (mut ez, mut ezd) = (vec![0.0; n], vec![0.0; n]);
        for &k in self.bumped.iter().filter(|&&k| mask & (1 << k) != 0) {
            let b = self.tire_vector(k);
            for j in 0..n {
                ez[j] -= self.tires[k].stiffness * b[j];
                ezd[j] -= self.tires[k].damping * b[j];
            }
        }
        (ez, ezd)
    }

    /// How each output row of configuration `mask` depends directly on the
    /// roll-off support: output `q` gains `d_z[q] z(t) + d_ż[q] ż(t)` on the
    /// arc (the bumped tires' penetration is `b·u + z`, their force law
    /// `kt δ + ct δ'`, and through the arc's force the bridge's modal
    /// accelerations): `(d_z, d_ż)`, one entry per output.
    pub fn arc_feedthrough(&self, mask: ContactSet) -> (Vec<f64>, Vec<f64>) {
        let (ez, ezd) = self.arc_forcing(mask);
        let dz = self.output_rows(mask, &ez, Some((1.0, 0.0))).rows.iter().map(|r| r.constant).collect();
        let dzd = self.output_rows(mask, &ezd, Some((0.0, 1.0))).rows.iter().map(|r| r.constant).collect();
        (dz, dzd)
    }

    /// The output rows of configuration `mask` under the generalised force
    /// `f`; `arc = Some((o, ȯ))` adds an offset `o` to the bumped tires'
    /// penetration and `ȯ` to its rate (with `f` the force the offset causes,
    /// the rows' constants are then the arc's feedthrough alone).
    fn output_rows(&self, mask: ContactSet, f: &[f64], arc: Option<(f64, f64)>) -> Outputs {
        let n = self.ndof;
        let nm = self.n_modes;
        let kmat = self.stiffness(mask);
        let cmat = self.damping(mask);
        let zero = || Affine { row: vec![0.0; 2 * n], constant: 0.0 };
        // Modal acceleration q_j'' = (F_j - C_j·v - K_j·u) / M_j (F_j = 0 for bridge modes).
        let accel_row = |j: usize| -> Affine {
            let mut a = zero();
            for c in 0..n {
                a.row[c] = -kmat[j * n + c] / self.mass[j];
                a.row[n + c] = -cmat[j * n + c] / self.mass[j];
            }
            a.constant = f[j] / self.mass[j];
            a
        };
        // Every member's moment and acceleration combine the same modal
        // accelerations: formed once (on the space model, 80 modes × 5
        // members rebuilt them 400 times per configuration).
        let accel: Vec<Affine> = (0..nm).map(accel_row).collect();
        let mut rows = Vec::with_capacity(self.n_outputs());
        let tires: Vec<Affine> = (0..self.n_tires)
            .map(|k| {
                let mut t = zero();
                if mask & (1 << k) != 0 {
                    let b = self.tire_vector(k);
                    for j in 0..n {
                        t.row[j] = self.tires[k].stiffness * b[j];
                        t.row[n + j] = self.tires[k].damping * b[j];
                    }
                    if let Some((o, od)) = arc.filter(|_| self.bumped.contains(&k)) {
                        t.constant = self.tires[k].stiffness * o + self.tires[k].damping * od;
                    }
                }
                t
            })
            .collect();
        for m in 0..self.n_members() {
            let phi_out = self.bridge.section_shape(m);
            let mut defl = zero();
            defl.row[..nm].copy_from_slice(phi_out);
            rows.push(defl);

            let curv = self.bridge.curvature(m);
            let mut moment = zero();
            match self.moment_method {
                MomentMethod::Modal => moment.row[..nm].copy_from_slice(curv),
                MomentMethod::ModeAcceleration => {
                    for (k, t) in tires.iter().enumerate() {
                        let s = self.bridge.static_moment_influence(m, self.tires[k].x, self.tires[k].y);
                        if s != 0.0 {
                            for c in 0..2 * n {
                                moment.row[c] += s * t.row[c];
                            }
                            if arc.is_some() {
                                moment.constant += s * t.constant;
                            }
                        }
                    }
                    for (j, a) in accel.iter().enumerate() {
                        let w2 = self.omega[j] * self.omega[j];
                        let g = curv[j] / w2;
                        // Zipped, so that it vectorises: the same products per element.
                        for (x, y) in moment.row.iter_mut().zip(&a.row) {
                            *x -= g * y;
                        }
                        moment.constant -= g * a.constant;
                        moment.row[n + j] -= g * 2.0 * self.xi[j] * self.omega[j];
                    }
                }
            }
            rows.push(moment);

            let mut acc = zero();
            for (j, a) in accel.iter().enumerate() {
                if self.omega[j] / (2.0 * PI) <= self.accel_cutoff_hz {
                    let p = phi_out[j];
                    for (x, y) in acc.row.iter_mut().zip(&a.row) {
                        *x += p * y;
                    }
                    acc.constant += phi_out[j] * a.constant;
                }
            }
            rows.push(acc);
        }
        rows.extend(tires);
        let offset = |k: usize| arc.filter(|_| self.bumped.contains(&k));
        for k in 0..self.n_tires {
            let mut p = zero();
            p.row[..n].copy_from_slice(self.tire_vector(k));
            if let Some((o, _)) = offset(k) {
                p.constant = o;
            }
            rows.push(p);
        }
        for k in 0..self.n_tires {
            let mut law = zero();
            let b = self.tire_vector(k);
            for j in 0..n {
                law.row[j] = self.tires[k].stiffness * b[j];
                law.row[n + j] = self.tires[k].damping * b[j];
            }
            if let Some((o, od)) = offset(k) {
                law.constant = self.tires[k].stiffness * o + self.tires[k].damping * od;
            }
            rows.push(law);
        }
        if let Some(r) = self.vehicle.roll_dof() {
            let mut roll = zero();
            roll.row[nm + r] = 1.0;
            rows.push(roll);
        }
        Outputs { rows }
    }

    /// Tire forces in a static state `u` with an obstacle of height `height`
    /// (m) under the bumped tires (Stage I), N.
    pub fn stage1_tire_forces(&self, u: &[f64], height: f64) -> Vec<f64> {
        (0..self.n_tires)
            .map(|k| {
                let b = self.tire_vector(k);
                let r = if self.bumped.contains(&k) { height } else { 0.0 };
                let d: f64 = b.iter().zip(u).map(|(x, y)| x * y).sum::<f64>() + r;
                self.tires[k].stiffness * d
            })
            .collect()
    }

    /// Moment at the studied section in a static state under tire forces `t` and modal displacements `u`.
    pub fn static_moment(&self, u: &[f64], tire_forces: &[f64]) -> f64 {
        self.member_static_moment(0, u, tire_forces)
    }

    /// As [`Self::static_moment`], for probed member rank `m`, N·m.
    pub fn member_static_moment(&self, m: usize, u: &[f64], tire_forces: &[f64]) -> f64 {
        match self.moment_method {
            MomentMethod::Modal => {
                let curv = self.bridge.curvature(m);
                (0..self.n_modes).map(|j| curv[j] * u[j]).sum()
            }
            MomentMethod::ModeAcceleration => {
                let loads: Vec<(f64, f64, f64)> =
                    self.tires.iter().zip(tire_forces).map(|(t, f)| (t.x, t.y, *f)).collect();
                self.bridge.static_moment(m, &loads)
            }
        }
    }

    /// Deflection at the studied section for modal displacements `u`, m.
    pub fn deflection(&self, u: &[f64]) -> f64 {
        self.member_deflection(0, u)
    }

    /// Deflection of probed member rank `m` at the section for modal displacements `u`, m.
    pub fn member_deflection(&self, m: usize, u: &[f64]) -> f64 {
        let phi = self.bridge.section_shape(m);
        (0..self.n_modes).map(|j| phi[j] * u[j]).sum()
    }

    /// Number of rigid-body modes of configuration `mask`.
    pub fn rigid_modes(&self, mask: ContactSet) -> usize {
        self.vehicle.rigid_basis(mask).len()
    }

    /// Rigid-body displacement modes of configuration `mask` (columns, length n each):
    /// bridge still, every suspension and contact tire unstressed.
    pub fn rigid_basis(&self, mask: ContactSet) -> Vec<Vec<f64>> {
        let nm = self.n_modes;
        self.vehicle
            .rigid_basis(mask)
            .into_iter()
            .map(|v| {
                let mut full = vec![0.0; self.ndof];
                full[nm..].copy_from_slice(&v);
                full
            })
            .collect()
    }
}
