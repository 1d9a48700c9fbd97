//! Times the exact solver on one scenario for several scan grids (development aid).
use bumpsweep::solver::exact::{solve, ExactOptions};
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let n: usize = std::env::args().nth(2).map_or(200, |s| s.parse().unwrap());
    let sc = bumpsweep::Scenario::from_file(std::path::Path::new(&p)).unwrap();
    let m = bumpsweep::Model::new(&sc);
    for grid in [1e-3, 2e-3, 4e-3, 8e-3, 16e-3] {
        let opts = ExactOptions {
            grid: Some(grid),
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let mut r = None;
        for _ in 0..n {
            r = Some(std::hint::black_box(
                solve(&m, sc.solver.t_end, &opts).unwrap(),
            ));
        }
        let r = r.unwrap();
        eprintln!(
            "grid {grid:.0e}: {:.1} us per scenario; peak moment {:.10e} at {:.9}, stop at {:.3}",
            t.elapsed().as_secs_f64() / n as f64 * 1e6,
            r.peak_moment.value,
            r.peak_moment.t,
            r.t_followed
        );
    }
}
