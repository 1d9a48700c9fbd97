//! Compares two `bumpsweep run` output directories row by row: the same
//! scenario ids, no duplicates, every column bit-identical. Used by
//! `scripts/slurm/ci-test.sh` to check that a job array's shards together
//! are exactly the unsharded run.
//!
//!     cargo run --release --example compare_runs -- DIR_A DIR_B

use bumpsweep::io::summary::rows_bitwise;
use std::path::Path;

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [a, b] = args.as_slice() else {
        eprintln!("usage: compare_runs DIR_A DIR_B");
        return std::process::ExitCode::from(2);
    };
    let (ra, rb) = match (rows_bitwise(Path::new(a)), rows_bitwise(Path::new(b))) {
        (Ok(x), Ok(y)) => (x, y),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(1);
        }
    };
    if ra.len() != rb.len() || ra.keys().ne(rb.keys()) {
        eprintln!("error: {a} has {} scenarios, {b} has {}; the id sets differ", ra.len(), rb.len());
        return std::process::ExitCode::from(1);
    }
    if let Some((id, _)) = ra.iter().find(|(id, r)| rb[id] != **r) {
        eprintln!("error: scenario {id} differs between {a} and {b}");
        return std::process::ExitCode::from(1);
    }
    println!("identical: {} scenarios, same ids, no duplicates, every value bit for bit", ra.len());
    std::process::ExitCode::SUCCESS
}
