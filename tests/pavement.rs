//! Pavement vibrates with the deck: `bridge.superimposed_dead_load` p (N/m)
//! counts p / g in every loaded member's vibrating mass, so the same
//! surfacing entered as a superimposed dead load or added to the members'
//! mass gives the same frequencies, the same response and the same
//! dead-load moment — on the single girder and on the harmonic deck. Before,
//! it added to the dead-load moment only, and the two entries gave first
//! frequencies apart by the square root of the mass ratio.

mod common;

use common::{rel, scenario, solve, TBEAM};

/// The T-beam's 975.5 kg/m girder and 2.5 kN/m of surfacing on it, entered
/// both ways (`mass` in kg/m, `extra` in N/m).
fn both_ways(base: &str, mass_key: &str, mass: f64, extra: f64) {
    let g = 9.81;
    let as_load = scenario(
        base,
        &[
            (mass_key, &format!("{mass:e}")),
            ("bridge.superimposed_dead_load", &format!("{extra:e}")),
            ("solver.gravity", "9.81"),
        ],
    );
    let as_mass = scenario(base, &[(mass_key, &format!("{:e}", mass + extra / g)), ("solver.gravity", "9.81")]);
    let (ma, ra) = solve(&as_load);
    let (mb, rb) = solve(&as_mass);
    for (a, b) in ma.omega.iter().zip(&mb.omega) {
        assert!(rel(*a, *b) <= 1e-12, "frequencies {a} vs {b} rad/s");
    }
    assert!(rel(ra.f1_coupled_hz, rb.f1_coupled_hz) <= 1e-10, "{} vs {} Hz", ra.f1_coupled_hz, rb.f1_coupled_hz);
    for (a, b) in [
        (ra.peak_moment.value, rb.peak_moment.value),
        (ra.peak_deflection.value, rb.peak_deflection.value),
        (ra.t_touchdown, rb.t_touchdown),
        (ra.static_moment, rb.static_moment),
    ] {
        assert!(rel(a, b) <= 1e-9, "{a} vs {b}");
    }
    let dead = |m: &bumpsweep::Model, sc: &bumpsweep::Scenario| m.bridge.dead_load_moment(sc.deck.girder, m.gravity);
    let (da, db) = (dead(&ma, &as_load), dead(&mb, &as_mass));
    assert!(rel(da, db) <= 1e-12, "dead-load moment {da} vs {db} N·m");
    // And the pavement did change the bridge: 2.5 kN/m on 975.5 kg/m lowers f1 by ~12 %.
    let bare = solve(&scenario(base, &[(mass_key, &format!("{mass:e}")), ("solver.gravity", "9.81")])).0;
    assert!(ma.omega[0] < 0.9 * bare.omega[0], "{} vs bare {}", ma.omega[0], bare.omega[0]);
}

#[test]
fn single_girder_pavement_as_load_or_as_mass() {
    let girder = TBEAM.replace("area = 0.3902 ", "# area").replace("density = 2500.0 ", "# density");
    both_ways(&girder, "bridge.mass_per_length", 975.5, 2500.0);
}

#[test]
fn deck_pavement_as_load_or_as_mass() {
    let deck = include_str!("../sweeps/tbeam-deck-20m.toml")
        .replace("area = 0.3902                # m^2\n", "")
        .replace("density = 2500.0             # kg/m^3 -> 975.5 kg/m per girder\n", "mass_per_length = 975.5\n");
    both_ways(&deck, "bridge.mass_per_length", 975.5, 2500.0);
}
