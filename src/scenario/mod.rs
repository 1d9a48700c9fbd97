//! The scenario: one girder, one vehicle, one bump, fully resolved and validated.
//!
//! [`Scenario::from_toml_str`] reads the scenario format (every key in `docs/input.md`
//! and the README); every field here is in SI units, with presets applied and
//! defaults filled in, so the model assembly never sees an optional value.

mod parse;
pub use parse::{accepted_keys, INTEGER_KEYS};
pub mod preset;

pub use crate::distribution::DistributionMethod;
use crate::error::InputError;

/// Standard gravity, m/s² (the default of `solver.gravity`).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// A complete, validated bump-test scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The studied girder as a simply supported beam.
    pub bridge: Bridge,
    /// The deck's members: where they stand and which one is studied.
    pub deck: Deck,
    /// Which bridge model carries the vehicle, with its own input (chosen
    /// by `deck.method`).
    pub bridge_model: BridgeSpec,
    /// Which vehicle model stands on it (chosen by `deck.method` too: the
    /// deck of every member carries a 3-D truck, the single girder a half-car).
    pub vehicle_model: VehicleSpec,
    /// The K-axle rigid-body vehicle.
    pub vehicle: Vehicle,
    /// The obstacle and where the vehicle stands.
    pub bump: Bump,
    /// Integrator and model options.
    pub solver: SolverOptions,
    /// Where and how responses are recovered.
    pub output: OutputOptions,
}

/// The girder under study: span, stiffness, mass, damping, modes.
#[derive(Debug, Clone, PartialEq)]
pub struct Bridge {
    /// Calculation span L, m.
    pub span: f64,
    /// Flexural rigidity EI of the girder, N·m².
    pub ei: f64,
    /// Mass per unit length of the girder, kg/m.
    pub mass_per_length: f64,
    /// Modal damping of the girder.
    pub damping: Damping,
    /// Number of sine modes N.
    pub modes: usize,
    /// Neutral axis to bottom fibre, m (for strain); `None` leaves strain out.
    pub y_bottom: Option<f64>,
    /// Design sagging moment of the girder, N·m (limit criterion).
    pub design_moment: Option<f64>,
    /// Young's modulus, Pa, when given (used by the deck methods).
    pub e: Option<f64>,
    /// Second moment of area, m⁴, when given (used by the deck methods).
    pub i: Option<f64>,
    /// Dead-load moment at the studied section, N·m, when stated.
    pub dead_load_moment: Option<f64>,
    /// Superimposed dead load (surfacing, kerbs...) carried by the girder, N/m.
    pub superimposed_dead_load: f64,
    /// Space model: deck modes above this frequency leave the dynamics, Hz.
    pub max_frequency_hz: Option<f64>,
    /// Space model: the dropped harmonics' static flexibility at the wheels (docs/model.md#harmonics-left-out).
    pub residual_flexibility: bool,
}

/// Girder damping model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// The same damping ratio for every mode.
    Constant(f64),
    /// Rayleigh damping `C = αM + βK` through two (frequency, ratio) pairs; frequencies in Hz.
    Rayleigh {
        /// First frequency, Hz.
        f1: f64,
        /// Second frequency, Hz.
        f2: f64,
        /// Damping ratio at f1.
        xi1: f64,
        /// Damping ratio at f2.
        xi2: f64,
    },
}

impl Damping {
    /// Damping ratio of a mode of circular frequency `omega` (rad/s).
    pub fn ratio(&self, omega: f64) -> f64 {
        match *self {
            Damping::Constant(xi) => xi,
            Damping::Rayleigh { f1, f2, xi1, xi2 } => {
                let (w1, w2) = (2.0 * std::f64::consts::PI * f1, 2.0 * std::f64::consts::PI * f2);
                // xi(w) = alpha/(2w) + beta w/2 through both points.
                let beta = 2.0 * (xi2 * w2 - xi1 * w1) / (w2 * w2 - w1 * w1);
                let alpha = 2.0 * xi1 * w1 - beta * w1 * w1;
                alpha / (2.0 * omega) + beta * omega / 2.0
            }
        }
    }
}

/// The deck's members as the bridge models see them.
#[derive(Debug, Clone, PartialEq)]
pub struct Deck {
    /// Girder (or slab) axis positions measured from girder 1, m, increasing.
    pub positions: Vec<f64>,
    /// The studied girder, 0-based.
    pub girder: usize,
    /// `deck.overhang`: the deck's edge beyond each outer member's
    /// centreline, m, when given (None: half the outer spacing on each side).
    pub overhang: Option<f64>,
}

/// The bridge model of a scenario (docs/model.md), chosen by `deck.method`.
#[derive(Debug, Clone, PartialEq)]
pub enum BridgeSpec {
    /// The studied girder alone as a simply supported sine-mode beam,
    /// carrying the share η of every wheel load given by an η method.
    Girder(DistributionMethod),
    /// The space model: every member of the deck in harmonics
    /// (`deck.method = "harmonic"`; docs/model.md, "The space model").
    Deck(Box<SpaceDeck>),
}

/// The vehicle model of a scenario (docs/model.md), chosen with the bridge
/// model by `deck.method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleSpec {
    /// A rigid body that bounces and pitches on K axles, one tire per axle
    /// (with the single girder).
    HalfCar,
    /// The 3-D truck: the body also rolls, every axle bounces and rolls on a
    /// left and a right tire (with the space model).
    FullCar,
}

/// The members and connection of the space model (docs/model.md#members), per member.
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceDeck {
    /// How neighbouring members are joined.
    pub connection: Connection,
    /// Flexural rigidity per member, N·m².
    pub ei: Vec<f64>,
    /// Torsional rigidity G·IT per member, N·m².
    pub gj: Vec<f64>,
    /// Mass per length per member, kg/m.
    pub mass: Vec<f64>,
    /// Polar mass moment per length per member, kg·m²/m.
    pub polar: Vec<f64>,
    /// Neutral axis to bottom fibre per member, m.
    pub y_bottom: Vec<Option<f64>>,
    /// Design moment per member, N·m.
    pub design_moment: Vec<Option<f64>>,
    /// Deck beyond each edge member's centreline, m.
    pub overhang: f64,
}

/// Transverse connection of the space model's members.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Connection {
    /// A continuous transverse slab of plate rigidity `d` (N·m) between centrelines.
    Slab {
        /// Plate rigidity D = E t³ / 12 per unit length of bridge, N·m.
        d: f64,
    },
    /// Shear-only joints half-way between centrelines.
    Hinge,
    /// The cross-section moves as one rigid body.
    Rigid,
}

/// Which wheel lines of a bumped axle stand on the obstacle (space model).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sides {
    /// Both wheels.
    Both,
    /// The wheel line toward member 1 (σ = −1).
    Left,
    /// The wheel line toward member G (σ = +1).
    Right,
}

/// The vehicle: rigid body on K axles, front axle first.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    /// Preset the values started from, if any.
    pub preset: Option<String>,
    /// Body (sprung) mass, kg.
    pub body_mass: f64,
    /// Body pitch inertia about its CG, kg·m².
    pub pitch_inertia: f64,
    /// Distance between the two wheel lines, m (unused with `deck.method = "given"`).
    pub track: f64,
    /// Axles, front first.
    pub axles: Vec<Axle>,
    /// Static axle loads on rigid ground as given (weighbridge), N, front
    /// first, when the vehicle was described by them.
    pub given_axle_loads: Option<Vec<f64>>,
    /// Body roll inertia about the longitudinal axis through the CG, kg·m² (space model).
    pub roll_inertia: Option<f64>,
    /// Lateral distance of the left and right suspension springs, m (space model; default `track`).
    pub suspension_track: Option<f64>,
}

impl Vehicle {
    /// Gross mass: body plus axles, kg.
    pub fn gross_mass(&self) -> f64 {
        self.body_mass + self.axles.iter().map(|a| a.mass).sum::<f64>()
    }

    /// Static axle loads on rigid level ground under gravity `g`, N, front
    /// first: the rigid body on each axle's suspension and tire in series
    /// (statically indeterminate from three axles on, resolved by those
    /// stiffnesses).
    pub fn rigid_ground_axle_loads(&self, g: f64) -> Vec<f64> {
        let k: Vec<f64> = self
            .axles
            .iter()
            .map(|a| a.suspension_stiffness * a.tire_stiffness / (a.suspension_stiffness + a.tire_stiffness))
            .collect();
        let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
        for (a, ki) in self.axles.iter().zip(&k) {
            s0 += ki;
            s1 += ki * a.offset;
            s2 += ki * a.offset * a.offset;
        }
        // Bounce z and pitch θ of the body: [s0 s1; s1 s2] [z; θ] = [W; 0].
        let w = self.body_mass * g;
        let det = s0 * s2 - s1 * s1;
        let (z, th) = (w * s2 / det, -w * s1 / det);
        self.axles.iter().zip(&k).map(|(a, ki)| ki * (z + a.offset * th) + a.mass * g).collect()
    }
}

/// One axle with its suspension and tire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axle {
    /// Longitudinal offset from the body CG, m, positive toward the front.
    pub offset: f64,
    /// Unsprung mass, kg.
    pub mass: f64,
    /// Suspension stiffness, N/m.
    pub suspension_stiffness: f64,
    /// Suspension damping, N·s/m.
    pub suspension_damping: f64,
    /// Tire stiffness, N/m.
    pub tire_stiffness: f64,
    /// Tire damping, N·s/m.
    pub tire_damping: f64,
    /// Axle roll inertia, kg·m² (space model; default `mass (track/2)²`).
    pub roll_inertia: Option<f64>,
}

/// Which way the vehicle faces along the span.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Facing {
    /// Front axles toward x = L.
    PlusX,
    /// Front axles toward x = 0.
    MinusX,
}

/// The obstacle and the vehicle's position.
#[derive(Debug, Clone, PartialEq)]
pub struct Bump {
    /// Obstacle height h, m.
    pub height: f64,
    /// Bumped axles, 0-based, increasing.
    pub axles: Vec<usize>,
    /// Position along the span of the first bumped axle, m.
    pub x: f64,
    /// Vehicle centreline from girder 1 toward girder n, m.
    pub lateral: f64,
    /// Facing of the vehicle.
    pub facing: Facing,
    /// Which wheel lines of the bumped axles are on the obstacle (space model).
    pub sides: Sides,
    /// How the obstacle's support leaves the bumped tires (docs/model.md#roll-off).
    pub release: Release,
}

/// How the bumped tires lose the obstacle's support (docs/model.md#roll-off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Release {
    /// The obstacle vanishes at t = 0+ (the paper's model).
    Instant,
    /// The bumped wheel rolls over the obstacle's back edge: the tire's
    /// support follows the arc `z(t) = h − R + √(R² − (v t)²)` down to the deck.
    RollOff(RollOff),
}

/// The roll-off release's wheel: its rolling speed and radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollOff {
    /// Rolling speed v of the truck over the edge, m/s (> 0).
    pub speed: f64,
    /// Wheel radius R, m (> the obstacle height).
    pub tire_radius: f64,
}

impl RollOff {
    /// End of the arc `t_e = √(h (2R − h)) / v` for an obstacle of height `h` (m), s.
    pub fn end(&self, h: f64) -> f64 {
        (h * (2.0 * self.tire_radius - h)).sqrt() / self.speed
    }
}

/// Integrator choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Closed-form solution of each linear stage.
    Exact,
    /// Fixed-step classical Runge–Kutta (the paper's).
    Rk4,
}

/// Tire contact law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactLaw {
    /// Tires leave the deck under tension and come back when the gap closes.
    Unilateral,
    /// Once down, a tire stays attached (the paper's).
    Bilateral,
}

/// How the bending moment is recovered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MomentMethod {
    /// Exact static moment of the current loads plus the modal inertia/damping correction.
    ModeAcceleration,
    /// Plain modal sum `EI Σ q_n (nπ/L)² φ_n`.
    Modal,
}

/// Integrator and model options.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// Integrator.
    pub method: Method,
    /// RK4 step, s.
    pub dt: f64,
    /// History sampling interval, s.
    pub output_dt: f64,
    /// Simulated duration after the bump starts, s.
    pub t_end: f64,
    /// Contact law.
    pub contact: ContactLaw,
    /// Moment recovery.
    pub moment: MomentMethod,
    /// Gravity, m/s².
    pub gravity: f64,
}

/// Where responses are recovered.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputOptions {
    /// Studied section, m from the left support.
    pub x: f64,
    /// Modes above this natural frequency are left out of the acceleration, Hz.
    pub accel_cutoff_hz: f64,
}

impl Scenario {
    /// Reads and validates a scenario from TOML text; `file` names it in error messages.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, InputError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let at = e.span().map_or(String::new(), |s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!(" at line {line}, column {col}")
            });
            InputError::new(file, "", format!("not valid TOML{at}: {}", e.message().trim()))
        })?;
        Self::from_table(&table, file)
    }

    /// Reads and validates a scenario from a parsed TOML table.
    pub fn from_table(table: &toml::Table, file: &str) -> Result<Self, InputError> {
        parse::scenario(table, file, &[])
    }

    /// Reads a scenario from a TOML table, ignoring the listed top-level tables
    /// (a sweep file's `sweep` and `limit`).
    pub fn from_table_ignoring(table: &toml::Table, file: &str, ignore: &[&str]) -> Result<Self, InputError> {
        parse::scenario(table, file, ignore)
    }

    /// Reads a scenario file from disk.
    pub fn from_file(path: &std::path::Path) -> Result<Self, InputError> {
        let name = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| InputError::new(&name, "", format!("cannot read: {e}")))?;
        Self::from_toml_str(&text, &name)
    }

    /// Whether this is the space model (`deck.method = "harmonic"`).
    pub fn is_space(&self) -> bool {
        matches!(self.bridge_model, BridgeSpec::Deck(_))
    }

    /// Longitudinal positions of the axles on the span, m (may lie outside [0, L]).
    pub fn axle_positions(&self) -> Vec<f64> {
        let a_b = self.vehicle.axles[self.bump.axles[0]].offset;
        let s = match self.bump.facing {
            Facing::PlusX => 1.0,
            Facing::MinusX => -1.0,
        };
        self.vehicle.axles.iter().map(|a| self.bump.x + s * (a.offset - a_b)).collect()
    }
}

/// Sets the value at dotted path `key` (e.g. `bump.height`, or
/// `vehicle.axles.2.tire_stiffness` with a 1-based array index) of a
/// scenario table, creating intermediate tables; the sweep planner's override.
pub fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("`{key}` is not a dotted path"));
    }
    set_in_table(table, &parts, value, key)
}

fn set_in_table(t: &mut toml::Table, parts: &[&str], value: toml::Value, key: &str) -> Result<(), String> {
    let (head, rest) = (parts[0], &parts[1..]);
    if rest.is_empty() {
        t.insert(head.to_string(), value);
        return Ok(());
    }
    let index_next = rest[0].parse::<usize>().ok();
    let entry = t.entry(head.to_string()).or_insert_with(|| {
        if index_next.is_some() {
            toml::Value::Array(Vec::new())
        } else {
            toml::Value::Table(toml::Table::new())
        }
    });
    set_in_value(entry, rest, value, key)
}

fn set_in_value(v: &mut toml::Value, parts: &[&str], value: toml::Value, key: &str) -> Result<(), String> {
    match v {
        toml::Value::Table(t) => set_in_table(t, parts, value, key),
        toml::Value::Array(a) => {
            let i: usize =
                parts[0].parse().map_err(|_| format!("`{}` in `{key}` must be a 1-based index", parts[0]))?;
            if i == 0 || i > 64 {
                return Err(format!("index {i} in `{key}` is out of range (1-based)"));
            }
            while a.len() < i {
                a.push(toml::Value::Table(toml::Table::new()));
            }
            if parts.len() == 1 {
                a[i - 1] = value;
                Ok(())
            } else {
                set_in_value(&mut a[i - 1], &parts[1..], value, key)
            }
        }
        _ => Err(format!("`{}` in `{key}` is not a table", parts[0])),
    }
}

/// The value at dotted path `key` of a table, if present (1-based array indices).
pub fn get_dotted<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = match v {
            toml::Value::Table(t) => t.get(p)?,
            toml::Value::Array(a) => a.get(p.parse::<usize>().ok()?.checked_sub(1)?)?,
            _ => return None,
        };
    }
    Some(v)
}
