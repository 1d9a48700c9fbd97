//! Configurations without rigid-body modes diagonalised from the model's
//! structure (`solver/structured.rs`: the Aberth–Ehrlich iteration on
//! `det D(μ)` through the tires' T × T determinant, eigenvectors by
//! structured inverse iteration) against the same configurations
//! diagonalised densely: Francis QR and inverse iteration on the
//! quadratic problem for the single girder, faer's full eigendecomposition
//! for the space model. Oracles: the eigenvalues, and the closed-form
//! response from one state, on the all-tires-down system of two-axle
//! trucks (undamped and damped tires, off centre), axles on nodes of two
//! harmonics (modes no tire moves, taken as they are), three-axle trucks
//! (every one-tire-up configuration too: none has a rigid-body mode) and
//! the 20 m T-beam deck under a truck unlike the preset.

mod common;
use bumpsweep::solver::lti::{Eigensolver, ModalSystem};
use bumpsweep::Model;
use common::*;

const DAMPED: &str = include_str!("../sweeps/slab13m-3axle-damped.toml");
const DECK: &str = include_str!("../sweeps/tbeam-deck-20m.toml");

/// `st` (structured) against `dense` for configuration `mask`: eigenvalues
/// within `tol_lam` of the largest, responses within `tol` of each output's
/// scale (measured 2026-12-21: at most 3.5e-15 and 2.0e-13; `--nocapture`
/// prints them).
fn agree(model: &Model, st: &ModalSystem, dense: &ModalSystem, (tol_lam, tol): (f64, f64), label: &str) {
    assert_eq!(st.eigensolver, Eigensolver::Structured, "{label}: the structured solve fell back");
    assert_ne!(dense.eigensolver, Eigensolver::Structured, "{label}");
    assert_eq!(st.rigid(), 0, "{label}");
    assert_eq!(st.half(), dense.half(), "{label}");
    let worst = eigenvalue_gap(st, dense);
    assert!(worst <= tol_lam, "{label}: eigenvalues differ by {worst:.1e} of the largest");
    let resp = response_gap(model, st, dense, tol, label);
    eprintln!("{label}: eigenvalues {worst:.1e} of the largest, responses {resp:.1e} of scale");
}

/// Every configuration of `model` without a rigid-body mode; returns how many.
fn check_girder(model: &Model, label: &str) -> usize {
    let mut n = 0;
    for mask in 0..=model.all_contact() {
        if model.rigid_modes(mask) != 0 {
            continue;
        }
        let st = ModalSystem::new(model, mask).unwrap();
        let dense = ModalSystem::new_by(model, mask, Eigensolver::Quadratic).unwrap();
        assert_eq!(dense.eigensolver, Eigensolver::Quadratic, "{label}");
        agree(model, &st, &dense, (1e-14, 1e-12), &format!("{label}, contact set {mask:b}"));
        n += 1;
    }
    n
}

#[test]
fn two_axle_trucks_on_the_t_beam() {
    let model = Model::build(&scenario(TBEAM, &[])).unwrap();
    assert_eq!(check_girder(&model, "tbeam-20m"), 1);
    let sc = scenario(
        TBEAM,
        &[
            ("bump.x", "6.1"),
            ("bump.lateral", "2.3"),
            ("vehicle.axles", "[{tire_damping = 3.0e3}, {tire_damping = 5.0e3}]"),
        ],
    );
    check_girder(&Model::build(&sc).unwrap(), "tbeam-20m, damped tires at x = 6.1 m");
    let sc = scenario(TBEAM, &[("bump.x", "9.75"), ("bridge.modes", "12")]);
    check_girder(&Model::build(&sc).unwrap(), "tbeam-20m, rear axle at mid-span");
}

#[test]
fn modes_with_a_node_under_every_axle_are_taken_as_they_are() {
    // Span 18 m, rear axle at L/2, front axle at 3L/4: both on nodes of the
    // 4th and 8th harmonics (see tests/derived.rs), which no tire moves.
    let sc = scenario(TBEAM, &[("bridge.span", "18.0"), ("bump.x", "9.0"), ("output.x", "9.0")]);
    let model = Model::build(&sc).unwrap();
    check_girder(&model, "18 m, axles on nodes of the 4th and 8th harmonics");
    assert_eq!(ModalSystem::new(&model, model.all_contact()).unwrap().carried, 4);
    let model = Model::build(&scenario(TBEAM, &[])).unwrap();
    assert_eq!(ModalSystem::new(&model, model.all_contact()).unwrap().carried, 0);
}

#[test]
fn three_axle_trucks_in_every_configuration_without_a_rigid_mode() {
    let model = Model::build(&scenario(TRUCK3, &[])).unwrap();
    // All down and each of the three one-up configurations.
    assert!(check_girder(&model, "truck-3axle-slab16m") >= 4);
    let mut t: toml::Table = DAMPED.parse().unwrap();
    t.remove("sweep");
    t.remove("limit");
    check_girder(&Model::build(&scenario(&t.to_string(), &[])).unwrap(), "slab13m-3axle-damped");
}

#[test]
fn a_fresh_truck_on_the_deck_is_the_dense_eigensolve() {
    let fresh = [
        ("vehicle.body_mass", "33500.0"),
        ("vehicle.axles", "[{tire_damping = 2.0e3}, {tire_stiffness = 6.7e6, tire_damping = 4.0e3}]"),
    ];
    for (over, label) in [(&[][..], "tbeam-deck-20m"), (&fresh[..], "tbeam-deck-20m, a fresh truck")] {
        let model = Model::build(&scenario(DECK, over)).unwrap();
        let all = model.all_contact();
        let st = ModalSystem::new(&model, all).unwrap();
        let dense = ModalSystem::new_with(&model, all, false).unwrap();
        assert_eq!(dense.eigensolver, Eigensolver::Full);
        agree(&model, &st, &dense, (2e-14, 1e-12), label);
    }
}
