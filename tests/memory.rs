//! Peak memory of `bumpsweep run`, tested through the binary: a summary
//! part in the making is held as its Arrow columns (~450 bytes a scenario)
//! and written one column chunk at a time, so a whole part costs a few tens
//! of MB over the process's floor, not the ~120 MB that holding its rows and
//! one zstd context per column cost before (docs/dev/perf-log.md, "Memory of `run`").
#![cfg(target_os = "linux")]

mod common;
use std::path::Path;
use std::process::{Command, Stdio};

/// Runs `bumpsweep run FILE --out OUT --threads 2 -q` to its end; its exit
/// status and its peak resident set (the kernel's `ru_maxrss` of that one
/// child, KiB on Linux), in MiB.
#[allow(clippy::zombie_processes)] // reaped by wait4, which also gives its rusage
fn run_peak_mib(file: &Path, out: &Path) -> (i32, f64) {
    let child = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "2", "-q"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value; wait4 reaps our own child
    // and fills both out-parameters.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut ru) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4: {}", std::io::Error::last_os_error());
    assert!(libc::WIFEXITED(status), "bumpsweep did not exit normally (status {status})");
    (libc::WEXITSTATUS(status), ru.ru_maxrss as f64 / 1024.0)
}

fn sweep_file(dir: &Path, name: &str, axes: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("{}\n[sweep]\n{axes}\n", common::TBEAM)).unwrap();
    p
}

#[test]
fn a_full_summary_part_costs_tens_of_mb_not_hundreds() {
    let dir = tempfile::tempdir().unwrap();
    // 30 lateral positions × 28 body masses × 26 heights = 21,840 scenarios:
    // one summary part (parts hold up to 32,768). Beside it, 26 scenarios of
    // the same family: the process's floor (binary, plan, thread pool).
    let heights = "\"bump.height\" = { from = 0.0, to = 0.25, step = 0.01 }";
    let big = sweep_file(
        dir.path(),
        "big.toml",
        &format!(
            "\"bump.lateral\" = {{ from = 0.5, to = 3.4, step = 0.1 }}\n\
             \"vehicle.body_mass\" = {{ from = 13000.0, to = 40000.0, step = 1000.0 }}\n{heights}"
        ),
    );
    let small = sweep_file(dir.path(), "small.toml", heights);
    let (code, floor) = run_peak_mib(&small, &dir.path().join("small"));
    assert_eq!(code, 0);
    let (code, peak) = run_peak_mib(&big, &dir.path().join("big"));
    assert_eq!(code, 0);
    let rows = bumpsweep::io::summary::rows_bitwise(&dir.path().join("big")).unwrap();
    assert_eq!(rows.len(), 21_840, "every scenario written");
    let parts = std::fs::read_dir(dir.path().join("big/summary")).unwrap().count();
    assert_eq!(parts, 1, "one part");
    // The part's columns are ~10 MB, the writer's one column chunk and zstd
    // context ~2 MB; the allocator's slack and the workers' scenarios in
    // flight come on top. Before, this part cost 117-130 MiB over the floor.
    eprintln!("peak RSS {peak:.1} MiB for 21,840 scenarios, {floor:.1} MiB for 26");
    assert!(peak - floor < 40.0, "a 21,840-scenario part took {:.1} MiB over the floor ({floor:.1} MiB)", peak - floor);
}
