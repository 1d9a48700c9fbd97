//! What clusters do to a job: array ids that do not start at 0 or step,
//! shards that must share the work, two writers of one shard, SIGTERM at
//! the time limit, a file-size limit while writing. (The real SLURM run is
//! `scripts/slurm/ci-test.sh`, from `.ci/run`.)

mod common;
use bumpsweep::sweep::run::{run, shard_from_vars, shard_range, RunOptions, EXIT_INTERRUPTED};
use bumpsweep::sweep::Sweep;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn vars<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
    move |k| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
}

#[test]
fn scheduler_variables_map_to_shards_or_fail() {
    // --array=1-4: ids 1..4 are shards 1..4 of 4 (today's bug: id 4 ran everything).
    for id in 1..=4 {
        let s = id.to_string();
        let v = [("SLURM_ARRAY_TASK_ID", s.as_str()), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "4")];
        assert_eq!(shard_from_vars(vars(&v)), Ok(Some((id, 4))));
    }
    // --array=0-8:4: ids 0, 4, 8 are shards 1, 2, 3 of 3.
    for (id, k) in [("0", 1), ("4", 2), ("8", 3)] {
        let v = [
            ("SLURM_ARRAY_TASK_ID", id),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(shard_from_vars(vars(&v)), Ok(Some((k, 3))));
    }
    // Ids that do not fit are errors naming the variables, never a full run.
    for v in [
        vec![("SLURM_ARRAY_TASK_ID", "5"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "4")],
        vec![
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ],
        vec![("SLURM_ARRAY_TASK_ID", "0")],
        vec![("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "2")],
        vec![("JOB_COMPLETION_INDEX", "3"), ("JOB_COMPLETIONS", "3")],
        vec![("JOB_COMPLETION_INDEX", "0")],
    ] {
        let e = shard_from_vars(vars(&v)).expect_err("must fail");
        assert!(e.contains("SLURM_ARRAY_TASK") || e.contains("JOB_COMPLETION"), "{e}");
    }
    // Kubernetes Indexed Job: 0-based index of JOB_COMPLETIONS.
    assert_eq!(shard_from_vars(vars(&[("JOB_COMPLETION_INDEX", "2"), ("JOB_COMPLETIONS", "5")])), Ok(Some((3, 5))));
    assert_eq!(shard_from_vars(vars(&[])), Ok(None));
}

fn sweep_file(dir: &Path, axes: &str) -> std::path::PathBuf {
    let p = dir.join("s.toml");
    std::fs::write(&p, format!("{}\n[sweep]\n{axes}\n", common::TBEAM)).unwrap();
    p
}

#[test]
fn shards_share_the_work_within_one_group() {
    let dir = tempfile::tempdir().unwrap();
    // 2,000 scenarios in 50 groups of 40 heights, and 100,000 in 1,000 groups of 100.
    for (axes, gl) in [
        ("\"bump.lateral\" = { from = 0.5, to = 3.0, count = 50 }\n\"bump.height\" = { from = 0.0, to = 0.2, count = 40 }", 40),
        ("\"bump.lateral\" = { from = 0.5, to = 3.0, count = 40 }\n\"vehicle.body_mass\" = { from = 20000.0, to = 40000.0, count = 25 }\n\"bump.height\" = { from = 0.0, to = 0.2, count = 100 }", 100),
    ] {
        let s = Sweep::from_file(&sweep_file(dir.path(), axes)).unwrap();
        assert_eq!(s.group_len(), gl);
        for n in [1u64, 2, 3, 7, 16] {
            let ranges: Vec<_> = (1..=n).map(|k| shard_range(&s, Some((k, n)))).collect();
            assert_eq!(ranges[0].start, 0);
            assert_eq!(ranges.last().unwrap().end, s.len());
            for w in ranges.windows(2) {
                assert_eq!(w[0].end, w[1].start, "contiguous, no overlap");
            }
            let ideal = s.len() as f64 / n as f64;
            for r in &ranges {
                let size = (r.end - r.start) as f64;
                assert!((size - ideal).abs() <= gl as f64, "{n} shards: {size} vs {ideal}");
                assert_eq!(r.start % gl, 0, "whole groups");
            }
        }
    }
}

/// The rows of run directory `out` by id, every value bit for bit (and no duplicates).
fn table(out: &Path) -> BTreeMap<u64, Vec<String>> {
    bumpsweep::io::summary::rows_bitwise(out).unwrap()
}

const MEDIUM: &str = "\"bump.lateral\" = { from = 0.5, to = 3.0, count = 20 }\n\"vehicle.body_mass\" = [20000.0, 28000.0, 36000.0]\n\"bump.height\" = { from = 0.0, to = 0.25, count = 200 }";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
}

fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < Duration::from_secs(60), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn one_writer_per_shard() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), MEDIUM);
    let out = dir.path().join("out");
    let args = |shard: &str| {
        vec![
            "run".to_string(),
            file.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--shard".into(),
            shard.into(),
            "--threads".into(),
            "1".into(),
            "-q".into(),
            "--resume".into(),
        ]
    };
    let mut first = bin().args(args("1/2")).stderr(Stdio::null()).spawn().unwrap();
    wait_for("the first writer's manifest", || out.join("manifest.shard=1-of-2.json").exists());
    // The same shard: refused, naming the holder; nothing of its own written.
    let second = bin().args(args("1/2")).output().unwrap();
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{err}");
    assert!(err.contains("another bumpsweep process") && err.contains("shard 1/2"), "{err}");
    // Another shard at the same time is fine.
    let other = bin().args(args("2/2")).output().unwrap();
    assert!(other.status.success(), "{}", String::from_utf8_lossy(&other.stderr));
    assert!(first.wait().unwrap().success());
    // A different shard count into the same directory is refused.
    let mixed = bin().args(args("1/3")).output().unwrap();
    assert_eq!(mixed.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&mixed.stderr).contains("repeat scenarios"));
    let s = Sweep::from_file(&file).unwrap();
    assert_eq!(table(&out).len() as u64, s.len());
}

#[test]
fn sigterm_keeps_every_solved_scenario_and_resume_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), MEDIUM);
    let s = Sweep::from_file(&file).unwrap();
    let whole = dir.path().join("whole");
    run(&s, &RunOptions { out: whole.clone(), quiet: true, threads: Some(2), ..Default::default() }).unwrap();
    let expect = table(&whole);
    // Delays after the start (a SIGTERM may land in the set-up, or after the
    // run on a fast machine), and one after the manifest is on disk: the
    // set-up is over then, and 200 ms is far from the 12,000 scenarios'
    // end on any machine, so at least that case stops while solving.
    let mut inside = 0;
    for (after_manifest, delay_ms) in [(false, 50u64), (false, 150), (false, 400), (false, 1500), (true, 200)] {
        let out = dir.path().join(format!("out{delay_ms}{}", if after_manifest { "-manifest" } else { "" }));
        let args = ["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "1", "-q"];
        // One part of 12,000 scenarios: a SIGTERM lands inside it.
        let child = bin().args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        if after_manifest {
            wait_for("the run's manifest", || out.join("manifest.json").exists());
        }
        std::thread::sleep(Duration::from_millis(delay_ms));
        // SAFETY: signalling our own child process.
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
        let t0 = Instant::now();
        let o = child.wait_with_output().unwrap();
        let exit_s = t0.elapsed().as_secs_f64();
        let err = String::from_utf8_lossy(&o.stderr);
        if o.status.success() {
            continue; // finished before the signal: nothing to show
        }
        assert_eq!(o.status.code(), Some(EXIT_INTERRUPTED as i32), "{err}");
        assert!(exit_s < 5.0, "exit {exit_s} s after SIGTERM");
        if err.contains("interrupted during the set-up") {
            // A loaded machine may still be planning: then nothing is written
            // (tests/limit_resume.rs checks that case); a later delay solves.
            assert!(!out.join("manifest.json").exists(), "{err}");
            continue;
        }
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
        assert_eq!(m["state"], "interrupted");
        let when = format!("{delay_ms} ms after {}", if after_manifest { "the manifest" } else { "the start" });
        if err.contains("interrupted before any scenario was solved") {
            // Stopped before its first work unit was done: nothing to keep.
            let parts = std::fs::read_dir(out.join("summary")).map_or(0, |d| d.count());
            assert_eq!(parts, 0, "{err}");
            eprintln!("SIGTERM {when}: before the first scenario was solved");
        } else {
            inside += 1;
            let solved = err.split("interrupted: ").nth(1).unwrap_or_else(|| panic!("{err}"));
            let solved: u64 = solved.split(' ').next().unwrap().parse().unwrap();
            let kept = table(&out);
            assert_eq!(kept.len() as u64, solved, "every scenario solved before the signal is on disk");
            for (id, row) in &kept {
                assert_eq!(row, &expect[id], "scenario {id} as in the uninterrupted run");
            }
            eprintln!("SIGTERM {when}: {solved} scenarios kept, exit after {exit_s:.3} s");
        }
        let ok = bin().args(args).arg("--resume").output().unwrap();
        assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
        assert_eq!(table(&out), expect, "resumed = uninterrupted, bit for bit");
    }
    // What the test is for: at least one run was stopped while solving, and
    // its rows and its resume were checked above.
    assert!(inside > 0, "no SIGTERM landed while scenarios were being solved: nothing was checked");
}

#[test]
fn a_file_size_limit_is_an_error_and_resume_completes() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), MEDIUM);
    let out = dir.path().join("out");
    let cmd = format!(
        "ulimit -f 40; exec '{}' run '{}' --out '{}' --threads 2 --part-rows 400 -q",
        env!("CARGO_BIN_EXE_bumpsweep"),
        file.display(),
        out.display()
    );
    let o = Command::new("bash").args(["-c", &cmd]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "a clean error, not SIGXFSZ: {err}");
    assert!(err.contains(&out.display().to_string()), "names the path: {err}");
    // No torn or half-named file visible to readers.
    for e in std::fs::read_dir(out.join("summary")).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        assert!(!n.ends_with(".tmp"), "temporary file left: {n}");
    }
    let partial = table(&out);
    let ok = bin()
        .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--part-rows", "400", "-q", "--resume"])
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let s = Sweep::from_file(&file).unwrap();
    let done = table(&out);
    assert_eq!(done.len() as u64, s.len());
    for (id, row) in &partial {
        assert_eq!(row, &done[id]);
    }
}

#[test]
fn one_or_two_threads_sharded_or_not_give_identical_rows() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), MEDIUM);
    let s = Sweep::from_file(&file).unwrap();
    let go = |name: &str, threads: usize, shards: u64| {
        let out = dir.path().join(name);
        for k in 1..=shards {
            let shard = (shards > 1).then_some((k, shards));
            run(&s, &RunOptions { out: out.clone(), quiet: true, threads: Some(threads), shard, ..Default::default() })
                .unwrap();
        }
        table(&out)
    };
    let a = go("t1", 1, 1);
    assert_eq!(a.len() as u64, s.len());
    assert_eq!(a, go("t2", 2, 1));
    assert_eq!(a, go("t2s3", 2, 3));
}

#[test]
fn results_of_another_version_are_not_mixed_in() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), "\"bump.height\" = [0.0, 0.1]");
    let s = Sweep::from_file(&file).unwrap();
    let out = dir.path().join("out");
    run(&s, &RunOptions { out: out.clone(), quiet: true, ..Default::default() }).unwrap();
    let m = out.join("manifest.json");
    let text = std::fs::read_to_string(&m).unwrap();
    let v = env!("CARGO_PKG_VERSION");
    std::fs::write(&m, text.replace(&format!("\"bumpsweep_version\": \"{v}\""), "\"bumpsweep_version\": \"0.0.1\""))
        .unwrap();
    let e = run(&s, &RunOptions { out: out.clone(), quiet: true, resume: true, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("written by bumpsweep 0.0.1"), "{e}");
}
