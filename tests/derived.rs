//! Contact configurations derived from the all-tires-down system by a
//! rank-one update (`ModalSystem::derived`) against the same configurations
//! diagonalised from scratch (Francis QR and inverse iteration): the same
//! eigenvalues and the same closed-form response, on every configuration
//! with one tire up, for two-axle trucks (one rigid-body mode appears: the
//! body pivots about its grounded axle), a three-axle one (none), damped
//! tires (the update's `w` has a damping part) and a tire at mid-span (the
//! girder's even modes barely see it: their roots lie ~1e-20 of |λ| from
//! their poles, and the offsets must keep their relative accuracy), and
//! axles standing on nodes of two harmonics (the update carries those
//! modes over from the base instead of solving for them).

mod common;
use bumpsweep::solver::lti::{Eigensolver, ModalSystem};
use bumpsweep::Model;
use common::*;

const DAMPED: &str = include_str!("../sweeps/slab13m-3axle-damped.toml");

fn check(model: &Model, label: &str) {
    let base = ModalSystem::new(model, model.all_contact()).unwrap();
    assert_eq!(base.rigid(), 0, "{label}");
    for k in 0..model.n_tires {
        let mask = model.all_contact() & !(1 << k);
        let from = ModalSystem::derived(model, mask, &base).unwrap();
        // Diagonalised from scratch by the dense route (without the structured solve).
        let direct = ModalSystem::new_by(model, mask, Eigensolver::Quadratic).unwrap();
        assert_eq!(from.eigensolver, Eigensolver::Derived, "{label}, tire {k} up: the update fell back");
        assert_eq!(direct.eigensolver, Eigensolver::Quadratic, "{label}");
        assert_eq!(from.rigid(), direct.rigid());
        assert_eq!(from.half(), direct.half(), "{label}, tire {k} up");
        let worst = eigenvalue_gap(&from, &direct);
        assert!(worst <= 1e-13, "{label}, tire {k} up: eigenvalues differ by {worst:.1e} of the largest");
        // The response from the Stage I state with an arbitrary velocity.
        response_gap(model, &from, &direct, 1e-11, &format!("{label}, tire {k} up"));
    }
}

#[test]
fn two_axle_truck_on_the_t_beam() {
    let sc = scenario(TBEAM, &[]);
    check(&Model::build(&sc).expect("the model builds"), "tbeam-20m");
}

#[test]
fn two_axle_truck_with_damped_tires_off_centre() {
    let sc = scenario(
        TBEAM,
        &[
            ("bump.x", "6.1"),
            ("bump.lateral", "2.3"),
            ("vehicle.axles", "[{tire_damping = 3.0e3}, {tire_damping = 5.0e3}]"),
        ],
    );
    check(&Model::build(&sc).expect("the model builds"), "tbeam-20m, damped tires at x = 6.1 m");
}

#[test]
fn three_axle_truck_on_the_slab() {
    check(&Model::build(&scenario(TRUCK3, &[])).expect("the model builds"), "truck-3axle-slab16m");
    // A sweep file: its scenario is the file without the [sweep] and [limit] tables.
    let mut t: toml::Table = DAMPED.parse().unwrap();
    t.remove("sweep");
    t.remove("limit");
    check(&Model::build(&scenario(&t.to_string(), &[])).expect("the model builds"), "slab13m-3axle-damped");
}

#[test]
fn a_tire_at_mid_span_barely_moves_the_even_modes() {
    // The rear axle at x = L/2: sin(2kπx/L) vanishes there to rounding.
    let sc = scenario(TBEAM, &[("bump.x", "9.75"), ("bridge.modes", "12")]);
    check(&Model::build(&sc).expect("the model builds"), "tbeam-20m, rear axle at mid-span");
}

#[test]
fn modes_with_a_node_under_both_axles_are_carried_over() {
    // Span 18 m, rear axle at L/2 and front axle 4.5 m = L/4 ahead: both
    // stand on nodes of the 4th and 8th harmonics, which the truck then
    // does not move (to rounding), so lifting either tire leaves those two
    // modes (four eigenvalues with their conjugates) as they were: the
    // update takes them over instead of solving for them.
    let sc = scenario(TBEAM, &[("bridge.span", "18.0"), ("bump.x", "9.0"), ("output.x", "9.0")]);
    let model = Model::build(&sc).expect("the model builds");
    check(&model, "18 m, axles on nodes of the 4th and 8th harmonics");
    let base = ModalSystem::new(&model, model.all_contact()).unwrap();
    for k in 0..model.n_tires {
        let from = ModalSystem::derived(&model, model.all_contact() & !(1 << k), &base).unwrap();
        assert_eq!(from.carried, 4, "tire {k} up: the 4th and 8th harmonics are not carried over");
    }
    // And off the nodes nothing is.
    let model = Model::build(&scenario(TBEAM, &[])).expect("the model builds");
    let base = ModalSystem::new(&model, model.all_contact()).unwrap();
    for k in 0..model.n_tires {
        assert_eq!(ModalSystem::derived(&model, model.all_contact() & !(1 << k), &base).unwrap().carried, 0);
    }
}
