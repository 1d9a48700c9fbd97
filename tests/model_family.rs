//! The model family as data: every (bridge, vehicle) pair the parser can
//! produce builds, answers its own facts, and a model whose physics does
//! not hold is an error from `Model::build`, not a panic.

mod common;

use bumpsweep::model::Model;
use bumpsweep::scenario::{BridgeSpec, Scenario, VehicleSpec};
use bumpsweep::SolveError;
use common::{scenario, TBEAM};

const DECK: &str = include_str!("../sweeps/tbeam-deck-20m.toml");

/// Design moment of every girder in both files, N·m.
const DESIGN: f64 = 1.63639e6;

/// One scenario per `deck.method` (and per connection of the space model).
fn family() -> Vec<(&'static str, Scenario)> {
    let no_torsion = [("deck.IT", "!remove"), ("deck.G", "!remove")];
    vec![
        (
            "given",
            scenario(
                TBEAM,
                &[
                    ("deck.method", "\"given\""),
                    ("deck.eta", "0.5"),
                    ("deck.girders", "!remove"),
                    ("deck.spacing", "!remove"),
                    ("deck.IT", "!remove"),
                    ("deck.G", "!remove"),
                ],
            ),
        ),
        (
            "eccentric-compression",
            scenario(TBEAM, &[&[("deck.method", "\"eccentric-compression\"")][..], &no_torsion].concat()),
        ),
        ("eccentric-compression-torsion", scenario(TBEAM, &[])),
        ("lever", scenario(TBEAM, &[&[("deck.method", "\"lever\"")][..], &no_torsion].concat())),
        ("hinged-plate", scenario(TBEAM, &[("deck.method", "\"hinged-plate\"")])),
        ("harmonic slab", scenario(DECK, &[])),
        ("harmonic hinge", scenario(DECK, &[("deck.connection", "\"hinge\"")])),
        ("harmonic rigid", scenario(DECK, &[("deck.connection", "\"rigid\"")])),
    ]
}

#[test]
fn every_pair_the_parser_produces_builds_and_answers_its_facts() {
    for (name, sc) in family() {
        let pair = (&sc.bridge_model, sc.vehicle_model);
        match pair {
            (BridgeSpec::Girder(_), VehicleSpec::HalfCar) => assert!(!sc.is_space(), "{name}"),
            (BridgeSpec::Deck(_), VehicleSpec::FullCar) => assert!(sc.is_space(), "{name}"),
            _ => panic!("{name}: the parser paired {pair:?}"),
        }
        let m = Model::build(&sc).unwrap_or_else(|e| panic!("{name}: {e}"));
        // The vehicle names every DOF, and the pitch is where it says.
        let names = m.vehicle.dof_names();
        assert_eq!(names.len(), m.vehicle.n_dofs(), "{name}");
        assert_eq!(names[m.vehicle.pitch_dof()], "body_pitch_rad", "{name}");
        assert_eq!(m.vehicle.roll_dof().map(|r| names[r].as_str()), sc.is_space().then_some("body_roll_rad"));
        // The bridge answers the studied member's facts.
        let j = sc.deck.girder;
        let b = &m.bridge;
        assert_eq!(b.rank_of(j), Some(0), "{name}");
        assert_eq!(b.design_moment(j), Some(DESIGN), "{name}");
        let ei = 3.25e10 * 0.066275;
        let want = 0.888 / ei;
        let got = b.strain_factor(j).expect("y_bottom is given");
        assert!((got - want).abs() <= 1e-12 * want, "{name}: strain factor {got:e}, want {want:e}");
        // Self weight 975.5 kg/m on the 19.5 m span at mid-span: q L² / 8.
        let dead = 975.5 * m.gravity * 19.5 * 19.5 / 8.0;
        assert!((b.dead_load_moment(j, m.gravity) - dead).abs() < 1e-9 * dead, "{name}");
        match b.lateral_extent() {
            None => assert_eq!(name, "given", "only a stated η has no deck geometry"),
            // Five girders 1.6 m apart, half the outer spacing beyond (or the space model's default overhang).
            Some((lo, hi)) => assert!((lo + 0.8).abs() < 1e-12 && (hi - 7.2).abs() < 1e-12, "{name}: {lo}, {hi}"),
        }
    }
}

/// The spec types are independent: each bridge carries each vehicle.
#[test]
fn every_bridge_carries_every_vehicle() {
    // The preset gives the roll inertia whichever bridge it stands on.
    let mut girder_3d = scenario(TBEAM, &[]);
    girder_3d.vehicle_model = VehicleSpec::FullCar;
    let mut deck_half = scenario(DECK, &[]);
    deck_half.vehicle_model = VehicleSpec::HalfCar;
    for (name, sc) in [("single girder, 3-D truck", girder_3d), ("deck, half-car", deck_half)] {
        let m = Model::build(&sc).unwrap_or_else(|e| panic!("{name}: {e}"));
        let tires = if sc.vehicle_model == VehicleSpec::FullCar { 4 } else { 2 };
        assert_eq!(m.n_tires, tires, "{name}");
        let mut prepared = bumpsweep::solver::Prepared::new(&sc, "<test>").unwrap_or_else(|e| panic!("{name}: {e}"));
        prepared.solve(sc.bump.height, false).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

fn model_error(sc: &Scenario) -> String {
    match Model::build(sc) {
        Err(SolveError::Model { what }) => what,
        Err(e) => panic!("not a model error: {e}"),
        Ok(_) => panic!("a broken model built: {:?}", sc.bridge_model),
    }
}

#[test]
fn a_broken_model_is_an_error_not_a_panic() {
    // A 3-D truck without its roll inertia.
    let mut sc = scenario(TBEAM, &[]);
    sc.vehicle_model = VehicleSpec::FullCar;
    sc.vehicle.roll_inertia = None;
    assert!(model_error(&sc).contains("roll_inertia"));
    // A deck with a member of negative mass.
    let mut sc = scenario(DECK, &[]);
    let BridgeSpec::Deck(d) = &mut sc.bridge_model else { unreachable!() };
    d.mass[2] = -975.5;
    assert!(model_error(&sc).contains("mass matrix"));
    // A hinged deck whose members do not twist: nothing holds the motion that bends no member.
    let mut sc = scenario(DECK, &[("deck.connection", "\"hinge\"")]);
    let BridgeSpec::Deck(d) = &mut sc.bridge_model else { unreachable!() };
    d.gj.iter_mut().for_each(|g| *g = 0.0);
    assert!(model_error(&sc).contains("torsion"));
    // A studied girder carrying no share, past the parser.
    let mut sc = scenario(TBEAM, &[]);
    sc.bump.lateral = 30.0;
    assert!(model_error(&sc).contains("no share"));
    // And through the one-scenario entry, as an error the CLI prints.
    let e = bumpsweep::run_scenario(&sc, "<test>", false).map(|_| ()).unwrap_err();
    assert!(e.to_string().starts_with("cannot build the model: "), "{e}");
}
