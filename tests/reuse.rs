//! A height group shares one `SystemCache`, which also keeps the solver's
//! buffers from one scenario to the next (docs/dev/perf-log.md). No result
//! may depend on what the cache held before: every solve through a shared cache, in any
//! order of heights, must equal — bit for bit — the solve with a fresh cache.

use bumpsweep::scenario::{set_dotted, Scenario};
use bumpsweep::solver::exact::{solve, solve_with, ExactOptions, SystemCache};
use bumpsweep::Model;

fn scenario(text: &str) -> Scenario {
    let mut t: toml::Table = text.parse().unwrap();
    // A sweep file's base scenario.
    t.remove("sweep");
    t.remove("limit");
    set_dotted(&mut t, "solver.t_end", toml::Value::Float(3.0)).unwrap();
    Scenario::from_table(&t, "reuse").unwrap()
}

fn check(text: &str) {
    let sc = scenario(text);
    let model = Model::build(&sc).expect("the model builds");
    let opts = ExactOptions::default();
    let heights = [0.23, 0.0, 0.05, 0.15, 0.012, 0.23];
    for order in [heights.to_vec(), heights.iter().rev().copied().collect()] {
        let mut cache = SystemCache::default();
        for h in order {
            let shared = solve_with(&model, h, 3.0, &opts, &mut cache).unwrap();
            let fresh = solve(&model, h, 3.0, &opts).unwrap();
            // Debug prints every f64 in its shortest round-trip form: equal strings, equal bits.
            assert_eq!(format!("{shared:?}"), format!("{fresh:?}"), "height {h} m");
        }
    }
}

#[test]
fn single_girder_results_do_not_depend_on_the_cache_history() {
    check(include_str!("../sweeps/tbeam-20m.toml"));
}

#[test]
fn damped_three_axle_results_do_not_depend_on_the_cache_history() {
    check(include_str!("../sweeps/slab13m-3axle-damped.toml"));
}

#[test]
fn space_model_results_do_not_depend_on_the_cache_history() {
    check(include_str!("../sweeps/tbeam-deck-20m.toml"));
}
