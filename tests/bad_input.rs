//! Every kind of bad input: a non-zero exit, one message that names the file
//! and the key, no panic, no output file.

mod common;
use std::path::Path;
use std::process::Command;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// TBEAM with one key set (TOML value text) or removed (`None`).
fn variant(key: &str, value: Option<&str>) -> String {
    variant_of(common::TBEAM, key, value)
}

/// `base` with one key set (TOML value text) or removed (`None`).
fn variant_of(base: &str, key: &str, value: Option<&str>) -> String {
    let mut t: toml::Table = base.parse().unwrap();
    match value {
        Some(v) => {
            let val: toml::Table = format!("x = {v}").parse().unwrap();
            bumpsweep::scenario::set_dotted(&mut t, key, val["x"].clone()).unwrap();
        }
        None => {
            let (table, k) = key.split_once('.').unwrap();
            t[table].as_table_mut().unwrap().remove(k);
        }
    }
    toml::to_string(&t).unwrap()
}

/// Runs `simulate` on `text`; asserts a clean failure naming `key`; returns the message.
fn fails(text: &str, key: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "bad.toml", text);
    let hist = dir.path().join("h.parquet");
    let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["simulate", file.to_str().unwrap(), "--history", hist.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success(), "must fail for {key}");
    assert_ne!(out.status.code(), Some(101), "panicked: {err}");
    assert!(out.stdout.is_empty(), "no partial output on stdout");
    assert_eq!(err.trim_end().lines().count(), 1, "one message: {err}");
    assert!(err.contains("bad.toml"), "names the file: {err}");
    if !key.is_empty() {
        assert!(err.contains(&format!("`{key}`")), "names `{key}`: {err}");
    }
    assert!(!hist.exists(), "no history written");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing else written");
    err
}

#[test]
fn the_base_scenario_is_valid() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "ok.toml", &variant("bump.height", Some("0.1")));
    let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["simulate", file.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "ok");
}

#[test]
fn unknown_keys() {
    let e = fails(&variant("bridge.spann", Some("20.0")), "bridge.spann");
    assert!(e.contains("unknown key"));
    fails(&variant("solver.tend", Some("2.0")), "solver.tend");
    fails(&variant("vehicle.axles", Some("[{masss = 3.0}]")), "vehicle.axles[1].masss");
    fails(&format!("{}\n[extra]\na = 1\n", common::TBEAM), "extra");
}

#[test]
fn missing_required_keys() {
    fails(&variant("bridge.span", None), "bridge.span");
    fails(&variant("bridge.damping_ratio", None), "bridge.damping_ratio");
    fails(&variant("deck.girder", None), "deck.girder");
    fails(&variant("bump.axles", None), "bump.axles");
    fails(&variant("bump.height", None), "bump.height");
}

#[test]
fn wrong_types() {
    fails(&variant("bridge.span", Some("\"19.5\"")), "bridge.span");
    fails(&variant("bridge.modes", Some("1.5")), "bridge.modes");
    fails(&variant("bump.axles", Some("2")), "bump.axles");
    fails(&variant("solver.method", Some("\"euler\"")), "solver.method");
    fails(&variant("deck.method", Some("\"guess\"")), "deck.method");
}

#[test]
fn nan_and_infinite_numbers() {
    fails(&variant("bridge.span", Some("nan")), "bridge.span");
    fails(&variant("bump.height", Some("inf")), "bump.height");
    fails(&variant("vehicle.body_mass", Some("-inf")), "vehicle.body_mass");
}

#[test]
fn non_positive_physical_values() {
    fails(&variant("vehicle.body_mass", Some("-36000.0")), "vehicle.body_mass");
    fails(&variant("vehicle.axles", Some("[{tire_stiffness = 0.0}]")), "vehicle.axles[1].tire_stiffness");
    fails(&variant("vehicle.axles", Some("[{mass = 0.0}]")), "vehicle.axles[1].mass");
    fails(&variant("bridge.span", Some("0.0")), "bridge.span");
    fails(&variant("bridge.E", Some("-1.0")), "bridge.E");
    fails(&variant("bump.height", Some("-0.05")), "bump.height");
}

#[test]
fn damping_outside_the_unit_interval() {
    fails(&variant("bridge.damping_ratio", Some("1.0")), "bridge.damping_ratio");
    fails(&variant("bridge.damping_ratio", Some("-0.01")), "bridge.damping_ratio");
}

#[test]
fn geometry_out_of_range() {
    fails(&variant("deck.girder", Some("6")), "deck.girder");
    fails(&variant("deck.girder", Some("0")), "deck.girder");
    let e = fails(&variant("bump.axles", Some("[3]")), "bump.axles");
    assert!(e.contains("axle 3 does not exist"));
    let e = fails(&variant("bump.x", Some("25.0")), "bump.x");
    assert!(e.contains("off the bridge"));
    fails(&variant("output.x", Some("30.0")), "output.x");
    fails(&variant("output.x", Some("0.0")), "output.x");
}

#[test]
fn rk4_step_too_large_says_so_and_suggests_one() {
    let mut t: toml::Table = variant("solver.method", Some("\"rk4\"")).parse().unwrap();
    bumpsweep::scenario::set_dotted(&mut t, "bridge.modes", toml::Value::Integer(40)).unwrap();
    let e = fails(&toml::to_string(&t).unwrap(), "solver.dt");
    assert!(e.contains("stability") && e.contains("use dt ="), "{e}");
}

#[test]
fn not_toml_and_missing_file() {
    let e = fails("[bridge\nspan = 3", "");
    assert!(e.contains("not valid TOML at line 1"), "{e}");
    let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep")).args(["simulate", "/nonexistent/x.toml"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.toml"));
}

#[test]
fn counts_and_magnitudes_are_bounded() {
    // Found by a user trial: an 800 GB allocation, a wrapped axis count, a
    // silent girder 1.
    let e = fails(&variant("deck.girders", Some("99999999999")), "deck.girders");
    assert!(e.contains("between 2 and"), "{e}");
    let text = format!("{}\n[sweep]\n\"bump.height\" = {{ from = 0.0, to = 0.2, step = 1e-320 }}\n", common::TBEAM);
    let e = bumpsweep::sweep::Sweep::from_toml_str(&text, "s.toml").expect_err("refused");
    assert_eq!(e.key, "sweep.bump.height");
    assert!(e.message.contains("more than"), "{e}");
    let given = common::SIMPLE.replace("eta = 1.0", "eta = 1.0\ngirder = 0");
    fails(&given, "deck.girder");
    fails(&variant("vehicle.axles", Some("[{offset = -1e308}]")), "vehicle.axles[1].offset");
    fails(&variant("vehicle.axles", Some("[{offset = 1000.0}, {}]")), "vehicle.axles[1].offset");
    let e = fails(&variant("bump.lateral", Some("-3.0")), "bump.lateral");
    assert!(e.contains("beyond the deck") && e.contains("give deck.overhang ≥ 3.900 m"), "{e}");
    // The deck's edge is an input of every method, and validated.
    let e = fails(&variant("deck.overhang", Some("-0.1")), "deck.overhang");
    assert!(e.contains("must be >= 0"), "{e}");
    fails(&variant("deck.overhang", Some("\"wide\"")), "deck.overhang");
}

/// The T-beam deck of the space model with one key set or removed.
fn deck_variant(key: &str, value: Option<&str>) -> String {
    variant_of(include_str!("../sweeps/tbeam-deck-20m.toml"), key, value)
}

#[test]
fn space_model_keys_are_validated() {
    // The base deck is valid.
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "deck.toml", &deck_variant("bump.height", Some("0.05")));
    let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["simulate", file.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["girders"].as_array().map(|a| a.len()), Some(5), "one object per girder");
    assert!(json["governing_girder"].as_u64().is_some());

    fails(&deck_variant("vehicle.roll_inertia", Some("-2.4e4")), "vehicle.roll_inertia");
    fails(&deck_variant("vehicle.axles", Some("[{roll_inertia = 0.0}, {}]")), "vehicle.axles[1].roll_inertia");
    fails(&deck_variant("deck.slab_thickness", None), "deck.slab_thickness");
    fails(&deck_variant("deck.connection", Some("\"glued\"")), "deck.connection");
    fails(&deck_variant("deck.slab_thickness", Some("-0.12")), "deck.slab_thickness");
    fails(&deck_variant("deck.IT", None), "deck.IT");
    fails(&deck_variant("deck.polar_mass", Some("[208.0, 208.0]")), "deck.polar_mass");
    fails(&deck_variant("deck.eta", Some("0.5")), "deck.eta");
    fails(&deck_variant("deck.gamma", Some("0.02")), "deck.gamma");
    fails(&deck_variant("bump.sides", Some("\"up\"")), "bump.sides");
    fails(&deck_variant("bump.lateral", Some("-0.5")), "bump.lateral");
    fails(&deck_variant("bump.lateral", Some("6.5")), "bump.lateral");
    fails(&deck_variant("bridge.residual_flexibility", Some("true")), "bridge.residual_flexibility");
    fails(&deck_variant("bridge.max_frequency_hz", Some("-5.0")), "bridge.max_frequency_hz");
    fails(&deck_variant("bridge.modes", Some("41")), "bridge.modes");
    // A harmonic-only key with an η method.
    fails(&variant("deck.connection", Some("\"slab\"")), "deck.connection");
    fails(&variant("deck.polar_mass", Some("208.0")), "deck.polar_mass");
    fails(&variant("vehicle.roll_inertia", Some("2.4e4")), "vehicle.roll_inertia");
    fails(&variant("bump.sides", Some("\"left\"")), "bump.sides");
    fails(&variant("bridge.max_frequency_hz", Some("100.0")), "bridge.max_frequency_hz");
}

#[test]
fn limit_girder_is_validated() {
    let run = |text: &str| {
        let dir = tempfile::tempdir().unwrap();
        let file = write(dir.path(), "s.toml", text);
        let out_dir = dir.path().join("out");
        let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
            .args(["limit", file.to_str().unwrap(), "--out", out_dir.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(!out.status.success());
        assert!(!out_dir.join("limits.parquet").exists(), "nothing written");
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let sweep = "\n[sweep]\n\"bump.height\" = [0.0, 0.1]\n[limit]\nbracket = [0.0, 0.3]\n";
    let e = run(&format!("{}{sweep}girder = 7\n", deck_variant("bump.height", Some("0.1"))));
    assert!(e.contains("`limit.girder`") && e.contains("between 1 and 5"), "{e}");
    let e = run(&format!("{}{sweep}girder = 2\n", variant("bump.height", Some("0.1"))));
    assert!(e.contains("`limit.girder`") && e.contains("harmonic"), "{e}");
}
