//! Development aid: the eigenvalues of a scenario's contact configurations by
//! each eigensolver path, with the configuration's M, C and K, as JSON lines
//! for an extended-precision check (`scripts/eigen_accuracy.py` refines each
//! eigenvalue in long double and reports how far each path is from it).
//!
//!     cargo run --release --example eigen_accuracy -- SCENARIO.toml > eig.jsonl
//!
//! Paths: `full` (faer's eigendecomposition, the space model's path),
//! `default` (what a solve uses first), and `derived` (the rank-one update
//! from the configuration with the lowest lifted tire put back, chained from
//! all tires down; on a system above `QUADRATIC_MAX` unknowns it falls back to
//! the eigensolve unless the gate in `ModalSystem::build` is opened).
use bumpsweep::solver::lti::ModalSystem;
use std::collections::HashMap;

fn main() {
    let path = std::env::args().nth(1).expect("usage: eigen_accuracy SCENARIO.toml");
    let sc = bumpsweep::Scenario::from_file(std::path::Path::new(&path)).expect("scenario");
    let model = bumpsweep::Model::build(&sc).expect("the model builds");
    let all = model.all_contact();
    // All tires down, each single tire up, and every pair of tires up.
    let nt = model.n_tires;
    let mut masks = vec![all];
    for a in 0..nt {
        masks.push(all & !(1 << a));
    }
    for a in 0..nt {
        for b in a + 1..nt {
            masks.push(all & !(1 << a) & !(1 << b));
        }
    }
    let mut derived: HashMap<u64, ModalSystem> = HashMap::new();
    for &mask in &masks {
        let full = ModalSystem::new_with(&model, mask, false).expect("full eigensolve");
        let default = ModalSystem::new(&model, mask).expect("eigensolve");
        let up = all & !mask;
        let der = if mask == all {
            None
        } else {
            let down = mask | (up & up.wrapping_neg());
            derived.get(&down).map(|b| ModalSystem::derived(&model, mask, b).expect("update"))
        };
        let lam = |s: &ModalSystem| s.lam.iter().map(|l| [l.re, l.im]).collect::<Vec<_>>();
        let line = serde_json::json!({
            "mask": mask,
            "n": model.ndof,
            "rigid": full.rigid(),
            "mass": model.mass,
            "k": model.stiffness(mask),
            "c": model.damping(mask),
            "full": lam(&full),
            "default": [format!("{:?}", default.eigensolver), lam(&default)],
            "derived": der.as_ref().map(|d| (format!("{:?}", d.eigensolver), lam(d))),
        });
        println!("{line}");
        derived.insert(mask, der.unwrap_or(default));
    }
}
