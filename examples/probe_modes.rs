//! Development aid: peak moment and static references vs mode count.
use bumpsweep::solver::exact::{solve, ExactOptions};
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let base = bumpsweep::Scenario::from_file(std::path::Path::new(&p)).unwrap();
    for n in [10, 60, 120, 130, 150, 200, 300] {
        let mut sc = base.clone();
        sc.bridge.modes = n;
        let m = bumpsweep::Model::build(&sc).expect("the model builds");
        let t = std::time::Instant::now();
        let r = solve(&m, sc.bump.height, 5.0, &ExactOptions::default()).unwrap();
        let z = solve(&m, 0.0, 1.0, &ExactOptions::default()).unwrap();
        println!(
            "N={n}: peak {:.6} kN·m at {:.6} s, td {:.12} s, f1c {:.6} Hz; h=0: peak/static - 1 = {:.1e}  ({:.1} ms)",
            r.peak_moment.value / 1e3,
            r.peak_moment.t,
            r.t_touchdown,
            r.f1_coupled_hz,
            z.peak_moment.value / z.static_moment - 1.0,
            t.elapsed().as_secs_f64() * 1e3
        );
    }
}
