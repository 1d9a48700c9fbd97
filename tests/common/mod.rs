//! Named oracle scenarios shared by the tests and benches (diffsol's habit):
//! each is a TOML text plus dotted overrides, so a test reads like the
//! scenario file an engineer would write.
#![allow(dead_code)]

use bumpsweep::scenario::{set_dotted, Scenario};
use bumpsweep::{run_scenario, Model, Response};

/// The paper's 20 m T-beam with the `tbeam-36t` truck (sweeps/tbeam-20m.toml).
pub const TBEAM: &str = include_str!("../../sweeps/tbeam-20m.toml");

/// The three-axle truck on the 16 m hollow-slab span.
pub const TRUCK3: &str = include_str!("../../sweeps/truck-3axle-slab16m.toml");

/// Parses `base` and applies `overrides` (dotted key, TOML value text, or
/// `"!remove"` to delete a key of a top-level table).
pub fn scenario(base: &str, overrides: &[(&str, &str)]) -> Scenario {
    let mut table: toml::Table = base.parse().expect("base scenario parses");
    for (k, v) in overrides {
        if *v == "!remove" {
            let (t, key) = k.rsplit_once('.').expect("dotted key");
            table[t].as_table_mut().expect("table").remove(key);
            continue;
        }
        let value: toml::Table = format!("x = {v}").parse().expect("override value parses");
        set_dotted(&mut table, k, value["x"].clone()).expect("override applies");
    }
    Scenario::from_table(&table, "<test>").unwrap_or_else(|e| panic!("{e}"))
}

/// Solves a scenario (no history).
pub fn solve(sc: &Scenario) -> (Model, Response) {
    run_scenario(sc, "<test>", false).unwrap_or_else(|e| panic!("{e}"))
}

/// Solves a scenario with its time history.
pub fn solve_history(sc: &Scenario) -> (Model, Response) {
    run_scenario(sc, "<test>", true).unwrap_or_else(|e| panic!("{e}"))
}

/// Relative difference.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// A minimal girder with a two-axle vehicle, every key explicit.
pub const SIMPLE: &str = r#"
[bridge]
span = 10.0
EI = 2.0e9
mass_per_length = 2000.0
damping_ratio = 0.0
modes = 10
y_bottom = 0.5

[deck]
method = "given"
eta = 1.0

[vehicle]
body_mass = 20000.0
pitch_inertia = 40000.0
[[vehicle.axles]]
offset = 3.0
mass = 600.0
suspension_stiffness = 1.5e6
tire_stiffness = 3.0e6
[[vehicle.axles]]
offset = -3.0
mass = 600.0
suspension_stiffness = 1.5e6
tire_stiffness = 3.0e6

[bump]
height = 0.0
axles = [2]
x = 5.0

[solver]
t_end = 1.0
"#;
