//! Bridge models: what the coupled assembly needs of a bridge, as modal
//! coordinates with a diagonal mass (docs/model.md#girder, #space-model).
//!
//! A bridge model gives its modes (generalised mass, circular frequency,
//! damping ratio), its mode shapes at any wheel contact point (one vector
//! for the force and the displacement, so the coupling stays symmetric), and
//! what the studied section's probes need: the deflection shape, the
//! curvature coefficients of the moment, and the exact static moment of a
//! wheel load (for the mode-acceleration moment). The coupled assembly in
//! [`super::Model`] does the rest, whatever the bridge.
//!
//! To add a bridge model (a continuous two-span girder, a harmonic model of
//! the whole deck), implement [`Bridge`] and build it in [`super::Model::new`].

use crate::scenario::Scenario;
use std::f64::consts::PI;

/// A bridge as modal coordinates `q_j` with diagonal mass and modal damping.
pub trait Bridge: std::fmt::Debug + Send + Sync {
    /// Number of modal coordinates.
    fn n_modes(&self) -> usize;
    /// Generalised mass of each mode, kg (the mass-matrix diagonal).
    fn modal_mass(&self) -> &[f64];
    /// Circular frequency of each mode of the empty bridge, rad/s.
    fn omega(&self) -> &[f64];
    /// Damping ratio of each mode.
    fn xi(&self) -> &[f64];
    /// Mode shapes at a wheel contact point: `x` along the span (m), `y` on
    /// the lateral axis of `bump.lateral` (m); zero off the bridge.
    fn shape_at(&self, x: f64, y: f64) -> Vec<f64>;
    /// Members probed at the studied section (girders or slab strips):
    /// rank 0 is the studied member `deck.girder`, then the others in order.
    fn members(&self) -> usize {
        1
    }
    /// Deck member (0-based, girder 1 = 0) that probe rank `m` reports.
    fn member(&self, m: usize) -> usize {
        m
    }
    /// Mode shapes at the studied section of member rank `m` (deflection per modal coordinate).
    fn section_shape(&self, m: usize) -> &[f64];
    /// Moment at the studied section of member rank `m` per modal coordinate, N·m.
    fn curvature(&self, m: usize) -> &[f64];
    /// Exact static moment at the section of member rank `m` under a unit wheel load at (x, y), m.
    fn static_moment_influence(&self, m: usize, x: f64, y: f64) -> f64;
    /// Exact static moment at the section of member rank `m` under wheel loads `(x, y, force)`, N·m.
    fn static_moment(&self, m: usize, loads: &[(f64, f64, f64)]) -> f64;
    /// Span, m.
    fn span(&self) -> f64;
    /// Flexural rigidity of member rank `m`, N·m² (for strain).
    fn flexural_rigidity(&self, m: usize) -> f64;
    /// Share of the wheel loads the model's coordinates carry (η of the
    /// single-girder model; 1 for a model of the whole deck).
    fn load_share(&self) -> f64;
}

/// The single girder of docs/model.md: a simply supported
/// Euler–Bernoulli beam in N sine modes carrying the share η of every wheel
/// load, written as the equivalent beam of mass m̄/η and stiffness EI/η
/// whose deflection equals the girder's.
#[derive(Debug, Clone)]
pub struct SineGirder {
    span: f64,
    ei: f64,
    eta: f64,
    girder: usize,
    x_out: f64,
    mass: Vec<f64>,
    omega: Vec<f64>,
    xi: Vec<f64>,
    phi_out: Vec<f64>,
    curvature: Vec<f64>,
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

impl SineGirder {
    /// The studied girder of scenario `sc` with its coefficient `eta`.
    pub fn new(sc: &Scenario, eta: f64) -> Self {
        let nm = sc.bridge.modes;
        let l = sc.bridge.span;
        let ei = sc.bridge.ei;
        let mbar = sc.bridge.mass_per_length;
        let omega: Vec<f64> = (1..=nm).map(|j| (j as f64 * PI / l).powi(2) * (ei / mbar).sqrt()).collect();
        let xi: Vec<f64> = omega.iter().map(|w| sc.bridge.damping.ratio(*w)).collect();
        let gen_mass = mbar * l / (2.0 * eta);
        let mut g = SineGirder {
            span: l,
            ei,
            eta,
            girder: sc.deck.girder,
            x_out: sc.output.x,
            mass: vec![gen_mass; nm],
            omega,
            xi,
            phi_out: Vec::new(),
            curvature: Vec::new(),
        };
        g.phi_out = g.shape(sc.output.x);
        g.curvature = (0..nm).map(|j| ei * ((j + 1) as f64 * PI / l).powi(2) * g.phi_out[j]).collect();
        g
    }

    fn shape(&self, x: f64) -> Vec<f64> {
        let l = self.span;
        (1..=self.mass.len()).map(|j| if x <= 0.0 || x >= l { 0.0 } else { (j as f64 * PI * x / l).sin() }).collect()
    }
}

impl Bridge for SineGirder {
    fn n_modes(&self) -> usize {
        self.mass.len()
    }
    fn modal_mass(&self) -> &[f64] {
        &self.mass
    }
    fn omega(&self) -> &[f64] {
        &self.omega
    }
    fn xi(&self) -> &[f64] {
        &self.xi
    }
    fn shape_at(&self, x: f64, _y: f64) -> Vec<f64> {
        self.shape(x)
    }
    fn member(&self, _m: usize) -> usize {
        self.girder
    }
    fn section_shape(&self, _m: usize) -> &[f64] {
        &self.phi_out
    }
    fn curvature(&self, _m: usize) -> &[f64] {
        &self.curvature
    }
    fn static_moment_influence(&self, _m: usize, x: f64, _y: f64) -> f64 {
        self.eta * static_moment_influence(self.span, self.x_out, x)
    }
    fn static_moment(&self, _m: usize, loads: &[(f64, f64, f64)]) -> f64 {
        loads.iter().map(|&(x, _, t)| self.eta * t * static_moment_influence(self.span, self.x_out, x)).sum()
    }
    fn span(&self) -> f64 {
        self.span
    }
    fn flexural_rigidity(&self, _m: usize) -> f64 {
        self.ei
    }
    fn load_share(&self) -> f64 {
        self.eta
    }
}
