//! The vector kernels (src/simd.rs) change no result: the same sweeps run
//! with the AVX2 forms (the default where the CPU has AVX2) and with
//! `BUMPSWEEP_PORTABLE=1` give the same summaries and member rows to the
//! bit. The kernels' own tests compare each form on random data; this one
//! covers the whole path (the weights, the state between segments, the
//! exponentials, the bounds) on a single girder and a five-member deck.
//!
//! Each run reports the kernels it chose (`BUMPSWEEP_REPORT_KERNELS=1`),
//! and the test asserts that one run took the AVX2 forms and the other the
//! portable ones: on a CPU without AVX2 there is nothing to compare, and the
//! test says so and stops (or fails, with `BUMPSWEEP_REQUIRE_AVX2=1`, for a
//! machine known to have it).

use bumpsweep::io::plot::Table;
use std::path::Path;

/// Runs `sweep` into `out`, and checks that the kernels it reports are the ones asked for.
fn run(sweep: &str, out: &Path, portable: bool) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_bumpsweep"));
    cmd.args(["run", sweep, "--out", out.to_str().unwrap(), "-q", "--threads", "2"]);
    cmd.env("BUMPSWEEP_REPORT_KERNELS", "1");
    if portable {
        cmd.env("BUMPSWEEP_PORTABLE", "1");
    } else {
        cmd.env_remove("BUMPSWEEP_PORTABLE");
    }
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{sweep}: {err}");
    let want = if portable { "bumpsweep: vector kernels: portable" } else { "bumpsweep: vector kernels: avx2" };
    assert!(err.lines().any(|l| l == want), "{sweep}: the run should report \"{want}\"; its standard error:\n{err}");
}

/// Every numeric column as bits, rows in scenario (and member) order.
fn bits(dir: &Path) -> Vec<(String, Vec<u64>)> {
    let t = Table::read(dir).unwrap();
    let id = &t.cols["scenario_id"];
    let member = t.cols.get("girder");
    let mut order: Vec<usize> = (0..id.len()).collect();
    order.sort_by(|&a, &b| {
        (id[a], member.map_or(0.0, |m| m[a])).partial_cmp(&(id[b], member.map_or(0.0, |m| m[b]))).unwrap()
    });
    t.cols
        .iter()
        // Wall-clock columns are the one thing allowed to differ.
        .filter(|(k, _)| !k.contains("elapsed") && !k.contains("wall"))
        .map(|(k, v)| (k.clone(), order.iter().map(|&i| v[i].to_bits()).collect()))
        .collect()
}

#[test]
fn the_avx2_and_portable_kernels_give_the_same_results_to_the_bit() {
    if !bumpsweep::simd::avx2_available() {
        assert!(
            std::env::var_os("BUMPSWEEP_REQUIRE_AVX2").is_none(),
            "BUMPSWEEP_REQUIRE_AVX2 is set, but this CPU is not x86-64-v3 (no AVX2)"
        );
        eprintln!("SKIPPED: this CPU is not x86-64-v3 (no AVX2): both runs would be portable, nothing to compare");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for name in ["tbeam-height", "tbeam-deck-lateral"] {
        let sweep = format!("{}/sweeps/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let (a, b) = (dir.path().join(format!("{name}-avx2")), dir.path().join(format!("{name}-portable")));
        run(&sweep, &a, false);
        run(&sweep, &b, true);
        let (x, y) = (bits(&a), bits(&b));
        assert!(x.len() > 20 && x[0].1.len() > 20, "{name}: a real table");
        assert_eq!(x.len(), y.len(), "{name}: the same columns");
        for ((k, u), (_, v)) in x.iter().zip(&y) {
            assert_eq!(u, v, "{name}: column {k}");
        }
        if name.contains("deck") {
            let (g, h) = (bits(&a.join("girders")), bits(&b.join("girders")));
            assert!(g[0].1.len() >= 5 * x[0].1.len(), "one girders row per scenario and member");
            assert_eq!(g, h, "{name}: girders rows");
        }
    }
}
