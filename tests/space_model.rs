//! The space model (`deck.method = "harmonic"`, docs/model.md#space-model)
//! against oracles that do not come from its own code: closed forms
//! of the textbook distribution methods, closed-form deck frequencies, the
//! single-girder model, reciprocity, mirror symmetry, energy conservation
//! and the second integrator.

mod common;

use bumpsweep::model::deck::HarmonicDeck;
use bumpsweep::model::distribution;
use bumpsweep::scenario::{Connection, DistributionMethod, SpaceDeck};
use common::{rel, scenario, solve, solve_history};
use std::f64::consts::PI;

/// The 20 m five-girder T-beam deck (sweeps/tbeam-deck-20m.toml).
const DECK: &str = include_str!("../sweeps/tbeam-deck-20m.toml");

fn members(conn: Connection, ei: Vec<f64>, gj: Vec<f64>, mass: f64, polar: f64) -> SpaceDeck {
    let g = ei.len();
    SpaceDeck {
        connection: conn,
        ei,
        gj,
        mass: vec![mass; g],
        polar: vec![polar; g],
        y_bottom: vec![None; g],
        design_moment: vec![None; g],
        overhang: 0.8,
    }
}

#[test]
fn rigid_first_harmonic_is_the_torsion_corrected_eccentric_compression() {
    // Unequal girders, so the centroid is not the middle girder's axis.
    let e = 3.25e10;
    let inertia = [0.07, 0.06, 0.066, 0.05, 0.08];
    let it = [2.8e-3, 2.0e-3, 3.1e-3, 2.5e-3, 3.0e-3];
    let g_mod = 1.3e10;
    let y: Vec<f64> = (0..5).map(|j| 1.6 * j as f64).collect();
    let l = 19.5;
    let d = members(
        Connection::Rigid,
        inertia.iter().map(|i| e * i).collect(),
        it.iter().map(|t| g_mod * t).collect(),
        975.5,
        208.0,
    );
    let deck = HarmonicDeck::build(&d, &y, 0, l, 9.75, 1, |_| 0.02, None).expect("the deck builds");
    let sum_i: f64 = inertia.iter().sum();
    let c = y.iter().zip(&inertia).map(|(p, i)| p * i).sum::<f64>() / sum_i;
    let sum_a2i: f64 = y.iter().zip(&inertia).map(|(p, i)| (p - c).powi(2) * i).sum();
    let sum_gj: f64 = it.iter().map(|t| g_mod * t).sum();
    let denom = sum_a2i + (l / PI).powi(2) * sum_gj / e;
    let mut worst = 0.0f64;
    for load in [-0.8, 0.0, 0.2, 1.1, 3.2, 4.0, 5.9, 7.2] {
        let share = deck.harmonic_share(1, load).expect("definite");
        for (i, s) in share.iter().enumerate() {
            let closed = inertia[i] / sum_i + (load - c) * (y[i] - c) * inertia[i] / denom;
            worst = worst.max((s - closed).abs());
        }
        assert!((share.iter().sum::<f64>() - 1.0).abs() < 1e-12, "shares sum to 1");
    }
    assert!(worst < 1e-12, "worst difference from the closed form {worst:e}");
    // Without torsion the limit share of the static series is the plain eccentric compression.
    let (cinf, _) = deck.share_asymptote(0.2);
    for (i, ci) in cinf.iter().enumerate() {
        let closed = inertia[i] / sum_i + (0.2 - c) * (y[i] - c) * inertia[i] / sum_a2i;
        assert!((ci - closed).abs() < 1e-12, "c_inf of girder {}: {ci} vs {closed}", i + 1);
    }
}

/// A hinge deck of `n` equal slabs of width `b` whose γ (docs/model.md#distribution) is `gamma`.
fn hinge_deck(n: usize, gamma: f64, l: f64, b: f64, harmonics: usize) -> HarmonicDeck {
    let ei = 4.5e8;
    // γ = (π² EI / (4 GJ)) (b/L)²  ⇒  GJ = π² EI b² / (4 γ L²).
    let gj = PI * PI * ei * b * b / (4.0 * gamma * l * l);
    let mut d = members(Connection::Hinge, vec![ei; n], vec![gj; n], 1000.0, 100.0);
    d.overhang = 0.5 * b;
    let y: Vec<f64> = (0..n).map(|j| b * j as f64).collect();
    HarmonicDeck::build(&d, &y, 0, l, 0.5 * l, harmonics, |_| 0.02, None).expect("the deck builds")
}

#[test]
fn hinge_first_harmonic_is_the_hinged_plate_method() {
    for gamma in [0.02, 0.04, 0.0137, 0.3] {
        let deck = hinge_deck(9, gamma, 12.6, 1.0, 1);
        let eta_method = DistributionMethod::HingedPlate { gamma };
        let positions: Vec<f64> = (0..9).map(|j| j as f64).collect();
        for p in 0..9 {
            let share = deck.harmonic_share(1, p as f64).expect("definite");
            for (i, s) in share.iter().enumerate() {
                let m6 = distribution::ordinate(&eta_method, &positions, i, p as f64);
                assert!((s - m6).abs() < 1e-12, "γ {gamma}, load on slab {}, slab {}: {s} vs {m6}", p + 1, i + 1);
            }
        }
    }
    // The printed tables of the textbook (docs/model.md#published-distribution), to half their last digit.
    let printed = [
        (0.02, 0, [236, 194, 147, 113, 88, 70, 57, 49, 46]),
        (0.02, 4, [88, 95, 110, 134, 148, 134, 110, 95, 88]),
        (0.04, 0, [306, 232, 155, 104, 70, 48, 35, 26, 23]),
    ];
    for (gamma, p, row) in printed {
        let deck = hinge_deck(9, gamma, 12.6, 1.0, 1);
        let share = deck.harmonic_share(1, p as f64).expect("definite");
        for (i, v) in row.iter().enumerate() {
            assert!(
                (share[i] * 1000.0 - *v as f64).abs() <= 0.5 + 1e-9,
                "γ {gamma}, slab {}: {:.2} vs printed {v}",
                i + 1,
                share[i] * 1000.0
            );
        }
    }
}

#[test]
fn two_members_joined_by_a_slab_have_the_closed_form_frequencies() {
    // Per harmonic: bending in phase (no slab strain), torsion in phase
    // ((GJ k² + 2D/s)/r), and the 2 × 2 twisting pair
    // diag(EI k⁴, GJ k²) + (D/s³)[[24, 12s], [12s, 6s²]] over diag(m, r).
    let (ei, gj, m, r, dd, s, l) = (1.1e10, 4.0e8, 1200.0, 260.0, 5.0e6, 2.2, 18.0);
    let mut d = members(Connection::Slab { d: dd }, vec![ei; 2], vec![gj; 2], m, r);
    d.overhang = 1.1;
    let deck = HarmonicDeck::build(&d, &[0.0, s], 0, l, 9.0, 5, |_| 0.0, None).expect("the deck builds");
    use bumpsweep::model::bridge::Bridge;
    let mut got: Vec<f64> = deck.omega().to_vec();
    let mut want = Vec::new();
    for n in 1..=5 {
        let k = n as f64 * PI / l;
        want.push((ei * k.powi(4) / m).sqrt());
        want.push(((gj * k * k + 2.0 * dd / s) / r).sqrt());
        let c = dd / s.powi(3);
        let (a, b, cc) =
            ((ei * k.powi(4) + 24.0 * c) / m, 12.0 * s * c / (m * r).sqrt(), (gj * k * k + 6.0 * s * s * c) / r);
        let mean = 0.5 * (a + cc);
        let disc = (0.25 * (a - cc).powi(2) + b * b).sqrt();
        want.push((mean - disc).sqrt());
        want.push((mean + disc).sqrt());
    }
    got.sort_by(f64::total_cmp);
    want.sort_by(f64::total_cmp);
    for (g, w) in got.iter().zip(&want) {
        assert!(rel(*g, *w) < 1e-12, "{g} vs {w}");
    }
}

#[test]
fn one_member_with_a_centred_truck_is_the_single_girder_model() {
    // G = 1 and a symmetric truck centred on it: the single girder (docs/model.md#girder) with η = 1.
    let deck_keys = [
        ("deck", "{ method = \"harmonic\", girders = 1, girder = 1, connection = \"rigid\", overhang = 1.5, IT = 3.0e-3, G = 1.3e10, polar_mass = 300.0 }"),
        ("bump.lateral", "0.0"),
    ];
    let eta_keys = [("deck", "{ method = \"given\", eta = 1.0 }"), ("bump.lateral", "0.0")];
    for method in ["exact", "rk4"] {
        let extra = [("solver.method", format!("\"{method}\"")), ("solver.t_end", "1.5".to_string())];
        let with = |keys: &[(&str, &str)]| {
            let mut all: Vec<(&str, &str)> = keys.to_vec();
            all.extend(extra.iter().map(|(k, v)| (*k, v.as_str())));
            scenario(common::TBEAM, &all)
        };
        let (_, a) = solve(&with(&deck_keys));
        let (_, b) = solve(&with(&eta_keys));
        let tol = 1e-10;
        assert!(
            rel(a.peak_moment.value, b.peak_moment.value) < tol,
            "{method}: peak moment {} vs {}",
            a.peak_moment.value,
            b.peak_moment.value
        );
        assert!(rel(a.min_moment.value, b.min_moment.value) < tol, "{method}: min moment");
        assert!(rel(a.static_moment, b.static_moment) < tol, "{method}: static moment");
        assert!(rel(a.peak_deflection.value, b.peak_deflection.value) < tol, "{method}: peak deflection");
        assert!(
            (a.t_touchdown - b.t_touchdown).abs() < 1e-10,
            "{method}: touchdown {} vs {}",
            a.t_touchdown,
            b.t_touchdown
        );
        assert!(
            rel(a.peak_tire_force.value, 0.5 * b.peak_tire_force.value) < tol,
            "{method}: one of two tires carries half"
        );
        assert_eq!(a.liftoffs, 2 * b.liftoffs, "{method}: a symmetric axle that lifts off counts 2");
        assert!(a.peak_roll.value < 1e-12, "{method}: a symmetric truck never rolls ({})", a.peak_roll.value);
    }
}

#[test]
fn static_series_converges_and_matches_the_plain_sum() {
    // The 16 m hinge-jointed hollow-slab deck (docs/model.md#slab16m), where c_n
    // approaches its limit late: the accelerated series against the plain
    // partial sums, extrapolated (x = x_o = L/2: only odd n, tail ~ 1/N).
    let (e, g_mod, l) = (3.25e10, 3.25e10 / 2.4, 15.5);
    let mut d = members(Connection::Hinge, vec![e * 0.03214; 11], vec![g_mod * 0.05658; 11], 1054.6, 90.0);
    d.overhang = 0.5;
    let y: Vec<f64> = (0..11).map(|j| j as f64).collect();
    let deck = HarmonicDeck::build(&d, &y, 0, l, 0.5 * l, 1, |_| 0.02, None).expect("the deck builds");
    for load in [0.0, 0.3, 2.0, 5.0] {
        let got = deck.influences(0.5 * l, load);
        let plain = |nmax: usize| -> Vec<f64> {
            let mut s = vec![0.0; 11];
            for n in (1..=nmax).step_by(2) {
                let k = n as f64 * PI / l;
                let c = deck.harmonic_share(n, load).expect("definite");
                for j in 0..11 {
                    s[j] += c[j] * 2.0 / (l * k * k) * (k * 0.5 * l).sin().powi(2);
                }
            }
            s
        };
        let (a, b) = (plain(40_000), plain(80_000));
        for j in 0..11 {
            // Partial sums of the odd terms approach their limit like 1/N.
            let extrapolated = 2.0 * b[j] - a[j];
            assert!(
                (got[j] - extrapolated).abs() < 1e-9 * got.iter().fold(0.0f64, |m, v| m.max(v.abs())),
                "load at {load} m, strip {}: {} vs {}",
                j + 1,
                got[j],
                extrapolated
            );
        }
        let total: f64 = got.iter().sum();
        assert!(rel(total, l / 4.0) < 1e-12, "the strips together carry the beam's moment L/4: {total}");
    }
}

#[test]
fn maxwell_betti_reciprocity_of_the_static_influence() {
    // Unequal members: member j's moment under a load on member i's
    // centreline over EI_j equals member i's under a load on j's, over EI_i;
    // and the section and the load point may be exchanged along the span.
    let e = 3.25e10;
    let inertia = [0.07, 0.06, 0.066, 0.05];
    let y = [0.0, 1.5, 3.2, 4.8];
    for conn in [Connection::Slab { d: e * 0.12f64.powi(3) / 12.0 }, Connection::Hinge, Connection::Rigid] {
        let d = members(conn, inertia.iter().map(|i| e * i).collect(), vec![1.3e10 * 2.8e-3; 4], 975.5, 208.0);
        let deck_a = HarmonicDeck::build(&d, &y, 0, 19.5, 7.0, 1, |_| 0.02, None).expect("the deck builds");
        let deck_b = HarmonicDeck::build(&d, &y, 0, 19.5, 12.3, 1, |_| 0.02, None).expect("the deck builds");
        for i in 0..4 {
            let gi = deck_a.influences(12.3, y[i]);
            for j in 0..4 {
                let gj = deck_a.influences(12.3, y[j]);
                let (a, b) = (gi[j] / (e * inertia[j]), gj[i] / (e * inertia[i]));
                assert!(rel(a, b) < 1e-9, "{conn:?}: members {} and {}: {a} vs {b}", i + 1, j + 1);
            }
            let swapped = deck_b.influences(7.0, y[i]);
            for j in 0..4 {
                assert!(rel(gi[j], swapped[j]) < 1e-9, "{conn:?}: section ↔ load point, member {}", j + 1);
            }
        }
    }
}

#[test]
fn mirror_symmetry_of_the_whole_process() {
    // y → y_G − y, member j ↔ G + 1 − j, sides swapped: the same numbers.
    let base = [("bump.sides", "\"left\""), ("solver.t_end", "1.2"), ("bump.height", "0.12")];
    let (ma, a) = solve(&scenario(DECK, &[base[0], base[1], base[2], ("bump.lateral", "1.4")]));
    let (mb, b) = solve(&scenario(
        DECK,
        &[("bump.sides", "\"right\""), base[1], base[2], ("bump.lateral", "5.0"), ("deck.girder", "5")],
    ));
    assert_eq!(ma.n_members(), 5);
    for pa in &a.members {
        let pb = b.members.iter().find(|p| p.member == 4 - pa.member).expect("mirror member");
        for (x, y, what) in [
            (pa.peak_moment.value, pb.peak_moment.value, "peak moment"),
            (pa.min_moment.value, pb.min_moment.value, "min moment"),
            (pa.static_moment, pb.static_moment, "static moment"),
            (pa.peak_deflection.value, pb.peak_deflection.value, "peak deflection"),
            (pa.peak_accel.value, pb.peak_accel.value, "peak accel"),
        ] {
            assert!(rel(x, y) < 1e-9, "girder {}: {what} {x} vs {y}", pa.member + 1);
        }
    }
    assert!(rel(a.peak_roll.value, b.peak_roll.value) < 1e-9);
    assert!((a.t_touchdown - b.t_touchdown).abs() < 1e-9);
    assert!(a.peak_roll.value > 1e-4, "a one-sided drop rolls the truck");
    let _ = mb;
}

#[test]
fn undamped_bilateral_decay_conserves_energy() {
    let sc = scenario(
        DECK,
        &[
            ("bridge.damping_ratio", "0.0"),
            ("vehicle.axles", "[{suspension_damping = 0.0}, {suspension_damping = 0.0}]"),
            ("solver.contact", "\"bilateral\""),
            ("solver.t_end", "1.0"),
            ("bump.sides", "\"left\""),
            ("bump.lateral", "2.0"),
        ],
    );
    let (model, r) = solve_history(&sc);
    let h = r.history.expect("history");
    let n = model.ndof;
    let all = model.all_contact();
    let k = model.stiffness(all);
    let us = bumpsweep::solver::final_static(&model).expect("statics").0;
    let energy = |y: &[f64]| -> f64 {
        let (u, v) = y.split_at(n);
        let mut e = 0.0;
        for i in 0..n {
            e += 0.5 * model.mass[i] * v[i] * v[i];
            for j in 0..n {
                e += 0.5 * (u[i] - us[i]) * k[i * n + j] * (u[j] - us[j]);
            }
        }
        e
    };
    let e3: Vec<f64> = h.stage.iter().zip(&h.state).filter(|(s, _)| **s == 3).map(|(_, y)| energy(y)).collect();
    assert!(e3.len() > 100);
    let (lo, hi) = e3.iter().fold((f64::INFINITY, 0.0f64), |(a, b), e| (a.min(*e), b.max(*e)));
    assert!((hi - lo) / hi < 1e-9, "energy drifts by {:e} of {hi} J", (hi - lo) / hi);
}

#[test]
fn rk4_agrees_with_the_closed_form_on_the_deck() {
    for (sides, lateral, conn) in [("both", "1.1", "slab"), ("left", "2.4", "slab"), ("right", "1.1", "rigid")] {
        let mut keys = vec![
            ("bump.sides", format!("\"{sides}\"")),
            ("bump.lateral", lateral.to_string()),
            ("deck.connection", format!("\"{conn}\"")),
            ("solver.t_end", "0.8".to_string()),
            ("solver.contact", "\"bilateral\"".to_string()),
            ("bump.height", "0.08".to_string()),
        ];
        if conn != "slab" {
            keys.push(("deck.slab_thickness", "!remove".to_string()));
        }
        let kv: Vec<(&str, &str)> = keys.iter().map(|(k, v)| (*k, v.as_str())).collect();
        let exact = scenario(DECK, &kv);
        let mut kv_rk = kv.clone();
        kv_rk.push(("solver.method", "\"rk4\""));
        kv_rk.push(("solver.dt", "1.0e-5"));
        let rk = scenario(DECK, &kv_rk);
        let (_, a) = solve(&exact);
        let (_, b) = solve(&rk);
        for (pa, pb) in a.members.iter().zip(&b.members) {
            let scale = pa.peak_moment.value.abs();
            assert!(
                (pa.peak_moment.value - pb.peak_moment.value).abs() < 1e-6 * scale,
                "{sides} {conn}: girder {} peak moment {} vs {}",
                pa.member + 1,
                pa.peak_moment.value,
                pb.peak_moment.value
            );
            assert!((pa.min_moment.value - pb.min_moment.value).abs() < 1e-6 * scale, "min moment");
        }
        assert!((a.t_touchdown - b.t_touchdown).abs() < 1e-6, "touchdown {} vs {}", a.t_touchdown, b.t_touchdown);
    }
}

#[test]
fn the_girders_dataset_has_one_row_per_scenario_and_member_across_shards() {
    use bumpsweep::io::plot::Table;
    let dir = tempfile::tempdir().unwrap();
    let sweep = format!(
        "{DECK}\n[sweep]\n\"bump.height\" = [0.0, 0.05, 0.1]\n\"bump.lateral\" = [1.1, 3.2]\n\"bump.sides\" = [\"both\", \"left\"]\n\"deck.connection\" = [\"slab\", \"hinge\"]\n"
    )
    .replace("t_end = 5.0", "t_end = 1.0");
    let file = dir.path().join("s.toml");
    std::fs::write(&file, sweep).unwrap();
    let run = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"];
        args.extend_from_slice(extra);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_bumpsweep")).args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let whole = dir.path().join("whole");
    run(&whole, &[]);
    let sharded = dir.path().join("sharded");
    run(&sharded, &["--shard", "1/2"]);
    run(&sharded, &["--shard", "2/2"]);
    let rows = |d: &std::path::Path| {
        let g = Table::read(&d.join("girders")).unwrap();
        let mut r: Vec<(u64, u64, u64)> = (0..g.cols["scenario_id"].len())
            .map(|i| {
                (g.cols["scenario_id"][i] as u64, g.cols["girder"][i] as u64, g.cols["peak_moment_Nm"][i].to_bits())
            })
            .collect();
        r.sort();
        r
    };
    let (a, b) = (rows(&whole), rows(&sharded));
    assert_eq!(a.len(), 24 * 5, "one row per scenario and member");
    assert_eq!(a, b, "the shards' union is the whole run, bit for bit");
    // A part whose girders file is missing (killed between the two writes) is redone on resume.
    let parted = dir.path().join("parted");
    run(&parted, &["--part-rows", "6"]);
    let gparts: Vec<_> = std::fs::read_dir(parted.join("girders")).unwrap().map(|e| e.unwrap().path()).collect();
    assert!(gparts.len() >= 3, "several parts");
    std::fs::remove_file(&gparts[1]).unwrap();
    run(&parted, &["--part-rows", "6", "--resume"]);
    assert_eq!(rows(&parted), a, "resumed: every member row back, bit for bit");
    // The summary's single-girder names are member deck.girder's row; the governing girder is the largest.
    let s = Table::read(&whole).unwrap();
    for i in 0..s.cols["scenario_id"].len() {
        let id = s.cols["scenario_id"][i] as u64;
        let mine: Vec<&(u64, u64, u64)> = a.iter().filter(|r| r.0 == id).collect();
        assert_eq!(f64::from_bits(mine[0].2), s.cols["peak_moment_Nm"][i], "girder 1 is deck.girder");
        let top = mine.iter().map(|r| f64::from_bits(r.2)).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(s.cols["governing_peak_moment_Nm"][i], top);
        assert!(s.cols["eta_static"][i] > 0.0 && s.cols["eta_static"][i] < 1.0);
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 6, ..proptest::prelude::ProptestConfig::default() })]
    /// Any deck position, height, side and connection: the two integrators agree.
    #[test]
    fn rk4_agrees_with_exact_on_random_deck_scenarios(
        lateral in 0.9f64..5.5,
        height in 0.0f64..0.15,
        side in 0usize..3,
        conn in 0usize..3,
        xi in 0.0f64..0.05,
    ) {
        let sides = ["both", "left", "right"][side];
        let (c, rm) = [("slab", false), ("hinge", true), ("rigid", true)][conn];
        let mut keys: Vec<(&str, String)> = vec![
            ("bump.sides", format!("\"{sides}\"")),
            ("bump.lateral", format!("{lateral}")),
            ("bump.height", format!("{height}")),
            ("deck.connection", format!("\"{c}\"")),
            ("bridge.damping_ratio", format!("{xi}")),
            ("bridge.modes", "4".into()),
            ("solver.t_end", "0.5".into()),
            ("solver.contact", "\"bilateral\"".into()),
        ];
        if rm {
            keys.push(("deck.slab_thickness", "!remove".into()));
        }
        let kv: Vec<(&str, &str)> = keys.iter().map(|(k, v)| (*k, v.as_str())).collect();
        let (_, a) = solve(&scenario(DECK, &kv));
        let mut kr = kv.clone();
        kr.push(("solver.method", "\"rk4\""));
        kr.push(("solver.dt", "1.0e-5"));
        let (_, b) = solve(&scenario(DECK, &kr));
        let scale = a.members.iter().map(|m| m.peak_moment.value.abs()).fold(0.0, f64::max);
        for (pa, pb) in a.members.iter().zip(&b.members) {
            proptest::prop_assert!((pa.peak_moment.value - pb.peak_moment.value).abs() < 1e-6 * scale,
                "girder {}: {} vs {}", pa.member + 1, pa.peak_moment.value, pb.peak_moment.value);
            proptest::prop_assert!((pa.min_moment.value - pb.min_moment.value).abs() < 1e-6 * scale);
            proptest::prop_assert!((pa.peak_deflection.value - pb.peak_deflection.value).abs() < 1e-6 * pa.peak_deflection.value.abs().max(1e-6));
        }
        proptest::prop_assert!((a.peak_roll.value - b.peak_roll.value).abs() < 1e-6 * a.peak_roll.value.max(1e-6));
    }
}

#[test]
fn a_centred_truck_on_a_symmetric_deck_never_rolls() {
    // Wheel lines symmetric about the middle girder (3.2 m), both wheels bumped.
    for conn in ["slab", "hinge", "rigid"] {
        let (_, r) = solve(&scenario(
            DECK,
            &[("bump.lateral", "3.2"), ("deck.connection", &format!("\"{conn}\"")), ("solver.t_end", "1.0")],
        ));
        assert!(r.peak_roll.value < 1e-12, "{conn}: roll {}", r.peak_roll.value);
        let m: Vec<f64> = {
            let mut v = r.members.clone();
            v.sort_by_key(|p| p.member);
            v.iter().map(|p| p.peak_moment.value).collect()
        };
        assert!(rel(m[0], m[4]) < 1e-9 && rel(m[1], m[3]) < 1e-9, "{conn}: symmetric girders alike: {m:?}");
    }
}

/// Every member's free-decay signal in `DIR/girders/` is what a run that
/// studies that member itself reports under the summary's names: the same
/// deck solved with another member first in the solver's outputs, and its
/// history's moment excursion after touchdown read off the samples.
#[test]
fn every_members_signal_is_its_own_studied_signal() {
    let (_, r1) = solve(&scenario(DECK, &[]));
    let s1 = bumpsweep::Summary::new(
        &scenario(DECK, &[]),
        &bumpsweep::Model::build(&scenario(DECK, &[])).expect("the model builds"),
        &r1,
    );
    for g in 1..=5u32 {
        let sc = scenario(DECK, &[("deck.girder", &g.to_string())]);
        let (m, r) = solve(&sc);
        let own = bumpsweep::Summary::new(&sc, &m, &r);
        let row = s1.girders.iter().find(|x| x.girder == g).unwrap();
        assert!(rel(row.decay_moment_amplitude_nm, own.decay_moment_amplitude_nm) < 1e-12, "girder {g}");
        assert!(rel(row.decay_strain_amplitude.unwrap(), own.decay_strain_amplitude.unwrap()) < 1e-12, "girder {g}");
    }
    // The sampled history (1 ms) of girder 3's moment bounds the certified
    // extremum from below, and comes within the sampling's reach of it.
    let sc = scenario(DECK, &[]);
    let (model, h) = solve_history(&sc);
    let cols = bumpsweep::io::history::columns(&model, h.history.as_ref().unwrap());
    let get = |n: &str| cols.iter().find(|c| c.0 == n).map(|c| c.1.clone()).unwrap_or_else(|| panic!("{n}"));
    let (times, col) = (get("t_s"), get("moment_3_Nm"));
    let row = s1.girders.iter().find(|x| x.girder == 3).unwrap();
    let td = r1.t_touchdown;
    let sampled = times
        .iter()
        .zip(&col)
        .filter(|(t, _)| **t >= td)
        .map(|(_, m)| (m - row.static_moment_nm).abs())
        .fold(0.0, f64::max);
    assert!(sampled <= row.decay_moment_amplitude_nm * (1.0 + 1e-12), "{sampled} vs {}", row.decay_moment_amplitude_nm);
    assert!(sampled >= 0.99 * row.decay_moment_amplitude_nm, "{sampled} vs {}", row.decay_moment_amplitude_nm);
}
