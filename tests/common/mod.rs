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

/// The largest distance from an eigenvalue of `reference` to the nearest of
/// `a`'s, as a fraction of `reference`'s largest modulus.
pub fn eigenvalue_gap(a: &bumpsweep::solver::lti::ModalSystem, reference: &bumpsweep::solver::lti::ModalSystem) -> f64 {
    let scale = reference.lam.iter().fold(0.0f64, |m, l| m.max(l.norm()));
    let mut worst = 0.0f64;
    for l in &reference.lam {
        let d = a.lam.iter().map(|x| (x - l).norm()).fold(f64::INFINITY, f64::min);
        worst = worst.max(d / scale);
    }
    worst
}

/// The closed-form responses of `a` and `reference` from one state (the
/// Stage I static state under a 10 cm obstacle, with an arbitrary
/// velocity), every output and its first two derivatives at five instants:
/// asserts each within `tol` of the output's own scale (its terms' sizes
/// at τ) and returns the largest such difference.
pub fn response_gap(
    model: &Model,
    a: &bumpsweep::solver::lti::ModalSystem,
    reference: &bumpsweep::solver::lti::ModalSystem,
    tol: f64,
    label: &str,
) -> f64 {
    let u0 = model.static_solution(model.all_contact(), 0.10).unwrap();
    let v0: Vec<f64> = (0..model.ndof).map(|i| 0.05 * ((i * 7 % 5) as f64 - 2.0)).collect();
    let (mut s1, mut s2) = (Default::default(), Default::default());
    a.start(&u0, &v0, &mut s1);
    reference.start(&u0, &v0, &mut s2);
    let mut worst = 0.0f64;
    for tau in [0.0, 0.0137, 0.21, 0.77, 2.5] {
        let (mut z1, mut z2) = (Vec::new(), Vec::new());
        s1.exps(tau, &mut z1);
        s2.exps(tau, &mut z2);
        for q in 0..s1.n_out {
            for d in 0..3 {
                let (x, y) = (s1.eval(q, d, tau, &z1), s2.eval(q, d, tau, &z2));
                let sc = s2.envelope_unit(q, d).max(y.abs()).max(1e-300);
                worst = worst.max((x - y).abs() / sc);
                assert!(
                    (x - y).abs() <= tol * sc,
                    "{label}, output {q} d{d} at τ = {tau}: {x} vs {y} ({:.1e})",
                    (x - y).abs() / sc
                );
            }
        }
    }
    worst
}
