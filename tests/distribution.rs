//! Transverse distribution against the published textbook numbers of
//! docs/model.md (《桥梁工程》, examples 2-4-2 to 2-4-6).

use bumpsweep::model::distribution::{coefficient, hinged_plate_shares, ordinate, torsion_beta};
use bumpsweep::scenario::{Deck, DistributionMethod};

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
    let DistributionMethod::HingedPlate { gamma } = sc.deck.method else { panic!() };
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
