//! Guards against confident wrong answers (docs/model.md#checks,
//! docs/model.md#non-physical): unit slips give a
//! warning naming the key (an error with `--strict`), non-physical states
//! fail the scenario, the dead load and the axle-load description of a
//! truck follow closed-form statics, the recommended height names what
//! decided it.

mod common;
use bumpsweep::scenario::STANDARD_GRAVITY as G;
use bumpsweep::sweep::{limit, Sweep};
use common::*;
use std::process::Command;

fn simulate(text: &str, extra: &[&str]) -> (Option<i32>, String, String) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("slip.toml");
    std::fs::write(&file, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep")).arg("simulate").arg(&file).args(extra).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn replace(line_start: &str, with: &str) -> String {
    TBEAM
        .lines()
        .map(|l| if l.starts_with(line_start) { with.to_string() } else { l.to_string() })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn unit_slips_are_named_and_strict_refuses_them() {
    // The four slips of the user trial: I in mm⁴, the span in mm, the height
    // in cm, the design moment in kN·m.
    for (line, with, key) in [
        ("I = ", "I = 6.6275e10", "bridge.I"),
        ("span = ", "span = 19500.0", "bridge.span"),
        ("height = ", "height = 23.0", "bump.height"),
        ("design_moment = ", "design_moment = 1636.39", "bridge.design_moment"),
    ] {
        let text = replace(line, with);
        let (_, _, err) = simulate(&text, &[]);
        assert!(err.contains("warning: ") && err.contains(&format!("check `{key}`")), "{key}: {err}");
        let (code, out, err) = simulate(&text, &["--strict"]);
        assert_eq!(code, Some(2), "{key}: --strict exits 2: {err}");
        assert!(out.is_empty(), "{key}: no output under --strict");
        assert!(err.contains(&format!("`{key}`")) && err.contains("slip.toml"), "{key}: {err}");
    }
    // The bundled scenario is plausible: no warning, --strict runs.
    let (code, _, err) = simulate(TBEAM, &["--strict", "--json"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("warning"), "{err}");
}

#[test]
fn warnings_reach_the_summary_column() {
    let sc = scenario(TBEAM, &[("bridge.design_moment", "1636.39")]);
    let (m, r) = solve(&sc);
    let s = bumpsweep::Summary::new(&sc, &m, &r);
    assert!(s.warnings.contains("check `bridge.design_moment`"), "{}", s.warnings);
}

#[test]
fn non_physical_states_fail_by_name() {
    // A 23 m "obstacle" (cm typed as m) turns the linear body over in Stage I.
    let err = bumpsweep::run_scenario(&scenario(TBEAM, &[("bump.height", "23.0")]), "<test>", false).unwrap_err();
    assert!(err.to_string().starts_with("non-physical state"), "{err}");
    // A girder 1e4 × too flexible (I in dm⁴...): the rear axle sinks, the body turns over.
    let err = bumpsweep::run_scenario(&scenario(TBEAM, &[("bridge.I", "6.6275e-6")]), "<test>", false).unwrap_err();
    assert!(err.to_string().starts_with("non-physical state"), "{err}");
}

/// The studied girder's dead-load moment as its model answers it, N·m.
fn dead_load(sc: &bumpsweep::Scenario) -> f64 {
    let m = bumpsweep::Model::build(sc).expect("the model builds");
    m.bridge.dead_load_moment(sc.deck.girder, m.gravity)
}

#[test]
fn dead_load_is_the_uniform_load_moment() {
    let sc = scenario(TBEAM, &[]);
    let (l, x) = (19.5, 9.75);
    let q = 0.3902 * 2500.0 * G;
    assert!(rel(dead_load(&sc), q * x * (l - x) / 2.0) < 1e-14);
    let sc = scenario(TBEAM, &[("bridge.superimposed_dead_load", "4000.0"), ("output.x", "6.0")]);
    assert!(rel(dead_load(&sc), (q + 4000.0) * 6.0 * 13.5 / 2.0) < 1e-14);
    let sc = scenario(TBEAM, &[("bridge.dead_load_moment", "1.2e6")]);
    assert_eq!(dead_load(&sc), 1.2e6);
    let (m, r) = solve(&sc);
    let s = bumpsweep::Summary::new(&sc, &m, &r);
    assert!(rel(s.total_peak_moment_nm, 1.2e6 + s.peak_moment_nm) < 1e-15);
}

#[test]
fn the_total_basis_is_the_vehicle_basis_with_the_dead_load_taken_off() {
    let text = |basis: &str, target: f64| {
        format!(
            "{TBEAM}\n[sweep]\n\"bump.height\" = [0.0, 0.1]\n[limit]\ncriterion = \"moment\"\ntarget = {target}\n\
             moment_basis = \"{basis}\"\nbracket = [0.0, 0.6]\ntolerance = 1e-5\n"
        )
    };
    let dead = dead_load(&scenario(TBEAM, &[]));
    let design = 1.8e6;
    let total = Sweep::from_toml_str(&text("total", design), "t.toml").unwrap();
    let vehicle = Sweep::from_toml_str(&text("vehicle", design - dead), "v.toml").unwrap();
    let a = limit::search(&total, total.limit.as_ref().unwrap(), 0);
    let b = limit::search(&vehicle, vehicle.limit.as_ref().unwrap(), 0);
    assert!(a.limit_height.is_some(), "{}", a.status);
    assert_eq!(a.limit_height, b.limit_height);
    assert!(rel(a.dead_load_moment, dead) < 1e-15);
    // And it is lower than the paper's vehicle-only comparison with the same design moment.
    let paper = Sweep::from_toml_str(&text("vehicle", design), "p.toml").unwrap();
    let c = limit::search(&paper, paper.limit.as_ref().unwrap(), 0);
    assert!(c.limit_height.unwrap() > a.limit_height.unwrap());
}

#[test]
fn recommended_height_names_its_constraint() {
    let text = |extra: &str| {
        format!(
            "{TBEAM}\n[sweep]\n\"bump.height\" = [0.0, 0.1]\n[limit]\ntarget = \"design_moment\"\n\
             moment_basis = \"vehicle\"\nbracket = [0.0, 0.4]\ntolerance = 1e-4\nmin_signal = {{ strain = 5.0e-6 }}\n{extra}"
        )
    };
    let run = |extra: &str| {
        let s = Sweep::from_toml_str(&text(extra), "r.toml").unwrap();
        limit::search(&s, s.limit.as_ref().unwrap(), 0)
    };
    // A 5 µε threshold is reached at a few mm: the signal decides.
    let r = run("");
    assert_eq!(r.recommended_by, "signal", "{r:?}");
    let (hs, hu) = (r.signal_height.unwrap(), r.min_useful_height.unwrap());
    assert!(hu < hs && r.recommended_height == Some(hs));
    let sig = r.signal_at_recommended.unwrap();
    assert!(sig >= 2.0 * 5.0e-6 * (1.0 - 1e-3), "signal {sig} at the recommended height");
    // The lift-off onset of this truck (the front axle leaves the deck at 23 cm: docs/examples.md) caps a high threshold.
    let r = run("signal_margin = 100.0\n");
    let onset = r.liftoff_onset.expect("the front axle lifts off in the bracket");
    assert!(r.recommended_by == "liftoff" || r.recommended_by == "max_height", "{r:?}");
    let cap = (onset - 1e-4).min(0.15).min(0.9 * r.limit_height.unwrap_or(f64::INFINITY));
    assert_eq!(r.recommended_height, Some(cap));
    assert!(r.status.starts_with("signal margin not reached"), "{}", r.status);
    // A practical maximum below the signal height: none, and why.
    let r = run("max_height = 0.001\n");
    assert!(r.recommended_height.is_none() && r.recommended_by.starts_with("none: the minimum useful height"), "{r:?}");
}

#[test]
fn axle_loads_describe_the_truck() {
    // tbeam-36t by its axle loads: the derived body reproduces them exactly
    // on rigid ground (two axles: statically determinate) and on the deck.
    let (p1, p2) = (1.255e5, 2.511e5);
    let text = TBEAM.replace("preset = \"tbeam-36t\"", "pitch_inertia = 65600.0\ntrack = 1.8").replace(
        "[bump]",
        &format!(
            "[[vehicle.axles]]\nload = {p1}\nposition = 0.0\nmass = 800.0\nsuspension_stiffness = 1.9e6\n\
             tire_stiffness = 4.0e6\n[[vehicle.axles]]\nload = {p2}\nposition = 4.5\nmass = 1600.0\n\
             suspension_stiffness = 3.8e6\ntire_stiffness = 8.0e6\n[bump]"
        ),
    );
    let sc = bumpsweep::Scenario::from_toml_str(&text, "loads.toml").unwrap_or_else(|e| panic!("{e}"));
    assert!(rel(sc.vehicle.gross_mass() * G, p1 + p2) < 1e-14);
    // CG where the sprung loads balance: a_1 (p1 - m1 g) = -a_2 (p2 - m2 g), a_1 - a_2 = 4.5.
    let (s1, s2) = (p1 - 800.0 * G, p2 - 1600.0 * G);
    assert!((sc.vehicle.axles[0].offset - 4.5 * s2 / (s1 + s2)).abs() < 1e-12);
    for (got, want) in sc.vehicle.rigid_ground_axle_loads(G).iter().zip([p1, p2]) {
        assert!(rel(*got, want) < 1e-12, "{got} vs {want}");
    }
    let (_, r) = solve(&sc);
    for (got, want) in r.static_tire_forces.iter().zip([p1, p2]) {
        assert!(rel(*got, want) < 1e-9, "on the deck: {got} vs {want}");
    }
    // Half given is an error naming the key.
    let half = text.replacen("position = 4.5\n", "", 1);
    let e = bumpsweep::Scenario::from_toml_str(&half, "loads.toml").unwrap_err();
    assert_eq!(e.key, "vehicle.axles[2].position", "{e}");
}

#[test]
fn three_axle_loads_sum_to_the_gross_weight() {
    let sc = bumpsweep::Scenario::from_table_ignoring(
        &include_str!("../sweeps/slab13m-3axle-damped.toml").parse().unwrap(),
        "slab13m",
        &["sweep", "limit"],
    )
    .unwrap();
    let given = sc.vehicle.given_axle_loads.clone().unwrap();
    let got = sc.vehicle.rigid_ground_axle_loads(G);
    let (a, b): (f64, f64) = (given.iter().sum(), got.iter().sum());
    assert!(rel(a, b) < 1e-12 && rel(b, sc.vehicle.gross_mass() * G) < 1e-12);
    // The moment about the front axle balances too (the CG is where the given loads put it).
    let pos = [0.0, 3.8, 5.15];
    let m_given: f64 = given.iter().zip(pos).map(|(p, x)| p * x).sum();
    let m_got: f64 = got.iter().zip(pos).map(|(p, x)| p * x).sum();
    assert!(rel(m_given, m_got) < 1e-12);
}

#[test]
fn a_truck_beyond_the_deck_is_refused() {
    let e = bumpsweep::Scenario::from_toml_str(&replace("lateral = ", "lateral = 7.0"), "wide.toml").unwrap_err();
    assert_eq!(e.key, "bump.lateral", "{e}");
    assert!(e.message.contains("beyond the deck"), "{e}");
}

/// The tbeam-36t truck described by its weighbridge axle loads `p1`, `p2` (N),
/// the front axle's tire stiffness `kt1` (N/m).
fn by_loads(p1: f64, p2: f64, kt1: f64) -> String {
    TBEAM.replace("preset = \"tbeam-36t\"", "pitch_inertia = 65600.0\ntrack = 1.8").replace(
        "[bump]",
        &format!(
            "[[vehicle.axles]]\nload = {p1:e}\nposition = 0.0\nmass = 800.0\nsuspension_stiffness = 1.9e6\n\
             tire_stiffness = {kt1:e}\n[[vehicle.axles]]\nload = {p2:e}\nposition = 4.5\nmass = 1600.0\n\
             suspension_stiffness = 3.8e6\ntire_stiffness = 8.0e6\n[bump]"
        ),
    )
}

/// The `check `KEY`` names of the warnings on stderr, in order.
fn warned_keys(err: &str) -> Vec<String> {
    err.lines()
        .filter_map(|l| l.split_once("check `").and_then(|(_, r)| r.split_once('`')).map(|(k, _)| k.to_string()))
        .collect()
}

#[test]
fn implausible_trucks_are_blamed_on_the_load() {
    // The user trial's truck: axle loads of 1,200 and 1,260 kN (a digit too many).
    let (p1, p2) = (1.2e6, 1.26e6);
    let (code, _, err) = simulate(&by_loads(p1, p2, 4.0e6), &["--json"]);
    assert_eq!(code, Some(0), "{err}");
    let keys = warned_keys(&err);
    assert_eq!(keys, ["vehicle.axles.load", "vehicle.axles.1.load", "vehicle.axles.2.load"], "{err}");
    // The numbers (gross in t from the loads, each axle in kN and t) and the source.
    let gross_t = (p1 + p2) / G / 1e3;
    let line = |k: &str| err.lines().find(|l| l.contains(&format!("check `{k}`"))).unwrap().to_string();
    let g = line("vehicle.axles.load");
    assert!(g.contains(&format!("gross mass {gross_t:.1} t on 2 axles")) && g.contains("250.9 t"), "{g}");
    assert!(g.contains("above 54 t") && g.contains("EU Directive 96/53/EC") && g.contains("18 t"), "{g}");
    let a = line("vehicle.axles.1.load");
    assert!(a.contains(&format!("{:.1} kN ({:.1} t)", p1 / 1e3, p1 / G / 1e3)) && a.contains("122.4 t"), "{a}");
    assert!(a.contains("above 34.5 t") && a.contains("11.5 t") && a.contains("96/53/EC"), "{a}");
    // Neither the tires (300 mm compression at this load) nor the design moment are blamed.
    assert!(!err.contains("tire_stiffness") && !err.contains("design_moment"), "{err}");
    // --strict refuses on the first, naming the key and the file, with nothing on stdout.
    let (code, out, err) = simulate(&by_loads(p1, p2, 4.0e6), &["--strict"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(out.is_empty(), "{out}");
    assert!(err.contains("`vehicle.axles.load`") && err.contains("slip.toml") && err.contains("--strict"), "{err}");

    // The same truck with plausible loads (the preset's, 125.6 / 251.1 kN): no warning, --strict runs.
    let (code, _, err) = simulate(&by_loads(1.255e5, 2.511e5, 4.0e6), &["--strict", "--json"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(warned_keys(&err).is_empty(), "{err}");
    // A tire stiffness in kN/m with plausible loads is still the tire's.
    let (_, _, err) = simulate(&by_loads(1.255e5, 2.511e5, 4.0e3), &["--json"]);
    assert_eq!(warned_keys(&err), ["vehicle.axles.tire_stiffness"], "{err}");
    // Both slips: the loads first, and the tire still (its compression is absurd at any plausible load).
    let (_, _, err) = simulate(&by_loads(p1, p2, 4.0e3), &["--json"]);
    let keys = warned_keys(&err);
    assert_eq!(keys[..3], ["vehicle.axles.load", "vehicle.axles.1.load", "vehicle.axles.2.load"], "{err}");
    assert_eq!(keys[3..], ["vehicle.axles.tire_stiffness"], "{err}");
    assert!(line_of(&err, "tire_stiffness").contains("check the loads first"), "{err}");
}

fn line_of(err: &str, key: &str) -> String {
    err.lines().find(|l| l.contains(&format!("check `vehicle.axles.{key}`"))).unwrap_or_default().to_string()
}

#[test]
fn a_body_mass_slip_is_named_by_the_body_mass() {
    // The preset's body 10 × too heavy: one warning on vehicle.body_mass, listing the axle loads.
    let text = TBEAM.replace("preset = \"tbeam-36t\"", "preset = \"tbeam-36t\"\nbody_mass = 360000.0");
    let (_, _, err) = simulate(&text, &["--json"]);
    assert_eq!(warned_keys(&err), ["vehicle.body_mass"], "{err}");
    let gross_t = (360_000.0 + 800.0 + 1_600.0) / 1e3;
    assert!(err.contains(&format!("gross mass {gross_t:.1} t on 2 axles")) && err.contains("kg"), "{err}");
    let (code, out, err) = simulate(&text, &["--strict"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(out.is_empty() && err.contains("`vehicle.body_mass`") && err.contains("slip.toml"), "{err}");
    // In tonnes instead of kg: below a light goods vehicle's 3.5 t.
    let text = TBEAM.replace("preset = \"tbeam-36t\"", "preset = \"tbeam-36t\"\nbody_mass = 36.0");
    let (_, _, err) = simulate(&text, &["--json"]);
    assert_eq!(warned_keys(&err).first().map(String::as_str), Some("vehicle.body_mass"), "{err}");
    assert!(err.contains(&format!("gross mass {:.3} t", (36.0 + 2_400.0) / 1e3)) && err.contains("3.5 t"), "{err}");
}

#[test]
fn run_strict_refuses_an_implausible_truck_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("heavy.toml");
    std::fs::write(&file, format!("{}\n[sweep]\n\"bump.height\" = [0.0, 0.1]\n", by_loads(1.2e6, 1.26e6, 4.0e6)))
        .unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--strict", "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`vehicle.axles.load`") && err.contains("heavy.toml") && err.contains("250.9 t"), "{err}");
    assert!(!out.exists(), "nothing written under --strict");
    // Without --strict the run goes on and says why the truck looks wrong.
    let o = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("warning: ") && err.contains("check `vehicle.axles.1.load`"), "{err}");
    assert!(!err.contains("tire_stiffness"), "{err}");
}
