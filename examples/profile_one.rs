//! Development aid: times the exact solver on one scenario, with fresh and
//! with reused diagonalisations, for several scan grids.
use bumpsweep::solver::exact::{solve, solve_with, ExactOptions, SystemCache};
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let n: usize = std::env::args().nth(2).map_or(200, |s| s.parse().unwrap());
    let sc = bumpsweep::Scenario::from_file(std::path::Path::new(&p)).unwrap();
    let m = bumpsweep::Model::build(&sc).expect("the model builds");
    for grid in [None, Some(2e-3), Some(4e-3), Some(1.6e-2)] {
        let opts = ExactOptions { grid, ..Default::default() };
        let t = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(solve(&m, sc.bump.height, sc.solver.t_end, &opts).unwrap());
        }
        let fresh = t.elapsed().as_secs_f64() / n as f64 * 1e6;
        let mut cache = SystemCache::default();
        let t = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(solve_with(&m, sc.bump.height, sc.solver.t_end, &opts, &mut cache).unwrap());
        }
        let reused = t.elapsed().as_secs_f64() / n as f64 * 1e6;
        eprintln!("grid {grid:?}: {fresh:.1} us fresh, {reused:.1} us with reused systems");
    }
}
