//! A height group shares one `SystemCache`, which also keeps the solver's
//! buffers from one scenario to the next (docs/dev/perf-log.md), and a
//! dropped cache leaves them to the next cache of its thread. No result
//! may depend on what the cache held before: every solve through a shared cache, in any
//! order of heights, must equal — bit for bit — the solve with a fresh cache,
//! and a model solved after other models on one thread must equal the same
//! model solved first on a new thread.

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

/// Every height of `text`'s model on a thread of its own (the thread's
/// buffers new), after `before`'s models on that thread when given.
fn on_a_new_thread(text: &'static str, before: Vec<&'static str>) -> Vec<String> {
    std::thread::spawn(move || {
        let opts = ExactOptions::default();
        for b in before {
            let m = Model::build(&scenario(b)).expect("the model builds");
            for h in [0.23, 0.05] {
                solve(&m, h, 3.0, &opts).unwrap();
            }
        }
        let model = Model::build(&scenario(text)).expect("the model builds");
        [0.23, 0.0, 0.05, 0.15].iter().map(|&h| format!("{:?}", solve(&model, h, 3.0, &opts).unwrap())).collect()
    })
    .join()
    .expect("the thread's solves")
}

#[test]
fn results_do_not_depend_on_the_models_solved_before_on_the_thread() {
    let girder = include_str!("../sweeps/tbeam-20m.toml");
    let axles3 = include_str!("../sweeps/slab13m-3axle-damped.toml");
    let deck = include_str!("../sweeps/tbeam-deck-20m.toml");
    // A larger model (the deck) and one with more tires before the girder,
    // and the girder before the three-axle slab: the buffers come to each
    // model grown, and shaped, by another.
    assert_eq!(on_a_new_thread(girder, vec![deck, axles3]), on_a_new_thread(girder, vec![]), "the single girder");
    assert_eq!(on_a_new_thread(axles3, vec![girder, deck]), on_a_new_thread(axles3, vec![]), "the three-axle slab");
    assert_eq!(on_a_new_thread(deck, vec![axles3]), on_a_new_thread(deck, vec![]), "the deck");
}
