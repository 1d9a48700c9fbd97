use bumpsweep::solver::exact::{solve_with, ExactOptions, SystemCache};
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let sc = bumpsweep::Scenario::from_file(std::path::Path::new(&p)).unwrap();
    let m = bumpsweep::Model::new(&sc);
    let mut cache = SystemCache::default();
    for _ in 0..3000 {
        std::hint::black_box(solve_with(&m, 5.0, &ExactOptions::default(), &mut cache).unwrap());
    }
}
