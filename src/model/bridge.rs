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
//! A bridge model also answers the facts of its members that the rows and
//! the limit search need: design moment, dead-load moment, strain factor,
//! and the deck's lateral extent.
//!
//! To add a bridge model (a continuous two-span girder, a harmonic model of
//! the whole deck), implement [`Bridge`], give it a variant of
//! [`crate::scenario::BridgeSpec`] and build it in [`super::Model::build`].

use crate::error::SolveError;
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

    /// Sums ahead what the static moment of wheel loads at `points` (x, y;
    /// m) needs, so that a wheel point where it cannot be summed fails the
    /// model build rather than a solve (nothing to do for a closed form).
    fn prepare(&self, _points: &[(f64, f64)]) -> Result<(), SolveError> {
        Ok(())
    }

    // ---- facts of deck member j (0-based, girder 1 = 0, deck order: not a
    // probe rank). The single girder answers for the studied girder whatever
    // j is asked: the η model's girders are all the one girder given. ----

    /// Design sagging moment of member `j`, N·m, when given (limit criterion).
    fn design_moment(&self, j: usize) -> Option<f64>;
    /// Dead-load moment of member `j` at the studied section under gravity
    /// `g` (m/s²), N·m: `bridge.dead_load_moment` when given, else its self
    /// weight plus the superimposed dead load on the simply supported span.
    fn dead_load_moment(&self, j: usize, g: f64) -> f64;
    /// Neutral axis to bottom fibre of member `j`, m (None: no strain).
    fn y_bottom(&self, j: usize) -> Option<f64>;
    /// Flexural rigidity of member `j`, N·m².
    fn member_rigidity(&self, j: usize) -> f64;
    /// Bottom-fibre strain per moment of member `j`, `y_b / EI`, 1/(N·m)
    /// (None without its `y_bottom`).
    fn strain_factor(&self, j: usize) -> Option<f64> {
        self.y_bottom(j).map(|y| y / self.member_rigidity(j))
    }
    /// Bottom-fibre strain of member `j` under `moment` (N·m), `M y_b / EI`
    /// (None without its `y_bottom`).
    fn strain(&self, j: usize, moment: f64) -> Option<f64> {
        self.y_bottom(j).map(|y| moment * y / self.member_rigidity(j))
    }
    /// Probe rank of deck member `j`, if the model probes it.
    fn rank_of(&self, j: usize) -> Option<usize> {
        (0..self.members()).find(|&m| self.member(m) == j)
    }
    /// Lateral extent of the deck, m on the `bump.lateral` axis (None: a
    /// stated η, no geometry).
    fn lateral_extent(&self) -> Option<(f64, f64)>;
}

/// What the dead-load moment at the studied section needs besides a
/// member's own mass: `bridge.dead_load_moment` when stated, else the
/// superimposed dead load (N/m) added to the self weight on the simply
/// supported span `span` (m), at section `x` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeadLoad {
    given: Option<f64>,
    superimposed: f64,
    x: f64,
    span: f64,
}

impl DeadLoad {
    /// The dead load of scenario `sc`.
    pub fn of(sc: &Scenario) -> Self {
        DeadLoad {
            given: sc.bridge.dead_load_moment,
            superimposed: sc.bridge.superimposed_dead_load,
            x: sc.output.x,
            span: sc.bridge.span,
        }
    }

    /// Self weight only (no stated moment, nothing superimposed) at section `x` of span `span`, m.
    pub fn self_weight(x: f64, span: f64) -> Self {
        DeadLoad { given: None, superimposed: 0.0, x, span }
    }

    /// Moment at the section of a member of `mass` kg/m under gravity `g`,
    /// N·m: `q x (L − x) / 2` with `q = m g + superimposed`, or the stated one.
    pub fn moment(&self, mass: f64, g: f64) -> f64 {
        self.given.unwrap_or_else(|| {
            let q = mass * g + self.superimposed;
            q * self.x * (self.span - self.x) / 2.0
        })
    }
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
    /// The girder's own mass per length, kg/m (not the equivalent beam's m̄/η).
    mass_per_length: f64,
    design_moment: Option<f64>,
    y_bottom: Option<f64>,
    dead_load: DeadLoad,
    extent: Option<(f64, f64)>,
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

/// The mass per length of `bridge.superimposed_dead_load` (N/m) under the
/// scenario's gravity, kg/m: it vibrates with each member it loads (0 when
/// none is given, so nothing else changes).
pub fn pavement_mass(sc: &Scenario) -> f64 {
    sc.bridge.superimposed_dead_load / sc.solver.gravity
}

impl SineGirder {
    /// The studied girder of scenario `sc` with its coefficient `eta`.
    pub fn new(sc: &Scenario, eta: f64) -> Self {
        let nm = sc.bridge.modes;
        let l = sc.bridge.span;
        let ei = sc.bridge.ei;
        let mbar = sc.bridge.mass_per_length;
        // The superimposed dead load (surfacing, kerbs) moves with the deck:
        // its mass load / g vibrates with the girder's own (docs/model.md#dead-load).
        let vibrating = mbar + pavement_mass(sc);
        let omega: Vec<f64> = (1..=nm).map(|j| (j as f64 * PI / l).powi(2) * (ei / vibrating).sqrt()).collect();
        let xi: Vec<f64> = omega.iter().map(|w| sc.bridge.damping.ratio(*w)).collect();
        let gen_mass = vibrating * l / (2.0 * eta);
        let mut g = SineGirder {
            span: l,
            ei,
            eta,
            girder: sc.deck.girder,
            x_out: sc.output.x,
            mass_per_length: mbar,
            design_moment: sc.bridge.design_moment,
            y_bottom: sc.bridge.y_bottom,
            dead_load: DeadLoad::of(sc),
            extent: crate::distribution::lateral_extent(&sc.deck.positions, sc.deck.overhang),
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
    fn design_moment(&self, _j: usize) -> Option<f64> {
        self.design_moment
    }
    fn dead_load_moment(&self, _j: usize, g: f64) -> f64 {
        self.dead_load.moment(self.mass_per_length, g)
    }
    fn y_bottom(&self, _j: usize) -> Option<f64> {
        self.y_bottom
    }
    fn member_rigidity(&self, _j: usize) -> f64 {
        self.ei
    }
    fn lateral_extent(&self) -> Option<(f64, f64)> {
        self.extent
    }
}
