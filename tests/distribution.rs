//! Transverse distribution against the published textbook numbers of
//! docs/model.md#published-distribution (《桥梁工程》, examples 2-4-2 to 2-4-6), and wheel lines
//! outside the outer girder (`deck.overhang`) against the closed forms.

mod common;

use bumpsweep::model::distribution::{self, hinged_plate_shares, torsion_beta};
use bumpsweep::scenario::{BridgeSpec, DistributionMethod};
use std::process::Command;

/// An η method on a deck, as the textbook examples state it.
struct Deck {
    method: DistributionMethod,
    positions: Vec<f64>,
    girder: usize,
}

fn ordinate(d: &Deck, i: usize, e: f64) -> f64 {
    distribution::ordinate(&d.method, &d.positions, i, e)
}

fn coefficient(d: &Deck, lateral: f64, track: f64) -> f64 {
    distribution::coefficient(&d.method, &d.positions, d.girder, lateral, track)
}

fn tbeam_deck(method: DistributionMethod) -> Deck {
    Deck { method, positions: (0..5).map(|j| j as f64 * 1.6).collect(), girder: 0 }
}

fn rigid() -> Deck {
    tbeam_deck(DistributionMethod::EccentricCompression { inertia: vec![0.066275; 5] })
}

fn torsion() -> Deck {
    tbeam_deck(DistributionMethod::EccentricCompressionTorsion {
        inertia: vec![0.066275; 5],
        torsion: vec![2.8005e-3; 5],
        e: 3.25e10,
        g: 0.4 * 3.25e10,
        span: 19.5,
    })
}

fn mean_over(deck: &Deck, wheel_lines: &[f64]) -> f64 {
    0.5 * wheel_lines.iter().map(|e| ordinate(deck, deck.girder, *e)).sum::<f64>()
}

#[test]
fn eccentric_compression_textbook() {
    let d = rigid();
    assert!((ordinate(&d, 0, 0.0) - 0.60).abs() < 1e-12);
    assert!((ordinate(&d, 0, 6.4) + 0.20).abs() < 1e-12);
    assert!(ordinate(&d, 0, 4.80).abs() < 1e-12, "influence line zero 4.80 m from girder 1");
    // Two trucks, wheel lines 0.2, 2.0, 3.3, 5.1 m from girder 1: m_cq = 0.538.
    assert!((mean_over(&d, &[0.2, 2.0, 3.3, 5.1]) - 0.538).abs() < 5e-4);
    // One truck at the curb (centreline 1.1 m, track 1.8 m): 0.4625.
    assert!((coefficient(&d, 1.1, 1.8) - 0.4625).abs() < 1e-12);
}

#[test]
fn torsion_corrected_textbook() {
    let beta = torsion_beta(&[0.0, 1.6, 3.2, 4.8, 6.4], &[0.066275; 5], &[2.8005e-3; 5], 3.25e10, 1.3e10, 19.5);
    assert!((beta - 0.905).abs() < 5e-4, "β = {beta} (the textbook prints 0.877, which its formula does not give)");
    let d = torsion();
    assert!((ordinate(&d, 0, 0.0) - 0.562).abs() < 5e-4);
    assert!((mean_over(&d, &[0.2, 2.0, 3.3, 5.1]) - 0.524).abs() < 5e-4);
    // (0.4 + 0.525 β) / 2 with β = 0.9053: 0.43765, printed 0.4377.
    assert!((coefficient(&d, 1.1, 1.8) - 0.4377).abs() < 1e-4);
}

#[test]
fn lever_principle_textbook() {
    let d = tbeam_deck(DistributionMethod::Lever);
    // 0.875 / 2 = 0.4375, printed 0.438.
    assert!((coefficient(&d, 1.1, 1.8) - 0.4375).abs() < 1e-12);
    // Edge cantilever: a load 0.3 m outside girder 1 gives 1 + 0.3/1.6.
    assert!((ordinate(&d, 0, -0.3) - (1.0 + 0.3 / 1.6)).abs() < 1e-12);
    assert!((ordinate(&d, 2, 2.4) - 0.5).abs() < 1e-12);
}

#[test]
fn hinged_plate_textbook_tables() {
    let tables: [(f64, usize, [f64; 9]); 3] = [
        (0.02, 0, [236., 194., 147., 113., 88., 70., 57., 49., 46.]),
        (0.02, 4, [88., 95., 110., 134., 148., 134., 110., 95., 88.]),
        (0.04, 0, [306., 232., 155., 104., 70., 48., 35., 26., 23.]),
    ];
    for (gamma, p, table) in tables {
        let s = hinged_plate_shares(9, gamma, p);
        for (j, (x, y)) in s.iter().zip(table).enumerate() {
            assert!((1000.0 * x - y).abs() <= 0.55, "γ = {gamma}, load on slab {}: slab {} {x} vs {y}", p + 1, j + 1);
        }
    }
}

#[test]
fn hinged_plate_gamma_of_example_2_4_5() {
    // l = 12.6 m, b = 1.0 m, I = 1.391e10 mm⁴, IT = 2.371e10 mm⁴; textbook γ = 0.0214 (G = E / 2.35).
    let toml = r#"
[bridge]
span = 12.6
E = 3.25e10
I = 0.01391
mass_per_length = 1000.0
damping_ratio = 0.02
[deck]
method = "hinged-plate"
girders = 9
spacing = 1.0
girder = 1
IT = 0.02371
G = 1.382978723404255e10
[vehicle]
preset = "tbeam-36t"
[bump]
height = 0.1
axles = [2]
lateral = 0.9
"#;
    let sc = bumpsweep::Scenario::from_toml_str(toml, "<test>").unwrap();
    let BridgeSpec::Girder(DistributionMethod::HingedPlate { gamma }) = sc.bridge_model else { panic!() };
    assert!((gamma - 0.0214).abs() < 1e-4, "γ = {gamma}");
}

#[test]
fn ordinates_sum_to_one_and_are_reciprocal() {
    let decks = [
        rigid(),
        torsion(),
        tbeam_deck(DistributionMethod::Lever),
        Deck {
            method: DistributionMethod::HingedPlate { gamma: 0.0137 },
            positions: (0..11).map(|j| j as f64).collect(),
            girder: 0,
        },
    ];
    for d in &decks {
        let n = d.positions.len();
        for e in [-0.5, 0.0, 0.37, 1.6, 2.9, 4.1, 6.4, 7.0, 9.99] {
            let s: f64 = (0..n).map(|i| ordinate(d, i, e)).sum();
            assert!((s - 1.0).abs() < 1e-12, "{:?} at e = {e}: Σ = {s}", d.method);
        }
        // Reciprocity (equal girders): η_i at girder j = η_j at girder i.
        for i in 0..n {
            for j in 0..n {
                let (a, b) = (ordinate(d, i, d.positions[j]), ordinate(d, j, d.positions[i]));
                assert!((a - b).abs() < 1e-12, "{:?}: η_{i}{j} = {a}, η_{j}{i} = {b}", d.method);
            }
        }
    }
}

/// `bumpsweep simulate --json` on `text`: exit code, the summary (if any), stderr.
fn simulate(text: &str) -> (Option<i32>, Option<serde_json::Value>, String) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("deck.toml");
    std::fs::write(&file, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep")).arg("simulate").arg(&file).arg("--json").output().unwrap();
    let json = serde_json::from_slice(&out.stdout).ok();
    (out.status.code(), json, String::from_utf8_lossy(&out.stderr).into())
}

/// sweeps/tbeam-20m.toml with the truck centred over girder 1 (the paper's
/// position: wheel lines at ±0.9 m, beyond half a spacing outside girder 1),
/// `deck` lines replacing the method's, `overhang` added when given.
fn over_girder_1(method_lines: &str, overhang: Option<f64>) -> String {
    let base = common::TBEAM.replace("lateral = 1.1 ", "lateral = 0.0 ");
    let mut out = Vec::new();
    let mut in_deck = false;
    for line in base.lines() {
        if line.starts_with('[') {
            in_deck = line == "[deck]";
            out.push(line.to_string());
            if in_deck {
                out.push(method_lines.to_string());
                out.push("girders = 5\nspacing = 1.6\ngirder = 1".into());
                if let Some(o) = overhang {
                    out.push(format!("overhang = {o}"));
                }
            }
            continue;
        }
        if !in_deck {
            out.push(line.to_string());
        }
    }
    out.join("\n")
}

/// Eccentric compression in closed form for equal girders at `y` (m): the
/// ordinate of girder `i` under a unit load at `e`, the eccentric term
/// scaled by `beta` (1: rigid cross beams).
fn eccentric_closed_form(y: &[f64], i: usize, e: f64, beta: f64) -> f64 {
    let n = y.len() as f64;
    let c = y.iter().sum::<f64>() / n;
    let sum_a2: f64 = y.iter().map(|p| (p - c) * (p - c)).sum();
    1.0 / n + beta * (e - c) * (y[i] - c) / sum_a2
}

#[test]
fn the_truck_centred_over_girder_1_needs_the_overhang() {
    let y = [0.0, 1.6, 3.2, 4.8, 6.4];
    let track = 1.8; // tbeam-36t
    let wheels = [-track / 2.0, track / 2.0];
    let torsion_lines = "method = \"eccentric-compression-torsion\"\nIT = 2.8005e-3\nG = 1.3e10";
    // Without deck.overhang the wheel line at -0.9 m is beyond the default
    // edge (half a spacing, -0.8 m): refused, naming the key that fixes it.
    let (code, json, err) = simulate(&over_girder_1(torsion_lines, None));
    assert_eq!(code, Some(2), "{err}");
    assert!(json.is_none());
    assert!(err.contains("deck.toml") && err.contains("`bump.lateral`"), "{err}");
    assert!(err.contains("beyond the deck [-0.800, 7.200] m") && err.contains("give deck.overhang ≥ 0.900 m"), "{err}");
    // An overhang short of the wheel line is refused the same way.
    let (code, _, err) = simulate(&over_girder_1(torsion_lines, Some(0.85)));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("deck.overhang = 0.85 m") && err.contains("deck.overhang ≥ 0.900 m"), "{err}");

    // With the deck's real edge (1.0 m beyond girder 1) it runs, for every η method.
    // Torsion-corrected eccentric compression: β by its formula, here from the inputs.
    let (e_mod, g_mod, l, it, i) = (3.25e10, 1.3e10, 19.5, 2.8005e-3, 0.066275);
    let sum_a2: f64 = y.iter().map(|p| (p - 3.2f64).powi(2)).sum();
    let beta = 1.0 / (1.0 + g_mod * l * l * 5.0 * it / (12.0 * e_mod * sum_a2 * i));
    let rigid_lines = "method = \"eccentric-compression\"";
    let cases = [
        (torsion_lines, 0.5 * wheels.iter().map(|e| eccentric_closed_form(&y, 0, *e, beta)).sum::<f64>()),
        (rigid_lines, 0.5 * wheels.iter().map(|e| eccentric_closed_form(&y, 0, *e, 1.0)).sum::<f64>()),
        // Lever rule: the lever arm extends over the cantilever, 1 + 0.9/1.6 and 1 − 0.9/1.6.
        ("method = \"lever\"", 0.5 * ((1.0 + 0.9 / 1.6) + (1.0 - 0.9 / 1.6))),
    ];
    for (lines, want) in cases {
        let (code, json, err) = simulate(&over_girder_1(lines, Some(1.0)));
        assert_eq!(code, Some(0), "{lines}: {err}");
        let eta = json.unwrap()["eta"].as_f64().unwrap();
        assert!((eta - want).abs() < 1e-12, "{lines}: η = {eta}, closed form {want}");
    }
    // The outer wheel's own ordinate, 0.9 m outside girder 1, by hand: 1/5 + (−4.1)(−3.2)/25.6 = 0.7125.
    assert!((eccentric_closed_form(&y, 0, -0.9, 1.0) - 0.7125).abs() < 1e-12);
    assert!((ordinate(&rigid(), 0, -0.9) - 0.7125).abs() < 1e-12);
    assert!((ordinate(&rigid(), 4, -0.9) - (0.2 - 0.5125)).abs() < 1e-12, "the far girder lifts");
    // `given` has no deck geometry: the overhang is refused by name.
    let given = common::TBEAM.replace(
        "method = \"eccentric-compression-torsion\"\ngirders = 5\nspacing = 1.6                # m\ngirder = 1\nIT = 2.8005e-3               # torsion constant per girder, m^4 (I defaults to bridge.I)\nG = 1.3e10                   # = 0.4 E, Pa  (β = 0.905)",
        "method = \"given\"\neta = 0.5\noverhang = 1.0",
    );
    assert!(given.contains("overhang = 1.0"), "the replacement applies");
    let (code, _, err) = simulate(&given);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("`deck.overhang`") && err.contains("given"), "{err}");
}

#[test]
fn hinged_plate_beyond_the_edge_slab_extends_its_outer_segment() {
    // Beyond the edge slab's centreline the hinged-plate line is the straight
    // line through the two outer slabs' ordinates (the textbook joins the
    // ordinates at the slab centres).
    let gamma = 0.02;
    let deck = Deck {
        method: DistributionMethod::HingedPlate { gamma },
        positions: (0..9).map(|j| j as f64).collect(),
        girder: 0,
    };
    let s = hinged_plate_shares(9, gamma, 0);
    let t = hinged_plate_shares(9, gamma, 1);
    for i in 0..9 {
        let (a, b) = (s[i], t[i]);
        for e in [-0.5, -0.2] {
            let line = a + (b - a) * e;
            assert!((ordinate(&deck, i, e) - line).abs() < 1e-14, "slab {} at {e}", i + 1);
        }
    }
    // The space model's hinge deck (rigid slabs that twist, first harmonic:
    // the hinged-plate method at the slab centres, tests/space_model.rs)
    // carries a load at the deck's edge exactly: the extension gives the
    // edge slab more, by 1–4 % (docs/model.md).
    use bumpsweep::model::deck::HarmonicDeck;
    use bumpsweep::scenario::{Connection, SpaceDeck};
    for gamma in [0.01, 0.02, 0.04, 0.1] {
        let (l, ei) = (12.6, 4.5e8);
        let gj = std::f64::consts::PI.powi(2) * ei / (4.0 * gamma * l * l);
        let members = SpaceDeck {
            connection: Connection::Hinge,
            ei: vec![ei; 9],
            gj: vec![gj; 9],
            mass: vec![1000.0; 9],
            polar: vec![100.0; 9],
            y_bottom: vec![None; 9],
            design_moment: vec![None; 9],
            overhang: 0.5,
        };
        let y: Vec<f64> = (0..9).map(|j| j as f64).collect();
        let space = HarmonicDeck::build(&members, &y, 0, l, 0.5 * l, 1, |_| 0.02, None).expect("the deck builds");
        let exact = space.harmonic_share(1, -0.5).expect("definite")[0];
        let eta = ordinate(&deck_with(gamma), 0, -0.5);
        let over = eta / exact - 1.0;
        assert!((0.01..0.04).contains(&over), "γ {gamma}: hinged-plate {eta:.4}, deck {exact:.4} at the edge");
        assert!(
            ((space.harmonic_share(1, 0.0).expect("definite")[0]) - ordinate(&deck_with(gamma), 0, 0.0)).abs() < 1e-12
        );
    }
}

fn deck_with(gamma: f64) -> Deck {
    Deck { method: DistributionMethod::HingedPlate { gamma }, positions: (0..9).map(|j| j as f64).collect(), girder: 0 }
}
