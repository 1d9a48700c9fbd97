//! Vehicle models: a rigid body on suspensions and tires (docs/model.md#truck;
//! the 3-D truck of the space model, docs/model.md#full-car, too).
//!
//! A vehicle model gives its own degrees of freedom (mass diagonal, the
//! suspension stiffness and damping among them, gravity), its tires — each
//! with the vehicle-side coupling of its penetration, its stiffness and
//! damping and the wheel point on the deck — and the rigid-body motions
//! left free when few tires touch. The coupled assembly in [`super::Model`]
//! joins the tires to any bridge model.

use crate::error::SolveError;
use crate::scenario::Scenario;

use super::ContactSet;

/// One tire as the coupled assembly sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Tire {
    /// The axle it belongs to, 0-based (front first).
    pub axle: usize,
    /// Penetration `δ = Σ c_i v_i − w(x, y) + r` over the vehicle DOFs `v`: (index, c_i).
    pub coupling: Vec<(usize, f64)>,
    /// Tire stiffness, N/m.
    pub stiffness: f64,
    /// Tire damping, N·s/m.
    pub damping: f64,
    /// Wheel point along the span, m (outside [0, L]: rigid ground).
    pub x: f64,
    /// Wheel point on the lateral axis of `bump.lateral`, m.
    pub y: f64,
    /// Whether the obstacle is under this tire in Stage I.
    pub bumped: bool,
    /// Wheel line: 0 for the half-car's one tire per axle, −1 left (toward
    /// member 1) or +1 right for the 3-D truck.
    pub side: i8,
}

impl Tire {
    /// "axle 2", or "axle 2 left" / "axle 2 right" (1-based axles).
    pub fn name(&self) -> String {
        match self.side {
            0 => format!("axle {}", self.axle + 1),
            s if s < 0 => format!("axle {} left", self.axle + 1),
            _ => format!("axle {} right", self.axle + 1),
        }
    }
}

/// A vehicle: its DOFs, suspension, gravity and tires.
pub trait Vehicle: std::fmt::Debug + Send + Sync {
    /// Number of vehicle DOFs.
    fn n_dofs(&self) -> usize;
    /// Mass-matrix diagonal over the vehicle DOFs (kg, kg·m²).
    fn mass(&self) -> &[f64];
    /// Suspension stiffness among the vehicle DOFs (row-major), N/m.
    fn stiffness(&self) -> &[f64];
    /// Suspension damping among the vehicle DOFs (row-major), N·s/m.
    fn damping(&self) -> &[f64];
    /// Gravity load on the vehicle DOFs, N (N·m).
    fn gravity(&self, g: f64) -> Vec<f64>;
    /// The tires.
    fn tires(&self) -> &[Tire];
    /// The rigid-body motions left free by contact set `contact` (vectors
    /// over the vehicle DOFs: every suspension and contact tire unstressed).
    fn rigid_basis(&self, contact: ContactSet) -> Vec<Vec<f64>>;
    /// Index of the body roll among the DOFs, rad (None: the vehicle cannot roll).
    fn roll_dof(&self) -> Option<usize> {
        None
    }
    /// Index of the body pitch among the DOFs, rad.
    fn pitch_dof(&self) -> usize;
    /// Name of each DOF in DOF order, with its unit: the time history's
    /// columns (`body_bounce_m`, `body_pitch_rad`, `axle_1_m`, …).
    fn dof_names(&self) -> Vec<String>;
}

/// The rigid body on K axles of docs/model.md: DOFs
/// `[z_b, θ, z_1..z_K]`, one tire per axle (K = 2 is the paper's half-car).
#[derive(Debug, Clone)]
pub struct HalfCar {
    mass: Vec<f64>,
    k: Vec<f64>,
    c: Vec<f64>,
    offsets: Vec<f64>,
    tires: Vec<Tire>,
}

impl HalfCar {
    /// The vehicle of scenario `sc`, standing at its axle positions.
    pub fn new(sc: &Scenario) -> Self {
        let v = &sc.vehicle;
        let k_ax = v.axles.len();
        let n = 2 + k_ax;
        let mut mass = vec![v.body_mass, v.pitch_inertia];
        mass.extend(v.axles.iter().map(|a| a.mass));
        let mut k = vec![0.0; n * n];
        let mut c = vec![0.0; n * n];
        for (j, a) in v.axles.iter().enumerate() {
            // Suspension acts on y_k - z_k = z_b + a_k theta - z_k.
            let d = [(0, 1.0), (1, a.offset), (2 + j, -1.0)];
            for &(r, dr) in &d {
                for &(cc, dc) in &d {
                    k[r * n + cc] += a.suspension_stiffness * dr * dc;
                    c[r * n + cc] += a.suspension_damping * dr * dc;
                }
            }
        }
        let xs = sc.axle_positions();
        let tires = v
            .axles
            .iter()
            .enumerate()
            .map(|(j, a)| Tire {
                axle: j,
                coupling: vec![(2 + j, 1.0)],
                stiffness: a.tire_stiffness,
                damping: a.tire_damping,
                x: xs[j],
                y: sc.bump.lateral,
                bumped: sc.bump.axles.contains(&j),
                side: 0,
            })
            .collect();
        HalfCar { mass, k, c, offsets: v.axles.iter().map(|a| a.offset).collect(), tires }
    }
}

impl Vehicle for HalfCar {
    fn n_dofs(&self) -> usize {
        self.mass.len()
    }
    fn mass(&self) -> &[f64] {
        &self.mass
    }
    fn stiffness(&self) -> &[f64] {
        &self.k
    }
    fn damping(&self) -> &[f64] {
        &self.c
    }
    fn gravity(&self, g: f64) -> Vec<f64> {
        let mut f = vec![0.0; self.mass.len()];
        f[0] = self.mass[0] * g;
        for j in 0..self.offsets.len() {
            f[2 + j] = self.mass[2 + j] * g;
        }
        f
    }
    fn tires(&self) -> &[Tire] {
        &self.tires
    }
    fn rigid_basis(&self, contact: ContactSet) -> Vec<Vec<f64>> {
        // The body's bounce and pitch are held only by tires in contact
        // (axle offsets are distinct): two free motions without contact,
        // the pivot about the one grounded axle with one.
        let body_mode = |zb: f64, th: f64| -> Vec<f64> {
            let mut v = vec![0.0; self.mass.len()];
            v[0] = zb;
            v[1] = th;
            for (j, a) in self.offsets.iter().enumerate() {
                v[2 + j] = zb + a * th;
            }
            v
        };
        match contact.count_ones() {
            0 => vec![body_mode(1.0, 0.0), body_mode(0.0, 1.0)],
            1 => {
                let s = contact.trailing_zeros() as usize;
                vec![body_mode(-self.offsets[s], 1.0)]
            }
            _ => vec![],
        }
    }
    fn pitch_dof(&self) -> usize {
        1
    }
    fn dof_names(&self) -> Vec<String> {
        let mut names = vec!["body_bounce_m".to_string(), "body_pitch_rad".to_string()];
        names.extend((1..=self.offsets.len()).map(|k| format!("axle_{k}_m")));
        names
    }
}

/// The 3-D truck of the space model (docs/model.md#full-car): a rigid body that
/// bounces, pitches and rolls on K solid axles that bounce and roll, with a
/// left (σ = −1, toward member 1) and a right tire per axle. DOFs
/// `[z_b, θ, ρ, z_1, ρ_1, .., z_K, ρ_K]`; tires `2k` (left) and `2k + 1`
/// (right) of axle k, each with half the axle's tire stiffness and damping.
#[derive(Debug, Clone)]
pub struct FullCar {
    mass: Vec<f64>,
    k: Vec<f64>,
    c: Vec<f64>,
    offsets: Vec<f64>,
    half_track: f64,
    tires: Vec<Tire>,
}

/// Index of the body roll ρ among [`FullCar`]'s DOFs.
pub const ROLL_DOF: usize = 2;

impl FullCar {
    /// The vehicle of scenario `sc`, standing at its axle positions with its
    /// centreline at `bump.lateral`; an error without `vehicle.roll_inertia`.
    pub fn new(sc: &Scenario) -> Result<Self, SolveError> {
        let v = &sc.vehicle;
        let k_ax = v.axles.len();
        let n = 3 + 2 * k_ax;
        let s2 = 0.5 * v.track;
        let d2 = 0.5 * v.suspension_track.unwrap_or(v.track);
        let roll = v.roll_inertia.ok_or_else(|| SolveError::Model {
            what: "the 3-D truck needs vehicle.roll_inertia (the body rolls)".into(),
        })?;
        let mut mass = vec![v.body_mass, v.pitch_inertia, roll];
        for a in &v.axles {
            mass.push(a.mass);
            mass.push(a.roll_inertia.unwrap_or(a.mass * s2 * s2));
        }
        let mut k = vec![0.0; n * n];
        let mut c = vec![0.0; n * n];
        for (j, a) in v.axles.iter().enumerate() {
            for sigma in [-1.0, 1.0] {
                // Spring stretch z_b + a θ + σ(d/2)ρ − z_k − σ(d/2)ρ_k, half the axle's suspension.
                let e = [(0, 1.0), (1, a.offset), (2, sigma * d2), (3 + 2 * j, -1.0), (4 + 2 * j, -sigma * d2)];
                for &(r, dr) in &e {
                    for &(cc, dc) in &e {
                        k[r * n + cc] += 0.5 * a.suspension_stiffness * dr * dc;
                        c[r * n + cc] += 0.5 * a.suspension_damping * dr * dc;
                    }
                }
            }
        }
        let xs = sc.axle_positions();
        let mut tires = Vec::with_capacity(2 * k_ax);
        for (j, a) in v.axles.iter().enumerate() {
            for sigma in [-1.0, 1.0] {
                let on_side = match sc.bump.sides {
                    crate::scenario::Sides::Both => true,
                    crate::scenario::Sides::Left => sigma < 0.0,
                    crate::scenario::Sides::Right => sigma > 0.0,
                };
                tires.push(Tire {
                    axle: j,
                    coupling: vec![(3 + 2 * j, 1.0), (4 + 2 * j, sigma * s2)],
                    stiffness: 0.5 * a.tire_stiffness,
                    damping: 0.5 * a.tire_damping,
                    x: xs[j],
                    y: sc.bump.lateral + sigma * s2,
                    bumped: on_side && sc.bump.axles.contains(&j),
                    side: sigma as i8,
                });
            }
        }
        Ok(FullCar { mass, k, c, offsets: v.axles.iter().map(|a| a.offset).collect(), half_track: s2, tires })
    }
}

impl Vehicle for FullCar {
    fn n_dofs(&self) -> usize {
        self.mass.len()
    }
    fn mass(&self) -> &[f64] {
        &self.mass
    }
    fn stiffness(&self) -> &[f64] {
        &self.k
    }
    fn damping(&self) -> &[f64] {
        &self.c
    }
    fn gravity(&self, g: f64) -> Vec<f64> {
        let mut f = vec![0.0; self.mass.len()];
        f[0] = self.mass[0] * g;
        for j in 0..self.offsets.len() {
            f[3 + 2 * j] = self.mass[3 + 2 * j] * g;
        }
        f
    }
    fn tires(&self) -> &[Tire] {
        &self.tires
    }
    fn roll_dof(&self) -> Option<usize> {
        Some(ROLL_DOF)
    }
    fn pitch_dof(&self) -> usize {
        1
    }
    fn dof_names(&self) -> Vec<String> {
        let mut names = vec!["body_bounce_m".to_string(), "body_pitch_rad".to_string(), "body_roll_rad".to_string()];
        for k in 1..=self.offsets.len() {
            names.push(format!("axle_{k}_m"));
            names.push(format!("axle_{k}_roll_rad"));
        }
        names
    }
    fn rigid_basis(&self, contact: ContactSet) -> Vec<Vec<f64>> {
        // With every spring unstressed the truck moves as one rigid body
        // (z_b, θ, ρ) with z_k = z_b + a_k θ, ρ_k = ρ; a tire in contact
        // holds z_b + a_k θ + σ (s/2) ρ = 0. The free motions are the null
        // space of those rows in R³.
        let rows: Vec<[f64; 3]> = (0..self.tires.len())
            .filter(|&t| contact & (1 << t) != 0)
            .map(|t| {
                let sigma = if t % 2 == 0 { -1.0 } else { 1.0 };
                [1.0, self.offsets[t / 2], sigma * self.half_track]
            })
            .collect();
        let body = |m: [f64; 3]| -> Vec<f64> {
            let mut v = vec![0.0; self.mass.len()];
            v[..3].copy_from_slice(&m);
            for (j, a) in self.offsets.iter().enumerate() {
                v[3 + 2 * j] = m[0] + a * m[1];
                v[4 + 2 * j] = m[2];
            }
            v
        };
        null_space3(&rows).into_iter().map(body).collect()
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// An orthonormal basis of the vectors orthogonal to every row (rows of
/// the form `[1, a, ±s/2]`: rank decided relative to their size).
fn null_space3(rows: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let unit = |a: [f64; 3]| {
        let n = norm(a);
        [a[0] / n, a[1] / n, a[2] / n]
    };
    let Some(&r1) = rows.first() else {
        return vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    };
    let tol = 1e-9;
    let second = rows.iter().copied().find(|r| norm(cross(*r, r1)) > tol * norm(*r) * norm(r1));
    match second {
        None => {
            // Rank 1: two directions orthogonal to r1.
            let e = unit(r1);
            let pick = if e[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
            let b1 = unit(cross(e, pick));
            let b2 = unit(cross(e, b1));
            vec![b1, b2]
        }
        Some(r2) => {
            let nrm = cross(r1, r2);
            let full = rows.iter().any(|r| {
                let d = r[0] * nrm[0] + r[1] * nrm[1] + r[2] * nrm[2];
                d.abs() > tol * norm(*r) * norm(nrm)
            });
            if full {
                vec![]
            } else {
                vec![unit(nrm)]
            }
        }
    }
}
