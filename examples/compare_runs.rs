//! Compares two `bumpsweep run` output directories row by row: the same
//! scenario ids, no duplicates, every column bit-identical. Used by
//! `scripts/slurm/ci-test.sh` to check that a job array's shards together
//! are exactly the unsharded run.
//!
//!     cargo run --release --example compare_runs -- DIR_A DIR_B

use arrow_array::{Array, Float64Array, StringArray, UInt32Array, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn cell(a: &dyn Array, i: usize) -> String {
    if a.is_null(i) {
        return "null".into();
    }
    if let Some(x) = a.as_any().downcast_ref::<Float64Array>() {
        return format!("{:016x}", x.value(i).to_bits());
    }
    if let Some(x) = a.as_any().downcast_ref::<UInt32Array>() {
        return x.value(i).to_string();
    }
    if let Some(x) = a.as_any().downcast_ref::<StringArray>() {
        return x.value(i).to_string();
    }
    format!("{:?}", a.data_type())
}

fn rows(dir: &Path) -> Result<BTreeMap<u64, Vec<String>>, String> {
    let mut out = BTreeMap::new();
    let mut stack: Vec<PathBuf> = vec![dir.join("summary")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| format!("{}: {e}", d.display()))?.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("part-")) {
                let f = std::fs::File::open(&p).map_err(|e| format!("{}: {e}", p.display()))?;
                let r = ParquetRecordBatchReaderBuilder::try_new(f)
                    .and_then(|b| b.build())
                    .map_err(|e| format!("{}: {e}", p.display()))?;
                for b in r {
                    let b = b.map_err(|e| format!("{}: {e}", p.display()))?;
                    let ids = b.column(0).as_any().downcast_ref::<UInt64Array>().ok_or("scenario_id is not u64")?;
                    for i in 0..b.num_rows() {
                        let row = (1..b.num_columns()).map(|c| cell(b.column(c).as_ref(), i)).collect();
                        if out.insert(ids.value(i), row).is_some() {
                            return Err(format!("{}: scenario {} appears twice", dir.display(), ids.value(i)));
                        }
                    }
                }
            }
        }
    }
    Ok(out)
}

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [a, b] = args.as_slice() else {
        eprintln!("usage: compare_runs DIR_A DIR_B");
        return std::process::ExitCode::from(2);
    };
    let (ra, rb) = match (rows(Path::new(a)), rows(Path::new(b))) {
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
