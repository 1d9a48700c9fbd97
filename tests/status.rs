//! `bumpsweep status DIR`, through the binary: per shard complete /
//! interrupted / running / missing, the counts, the dataset's completeness
//! and the commands that finish it — checked against runs stopped by
//! SIGTERM and SIGKILL, a held lock, a missing shard, parts of another
//! sweep, a leftover temporary part, a `limit` directory and directories
//! that are not run directories. Expected counts come from the sweep's
//! axes, worked out by hand below, or from what `run` itself printed.

mod common;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
}

/// The T-beam scenario with a `[sweep]` of `axes` (and more tables after it).
fn sweep_file(dir: &Path, name: &str, axes: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("{}\n[sweep]\n{axes}\n", common::TBEAM)).unwrap();
    p
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
}

/// `status DIR --json`, which must exit 0.
fn status_json(dir: &Path) -> Value {
    let o = run(&["status", dir.to_str().unwrap(), "--json"]);
    ok(&o);
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stdout)))
}

/// `status DIR` as text, which must exit 0.
fn status_text(dir: &Path) -> String {
    let o = run(&["status", dir.to_str().unwrap()]);
    ok(&o);
    String::from_utf8(o.stdout).unwrap()
}

fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < Duration::from_secs(120), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Whether `dir` holds a complete (renamed) part.
fn has_part(dir: &Path) -> bool {
    std::fs::read_dir(dir)
        .map(|rd| rd.flatten().any(|e| e.file_name().to_string_lossy().starts_with("part-")))
        .unwrap_or(false)
}

/// Runs a printed command: `bumpsweep` is this build's binary; the paths have no spaces.
fn run_printed(cmd: &str) {
    let words: Vec<&str> = cmd.split_whitespace().collect();
    assert_eq!(words[0], "bumpsweep", "{cmd}");
    let o = bin().args(&words[1..]).arg("-q").output().unwrap();
    ok(&o);
}

/// 3 lateral positions × 20 heights: 60 scenarios in 3 configurations.
const SMALL: &str = "\"bump.lateral\" = [1.1, 1.9, 2.7]\n\"bump.height\" = { from = 0.0, to = 0.25, count = 20 }";

#[test]
fn an_unsharded_complete_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), "s.toml", SMALL);
    let out = dir.path().join("out");
    ok(&run(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]));
    let s = status_json(&out);
    assert_eq!(s["complete"], true, "{s:#}");
    assert_eq!(s["shard_count"], Value::Null);
    assert_eq!(s["scenarios_expected"], 60);
    assert_eq!(s["configurations"], 3);
    assert_eq!(s["scenarios_done"], 60);
    assert_eq!(s["missing_scenarios"], 0);
    assert_eq!(s["duplicate_scenarios"], 0);
    assert_eq!(s["failures"]["total"], 0);
    assert_eq!(s["commands"].as_array().unwrap().len(), 0);
    let sh = s["shards"].as_array().unwrap();
    assert_eq!(sh.len(), 1);
    assert_eq!(sh[0]["shard"], Value::Null);
    assert_eq!(sh[0]["state"], "complete");
    assert_eq!(sh[0]["manifest_state"], "complete");
    assert_eq!((sh[0]["scenarios_done"].as_u64(), sh[0]["scenarios_expected"].as_u64()), (Some(60), Some(60)));
    let text = status_text(&out);
    assert!(text.contains("complete") && text.contains("60 / 60 scenarios"), "{text}");
    assert!(text.contains("dataset     complete: 60 of 60 scenarios, each exactly once"), "{text}");
    assert!(!text.contains("finish with"), "{text}");
}

#[test]
fn three_shards_done_interrupted_and_missing_then_finished_by_the_printed_commands() {
    let dir = tempfile::tempdir().unwrap();
    // 6 lateral positions × 3 masses × 1,000 heights: 18 configurations of
    // 1,000, so each of 3 shards owns 6 configurations, 6,000 scenarios.
    let file = sweep_file(
        dir.path(),
        "s.toml",
        "\"bump.lateral\" = { from = 0.5, to = 3.0, count = 6 }\n\"vehicle.body_mass\" = [20000.0, 28000.0, 36000.0]\n\"bump.height\" = { from = 0.0, to = 0.25, count = 1000 }",
    );
    let out = dir.path().join("out");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    let args = |k: &'static str| ["run", f, "--out", o, "--shard", k, "--threads", "1", "-q", "--part-rows", "200"];
    ok(&run(&args("1/3")));
    // Shard 2: SIGTERM once its first part is on disk.
    let child = bin().args(args("2/3")).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    wait_for("shard 2's first part", || has_part(&out.join("summary/shard=2-of-3")));
    // SAFETY: signalling our own child process.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let stopped = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(75), "the run must be interrupted mid-shard: {err}");
    let solved: u64 = err.split("interrupted: ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(solved > 0 && solved < 6000, "{err}");

    let s = status_json(&out);
    assert_eq!(s["complete"], false, "{s:#}");
    assert_eq!(s["shard_count"], 3);
    assert_eq!(s["scenarios_expected"], 18000);
    assert_eq!(s["scenarios_done"], 6000 + solved);
    assert_eq!(s["missing_scenarios"], 12000 - solved);
    let sh = s["shards"].as_array().unwrap();
    let got: Vec<(&str, &str, u64, u64)> = sh
        .iter()
        .map(|x| {
            (
                x["shard"].as_str().unwrap(),
                x["state"].as_str().unwrap(),
                x["scenarios_done"].as_u64().unwrap(),
                x["scenarios_expected"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        got,
        [("1/3", "complete", 6000, 6000), ("2/3", "interrupted", solved, 6000), ("3/3", "missing", 0, 6000)]
    );
    assert_eq!(sh[1]["manifest_state"], "interrupted");
    assert!(sh[1]["reason"].as_str().unwrap().contains("signal"), "{}", sh[1]["reason"]);
    let expect_cmds: Vec<String> =
        ["2/3", "3/3"].iter().map(|k| format!("bumpsweep run {f} --out {o} --shard {k} --resume")).collect();
    let cmds: Vec<String> = s["commands"].as_array().unwrap().iter().map(|c| c.as_str().unwrap().to_string()).collect();
    assert_eq!(cmds, expect_cmds);
    assert_eq!(sh[0]["command"], Value::Null);
    assert_eq!(sh[1]["command"], expect_cmds[0].as_str());
    // The text report says the same.
    let text = status_text(&out);
    for want in [
        "shard 1/3   complete",
        "shard 2/3   interrupted",
        "shard 3/3   missing",
        &format!("{solved} / 6000 scenarios"),
        &format!("dataset     incomplete: {} of 18000 scenarios", 6000 + solved),
        &format!("finish with {}", expect_cmds[0]),
        &expect_cmds[1],
    ] {
        assert!(text.contains(want), "missing {want:?} in:\n{text}");
    }
    // Finish with the printed commands: the dataset is then complete.
    for c in &cmds {
        run_printed(c);
    }
    let s = status_json(&out);
    assert_eq!(s["complete"], true, "{s:#}");
    assert_eq!(s["scenarios_done"], 18000);
    assert_eq!(s["missing_scenarios"], 0);
    assert_eq!(s["duplicate_scenarios"], 0);
    assert!(s["shards"].as_array().unwrap().iter().all(|x| x["state"] == "complete"), "{s:#}");
    assert_eq!(s["commands"].as_array().unwrap().len(), 0);
    // And every id is there once, read from the data itself.
    assert_eq!(bumpsweep::io::summary::rows_bitwise(&out).unwrap().len(), 18000);
}

#[test]
fn a_held_lock_is_running_and_its_release_is_not() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), "s.toml", SMALL);
    let out = dir.path().join("out");
    for k in ["1/2", "2/2"] {
        ok(&run(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--shard", k, "-q"]));
    }
    assert_eq!(status_json(&out)["complete"], true);
    // Hold shard 2's lock as a writer does: flock, our pid in the file.
    let lock = std::fs::OpenOptions::new().write(true).truncate(true).open(out.join(".lock.shard=2-of-2")).unwrap();
    use std::io::Write;
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock on a descriptor the test owns.
    assert_eq!(unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) }, 0);
    write!(&lock, "{}", std::process::id()).unwrap();
    let s = status_json(&out);
    let sh = s["shards"].as_array().unwrap();
    assert_eq!(sh[0]["state"], "complete");
    assert_eq!(sh[1]["state"], "running", "{s:#}");
    assert_eq!(sh[1]["pid"], std::process::id());
    assert_eq!(sh[1]["command"], Value::Null, "no command for a shard being written");
    assert_eq!(s["complete"], false, "a shard is still being written");
    let text = status_text(&out);
    assert!(text.contains("shard 2/2   running") && text.contains(&format!("pid {}", std::process::id())), "{text}");
    // status only tried the lock: a second writer is still refused while we hold it.
    let second = run(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--shard", "2/2", "--resume"]);
    assert_eq!(second.status.code(), Some(2));
    drop(lock);
    let s = status_json(&out);
    assert_eq!(s["shards"][1]["state"], "complete");
    assert_eq!(s["complete"], true);
}

#[test]
fn a_killed_run_is_interrupted_with_its_leftovers_named() {
    let dir = tempfile::tempdir().unwrap();
    // 4 configurations of 2,000 heights: 8,000 scenarios.
    let file = sweep_file(
        dir.path(),
        "s.toml",
        "\"bump.lateral\" = [1.1, 1.5, 1.9, 2.3]\n\"bump.height\" = { from = 0.0, to = 0.25, count = 2000 }",
    );
    let out = dir.path().join("out");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    let mut child = bin()
        .args(["run", f, "--out", o, "--threads", "1", "-q", "--part-rows", "200"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for("the first part", || has_part(&out.join("summary")));
    child.kill().unwrap(); // SIGKILL: the manifest keeps saying "running"
    assert!(!child.wait().unwrap().success());
    // What a writer killed mid-part leaves: a hidden temporary part.
    let tmp = out.join("summary/.part-000000006000-000000008000.parquet.4242.tmp");
    std::fs::write(&tmp, b"torn").unwrap();
    let s = status_json(&out);
    let sh = &s["shards"][0];
    assert_eq!(sh["state"], "interrupted", "{s:#}");
    assert_eq!(sh["manifest_state"], "running");
    assert!(sh["reason"].as_str().unwrap().starts_with("killed"), "{}", sh["reason"]);
    assert_eq!(sh["pid"], child.id());
    let done = sh["scenarios_done"].as_u64().unwrap();
    assert!(done > 0 && done < 8000, "{done}");
    assert_eq!(sh["scenarios_expected"], 8000);
    let temps = sh["temporary_parts"].as_array().unwrap();
    assert!(temps.iter().any(|t| t == "summary/.part-000000006000-000000008000.parquet.4242.tmp"), "{temps:?}");
    assert_eq!(s["complete"], false);
    let cmd = format!("bumpsweep run {f} --out {o} --resume");
    assert_eq!(s["commands"][0], cmd.as_str());
    let text = status_text(&out);
    assert!(text.contains("interrupted") && text.contains("killed") && text.contains(".part-000000006000"), "{text}");
    assert!(text.contains("temporary part"), "{text}");
    run_printed(&cmd);
    assert!(!tmp.exists(), "the resumed run removes the leftover");
    let s = status_json(&out);
    assert_eq!(s["complete"], true, "{s:#}");
    assert_eq!(s["shards"][0]["temporary_parts"].as_array().unwrap().len(), 0);
}

#[test]
fn failures_are_grouped_by_kind() {
    let dir = tempfile::tempdir().unwrap();
    // As `run` lists them: with t_end = 0.03 s the drops from 0.1 and 1.5 m
    // do not land in time, with 0.04 s the one from 1.5 m ("did not land
    // before t_end = 0.03 s" twice, "= 0.04 s" once: one kind); 2.5 and
    // 3.5 m pitch the body to 31.8° and 44.5°, past the 20° bound, at either
    // t_end (four scenarios, two angles: one kind). The 0.0 m drops are ok.
    let file = sweep_file(
        dir.path(),
        "s.toml",
        "\"solver.t_end\" = [0.03, 0.04]\n\"bump.height\" = [0.0, 0.1, 1.5, 2.5, 3.5]",
    );
    let out = dir.path().join("out");
    let o = run(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    let s = status_json(&out);
    assert_eq!(s["complete"], true, "failed scenarios are rows: the dataset is whole");
    let f = &s["failures"];
    assert_eq!(f["total"], 7);
    let kinds: Vec<(&str, u64)> = f["kinds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| (k["kind"].as_str().unwrap(), k["count"].as_u64().unwrap()))
        .collect();
    assert_eq!(
        kinds,
        [
            ("non-physical state at t = 0.000000 s: body pitch [31.8 … 44.5]° (bound 20°)", 4),
            ("bumped tire of axle 2 did not land before t_end = [0.03 … 0.04] s; increase solver.t_end", 3)
        ],
        "{f:#}"
    );
    assert_eq!(f["more_kinds"], 0);
    let text = status_text(&out);
    assert!(text.contains("7 scenario(s) of 2 kind(s)") && text.contains("       4 × non-physical state"), "{text}");
}

#[test]
fn parts_of_another_sweep_are_named_and_not_counted() {
    let dir = tempfile::tempdir().unwrap();
    let a = sweep_file(dir.path(), "a.toml", SMALL);
    // Another sweep: 2 lateral positions × 20 heights, its part holds ids 0..40.
    let b = sweep_file(
        dir.path(),
        "b.toml",
        "\"bump.lateral\" = [1.2, 2.0]\n\"bump.height\" = { from = 0.0, to = 0.25, count = 20 }",
    );
    let (oa, ob) = (dir.path().join("a"), dir.path().join("b"));
    ok(&run(&["run", a.to_str().unwrap(), "--out", oa.to_str().unwrap(), "-q"]));
    ok(&run(&["run", b.to_str().unwrap(), "--out", ob.to_str().unwrap(), "-q"]));
    let name = "part-000000000000-000000000040.parquet";
    std::fs::copy(ob.join("summary").join(name), oa.join("summary").join(name)).unwrap();
    let s = status_json(&oa);
    assert_eq!(s["complete"], false, "{s:#}");
    assert_eq!(s["scenarios_done"], 60, "the foreign part is not counted");
    let foreign = s["shards"][0]["foreign_parts"].as_array().unwrap();
    assert_eq!(foreign.len(), 1);
    assert!(foreign[0].as_str().unwrap().starts_with(name));
    let text = status_text(&oa);
    assert!(text.contains("different sweep") && text.contains(name), "{text}");
}

#[test]
fn a_limit_directory_and_a_changed_sweep_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(
        dir.path(),
        "s.toml",
        "\"bump.lateral\" = [1.1, 1.9]\n\"bump.height\" = [0.0, 0.1]\n\n[limit]\ncriterion = \"moment\"\ntarget = \"design_moment\"\nbracket = [0.0, 0.4]",
    );
    let out = dir.path().join("out");
    ok(&run(&["limit", file.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    let s = status_json(&out);
    assert_eq!(s["complete"], true, "{s:#}");
    assert_eq!(s["run_complete"], Value::Null, "no run results");
    assert_eq!(s["shards"].as_array().unwrap().len(), 0);
    assert_eq!(s["limits"]["state"], "complete");
    assert_eq!(s["limits"]["configurations_done"], 2);
    assert_eq!(s["limits"]["configurations_expected"], 2);
    assert_eq!(s["limits"]["checkpoint"], Value::Null);
    let text = status_text(&out);
    assert!(text.contains("search only") && text.contains("limits      complete           2 / 2"), "{text}");
    // A run, then an edit of its sweep file: said, since `run --resume` would refuse it.
    ok(&run(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]));
    let text = std::fs::read_to_string(&file).unwrap().replace("[1.1, 1.9]", "[1.1, 2.0]");
    std::fs::write(&file, text).unwrap();
    let s = status_json(&out);
    assert_eq!(s["sweep_file_changed"], true, "{s:#}");
    assert_eq!(s["complete"], true, "the results themselves are whole");
    assert!(status_text(&out).contains("has changed since the run"));
}

#[test]
fn an_interrupted_limit_search_and_the_command_that_finishes_it() {
    let dir = tempfile::tempdir().unwrap();
    // sweeps/limit-study.toml with 8 lateral positions: 8 × 3 masses × 4 spans = 96 configurations.
    let base = std::fs::read_to_string("sweeps/limit-study.toml").unwrap();
    let from = "\"bump.lateral\" = [1.1, 1.9, 2.7, 3.5]";
    assert!(base.contains(from));
    let file = dir.path().join("study.toml");
    std::fs::write(&file, base.replacen(from, "\"bump.lateral\" = [1.1, 1.3, 1.5, 1.7, 1.9, 2.1, 2.3, 2.5]", 1))
        .unwrap();
    let out = dir.path().join("out");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    let child = bin()
        .args(["limit", f, "--out", o, "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for("the limit checkpoint", || out.join(".limits-progress").exists());
    // SAFETY: signalling our own child process.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let stopped = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(75), "{err}");
    // "interrupted: N of 96 configurations done …"
    let kept: u64 = err.split("interrupted: ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(kept > 0 && kept < 96, "{err}");
    let s = status_json(&out);
    assert_eq!(s["complete"], false, "{s:#}");
    let l = &s["limits"];
    assert_eq!(l["state"], "interrupted");
    assert_eq!((l["configurations_done"].as_u64(), l["configurations_expected"].as_u64()), (Some(kept), Some(96)));
    let cmd = format!("bumpsweep limit {f} --out {o} --resume");
    assert_eq!(l["command"], cmd.as_str());
    assert_eq!(s["commands"][0], cmd.as_str());
    let text = status_text(&out);
    assert!(text.contains(&format!("limits      interrupted {kept:>8} / 96")) && text.contains(&cmd), "{text}");
    let words: Vec<&str> = cmd.split_whitespace().collect();
    ok(&bin().args(&words[1..]).output().unwrap());
    let s = status_json(&out);
    assert_eq!(s["complete"], true, "{s:#}");
    assert_eq!(s["limits"]["state"], "complete");
    assert_eq!(s["limits"]["configurations_done"], 96);
}

#[test]
fn not_a_run_directory_is_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain");
    std::fs::create_dir(&plain).unwrap();
    std::fs::write(plain.join("notes.txt"), "x").unwrap();
    let file = dir.path().join("file.txt");
    std::fs::write(&file, "x").unwrap();
    for (p, why) in [
        (plain.clone(), "no manifest*.json, summary/, limits.parquet or .limits-progress"),
        (dir.path().join("nowhere"), "no such directory"),
        (file, "not a directory"),
    ] {
        for json in [false, true] {
            let mut args = vec!["status", p.to_str().unwrap()];
            if json {
                args.push("--json");
            }
            let o = run(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{err}");
            assert!(o.stdout.is_empty(), "no report on stdout");
            assert_eq!(err.lines().count(), 1, "one message: {err}");
            assert!(err.contains(p.to_str().unwrap()) && err.contains("not a bumpsweep run directory"), "{err}");
            assert!(err.contains(why), "{err}");
        }
    }
}
