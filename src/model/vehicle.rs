//! Vehicle models: a rigid body on suspensions and tires (docs/model.md section
//! 3; the 3-D truck of section 10.4 goes here too).
//!
//! A vehicle model gives its own degrees of freedom (mass diagonal, the
//! suspension stiffness and damping among them, gravity), its tires — each
//! with the vehicle-side coupling of its penetration, its stiffness and
//! damping and the wheel point on the deck — and the rigid-body motions
//! left free when few tires touch. The coupled assembly in [`super::Model`]
//! joins the tires to any bridge model.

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
}
