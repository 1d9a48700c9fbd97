//! Named vehicle parameter sets.
//!
//! The paper's vehicle table (after Mulcahy, 1983) is not available; the
//! presets here are **assumed stand-ins**, documented in
//! `docs/model.md#reference-values` (§9.3), chosen to match the paper's
//! vehicle class: a 36 t body on two axles with body bounce near 2 Hz, axle
//! hop 10–14 Hz, about 3 cm static tire deflection and about 10 % suspension
//! damping.

use super::{Axle, Vehicle};

/// Names of the known presets.
pub const NAMES: &[&str] = &["tbeam-36t"];

/// The preset called `name`, if it exists.
pub fn vehicle(name: &str) -> Option<Vehicle> {
    match name {
        "tbeam-36t" => Some(tbeam_36t()),
        _ => None,
    }
}

/// `tbeam-36t`: the two-axle reference truck of docs/model.md (assumed values).
///
/// Body 36,000 kg, pitch inertia 65,600 kg·m² (radius of gyration
/// 0.3 × wheelbase = 1.35 m); wheelbase 4.5 m with the CG 3.0 m behind the
/// front axle; axles 800 / 1,600 kg; suspension 1.9e6 / 3.8e6 N/m and
/// 3.0e4 / 6.0e4 N·s/m; tires 4.0e6 / 8.0e6 N/m, undamped; track 1.8 m.
/// Static axle loads ≈ 125.6 / 251.1 kN; rigid-ground frequencies ≈ 1.64,
/// 2.57, 13.7, 13.8 Hz. Roll inertia (space model only) 2.4e4 kg·m², also
/// assumed: a radius of gyration of √(2.4e4 / 36,000) ≈ 0.82 m about the
/// longitudinal axis, a loaded box body 2.5 m wide and about 2 m high
/// ((2.5² + 2²)/12 ≈ 0.85 m²); springs at the wheel lines.
pub fn tbeam_36t() -> Vehicle {
    Vehicle {
        preset: Some("tbeam-36t".to_string()),
        body_mass: 36_000.0,
        pitch_inertia: 65_600.0,
        track: 1.8,
        axles: vec![
            Axle {
                offset: 3.0,
                mass: 800.0,
                suspension_stiffness: 1.9e6,
                suspension_damping: 3.0e4,
                tire_stiffness: 4.0e6,
                tire_damping: 0.0,
                roll_inertia: None,
            },
            Axle {
                offset: -1.5,
                mass: 1_600.0,
                suspension_stiffness: 3.8e6,
                suspension_damping: 6.0e4,
                tire_stiffness: 8.0e6,
                tire_damping: 0.0,
                roll_inertia: None,
            },
        ],
        given_axle_loads: None,
        roll_inertia: Some(2.4e4),
        suspension_track: None,
    }
}
