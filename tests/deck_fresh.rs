//! The space model's lift-off configurations by rank-one update
//! (`ModalSystem::derived`) against the same configurations diagonalised
//! by faer's dense eigensolver (`ModalSystem::new_with(.., false)`), on the
//! 20 m T-beam deck with a truck unlike the preset (a fresh sample of a
//! sampled sweep): every configuration with one tire up, derived from the
//! all-down one, and every one with two tires up, derived from a one-up
//! configuration that has no rigid-body mode (the chain `SystemCache`
//! follows). Oracles: the eigenvalues, the residual of each derived pair in
//! the configuration's own first-order matrix, and the closed-form
//! response from one state; then the whole process, exact against rk4.

mod common;
use bumpsweep::solver::lti::{Eigensolver, ModalSystem};
use bumpsweep::Model;
use common::{eigenvalue_gap, response_gap, scenario, solve};

/// The 20 m five-girder T-beam deck (sweeps/tbeam-deck-20m.toml).
const DECK: &str = include_str!("../sweeps/tbeam-deck-20m.toml");

/// A truck off the preset: softer rear tires, a lighter body, damped tires
/// (the update's `w` gets a damping part).
const FRESH: &[(&str, &str)] = &[
    ("vehicle.body_mass", "33500.0"),
    ("vehicle.axles", "[{tire_damping = 2.0e3}, {tire_stiffness = 6.7e6, tire_damping = 4.0e3}]"),
];

/// `from` (derived) against `direct` (faer's full eigendecomposition) of one configuration.
fn agree(model: &Model, from: &ModalSystem, direct: &ModalSystem, label: &str) {
    assert_eq!(from.eigensolver, Eigensolver::Derived, "{label}: the update fell back");
    assert_eq!(direct.eigensolver, Eigensolver::Full, "{label}");
    assert_eq!(from.rigid(), direct.rigid(), "{label}");
    assert_eq!(from.half(), direct.half(), "{label}");
    let worst = eigenvalue_gap(from, direct);
    assert!(worst <= 1e-12, "{label}: eigenvalues differ by {worst:.1e} of the largest");
    // The response from a static state with an arbitrary velocity.
    response_gap(model, from, direct, 1e-10, label);
}

#[test]
fn lift_offs_of_a_fresh_truck_on_the_deck_are_the_dense_eigensolve() {
    let model = Model::build(&scenario(DECK, FRESH)).expect("the model builds");
    let all = model.all_contact();
    let base = ModalSystem::new(&model, all).unwrap();
    assert_eq!((base.eigensolver, base.rigid()), (Eigensolver::Structured, 0));
    let mut chained = 0;
    for k in 0..model.n_tires {
        let one = all & !(1 << k);
        let from = ModalSystem::derived(&model, one, &base).unwrap();
        agree(&model, &from, &ModalSystem::new_with(&model, one, false).unwrap(), &format!("tire {k} up"));
        for j in (k + 1)..model.n_tires {
            let two = one & !(1 << j);
            let from2 = ModalSystem::derived(&model, two, &from).unwrap();
            let direct = ModalSystem::new_with(&model, two, false).unwrap();
            agree(&model, &from2, &direct, &format!("tires {k} and {j} up, from tire {k} up"));
            chained += 1;
        }
    }
    assert_eq!(chained, 6, "every pair of the four tires");
}

#[test]
fn exact_agrees_with_rk4_for_a_fresh_truck_that_lifts_off() {
    // Unilateral contact and the default 23 cm drop: tires leave the deck
    // after touchdown, so the process runs through derived configurations.
    let kv: Vec<(&str, &str)> = FRESH.iter().copied().chain([("solver.t_end", "0.8")]).collect();
    let (_, a) = solve(&scenario(DECK, &kv));
    let rk: Vec<(&str, &str)> =
        kv.iter().copied().chain([("solver.method", "\"rk4\""), ("solver.dt", "1.0e-5")]).collect();
    let (_, b) = solve(&scenario(DECK, &rk));
    assert!(a.liftoffs > 0, "the drop lifts a tire off ({} lift-offs)", a.liftoffs);
    assert_eq!(a.liftoffs, b.liftoffs);
    for (pa, pb) in a.members.iter().zip(&b.members) {
        let scale = pa.peak_moment.value.abs();
        let d = (pa.peak_moment.value - pb.peak_moment.value).abs() / scale;
        assert!(
            d < 1e-6,
            "girder {}: peak moment {} vs {} ({d:.1e})",
            pa.member + 1,
            pa.peak_moment.value,
            pb.peak_moment.value
        );
        assert!(
            (pa.min_moment.value - pb.min_moment.value).abs() < 1e-6 * scale,
            "girder {}: min moment",
            pa.member + 1
        );
    }
    assert!((a.t_touchdown - b.t_touchdown).abs() < 1e-6, "touchdown {} vs {}", a.t_touchdown, b.t_touchdown);
}
