//! Stopping `bumpsweep limit` and finishing it, through the binary: SIGINT
//! (and `kill -9`) keep every finished configuration in the checkpoint,
//! `--resume` writes the same `limits.parquet` as an uninterrupted search,
//! a resume against an edited sweep is refused, earlier results are never
//! overwritten without `--force`; and a SIGTERM during the set-up of `run`
//! or `limit` exits 75 with nothing written.

use bumpsweep::sweep::run::EXIT_INTERRUPTED;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const CHECKPOINT: &str = ".limits-progress";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).to_string()
}

/// `sweeps/limit-study.toml` with `lateral` lateral positions: 12 × that many configurations.
fn study(dir: &Path, lateral: &str) -> PathBuf {
    let base = std::fs::read_to_string("sweeps/limit-study.toml").unwrap();
    let from = "\"bump.lateral\" = [1.1, 1.9, 2.7, 3.5]";
    assert!(base.contains(from));
    let p = dir.join("study.toml");
    std::fs::write(&p, base.replacen(from, &format!("\"bump.lateral\" = {lateral}"), 1)).unwrap();
    p
}

fn limit(file: &Path, out: &Path, extra: &[&str]) -> Output {
    bin().arg("limit").arg(file).arg("--out").arg(out).args(extra).output().unwrap()
}

fn spawn_limit(file: &Path, out: &Path, threads: &str) -> Child {
    bin()
        .arg("limit")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(["--threads", threads])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < Duration::from_secs(60), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: signalling our own child process.
    unsafe { libc::kill(child.id() as libc::pid_t, sig) };
}

/// A `limits.parquet` as text: the schema, every cell (floats as their bit
/// patterns, nulls as "null") in file order, and the key-value metadata less
/// anything that names a time.
fn parquet_bits(path: &Path) -> (String, Vec<Vec<String>>, Vec<(String, String)>) {
    use arrow_array::{Array, BooleanArray, Float64Array, StringArray, UInt32Array, UInt64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let b = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap();
    let mut kv: Vec<(String, String)> = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .cloned()
        .unwrap_or_default()
        .into_iter()
        .filter(|k| !["time", "started", "finished", "date"].iter().any(|t| k.key.contains(t)))
        .map(|k| (k.key, k.value.unwrap_or_default()))
        .collect();
    kv.sort();
    let schema = format!("{:?}", b.schema().fields());
    let mut rows = Vec::new();
    for batch in b.build().unwrap() {
        let batch = batch.unwrap();
        for i in 0..batch.num_rows() {
            let row = batch
                .columns()
                .iter()
                .map(|a| {
                    if a.is_null(i) {
                        "null".to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<Float64Array>() {
                        format!("{:016x}", x.value(i).to_bits())
                    } else if let Some(x) = a.as_any().downcast_ref::<UInt32Array>() {
                        x.value(i).to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<UInt64Array>() {
                        x.value(i).to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<StringArray>() {
                        x.value(i).to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<BooleanArray>() {
                        x.value(i).to_string()
                    } else {
                        panic!("unexpected column type {:?}", a.data_type())
                    }
                })
                .collect();
            rows.push(row);
        }
    }
    (schema, rows, kv)
}

/// The count `N` of "interrupted: N of M configurations done".
fn done_count(err: &str) -> (usize, usize) {
    let rest = err.split("interrupted: ").nth(1).unwrap_or_else(|| panic!("no interruption message: {err}"));
    let w: Vec<&str> = rest.split_whitespace().collect();
    assert_eq!((w[1], w[3]), ("of", "configurations"), "{err}");
    (w[0].parse().unwrap(), w[2].parse().unwrap())
}

#[test]
fn a_stopped_limit_search_resumes_to_the_uninterrupted_table() {
    let dir = tempfile::tempdir().unwrap();
    // 96 configurations, ~50 ms each on one thread.
    let file = study(dir.path(), "[1.1, 1.5, 1.9, 2.3, 2.7, 3.1, 3.5, 3.9]");
    let whole = dir.path().join("whole");
    let o = limit(&file, &whole, &["--threads", "2"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(!whole.join(CHECKPOINT).exists(), "the checkpoint is removed once limits.parquet is written");
    let expect = parquet_bits(&whole.join("limits.parquet"));
    assert_eq!(expect.1.len(), 96);
    for (sig, name) in [(libc::SIGINT, "SIGINT"), (libc::SIGKILL, "SIGKILL")] {
        let out = dir.path().join(name);
        let child = spawn_limit(&file, &out, "1");
        // Some configurations finished (the checkpoint is created with the first), then stop.
        wait_for("the first finished configuration", || out.join(CHECKPOINT).exists());
        std::thread::sleep(Duration::from_millis(300));
        signal(&child, sig);
        let t0 = Instant::now();
        let o = child.wait_with_output().unwrap();
        let exit_s = t0.elapsed().as_secs_f64();
        let err = text(&o.stderr);
        assert!(out.join(CHECKPOINT).exists(), "{name}: the checkpoint is kept: {err}");
        assert!(!out.join("limits.parquet").exists(), "{name}: no table before every configuration is done");
        let mut kept = None;
        if sig == libc::SIGINT {
            assert_eq!(o.status.code(), Some(EXIT_INTERRUPTED as i32), "{err}");
            assert!(exit_s < 5.0, "exit {exit_s} s after SIGINT");
            let (done, total) = done_count(&err);
            assert_eq!(total, 96, "{err}");
            assert!(done > 0 && done < total, "{err}");
            let finish = format!("--out {} --resume", out.display());
            assert!(err.contains(&finish) && err.contains(CHECKPOINT), "names the checkpoint and the command: {err}");
            kept = Some(done);
        } else {
            assert_eq!(o.status.code(), None, "killed");
            // A record torn by a crash (a power cut) at the end: cut off on resume.
            let mut f = std::fs::OpenOptions::new().append(true).open(out.join(CHECKPOINT)).unwrap();
            std::io::Write::write_all(&mut f, &[200, 1, 0, 0, 9, 9, 9]).unwrap();
        }
        let o = limit(&file, &out, &["--resume", "--threads", "2"]);
        let stdout = text(&o.stdout);
        assert!(o.status.success(), "{name}: {}", text(&o.stderr));
        let said = stdout.split(" kept from an interrupted run").next().unwrap().rsplit(' ').next().unwrap();
        let said: usize = said.parse().unwrap_or_else(|_| panic!("{name}: no kept count: {stdout}"));
        assert!(said > 0, "{stdout}");
        if let Some(done) = kept {
            assert_eq!(said, done, "every configuration reported done was kept");
        }
        assert!(!out.join(CHECKPOINT).exists());
        assert_eq!(parquet_bits(&out.join("limits.parquet")), expect, "{name}: resumed = uninterrupted, bit for bit");
        eprintln!("{name}: {said} of 96 configurations kept, resumed to the same table");
    }
}

/// A sampled sweep's search stopped and resumed gives the uninterrupted
/// per-sample rows and robust table, bit for bit.
#[test]
fn a_stopped_sampled_search_resumes_to_the_same_robust_table() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string("sweeps/tbeam-robust.toml").unwrap();
    let file = dir.path().join("robust.toml");
    std::fs::write(&file, base.replacen("count = 512", "count = 64", 1)).unwrap();
    let whole = dir.path().join("whole");
    let o = limit(&file, &whole, &["--threads", "2"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = dir.path().join("stopped");
    let child = spawn_limit(&file, &out, "1");
    wait_for("the first finished configuration", || out.join(CHECKPOINT).exists());
    std::thread::sleep(Duration::from_millis(100));
    signal(&child, libc::SIGINT);
    let o = child.wait_with_output().unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(EXIT_INTERRUPTED as i32), "{err}");
    assert!(!out.join("robust.parquet").exists(), "no robust table before every sample is done");
    let (done, total) = done_count(&err);
    assert!(done > 0 && done < total && total == 128, "{err}");
    let o = limit(&file, &out, &["--resume", "--threads", "2"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for f in ["limits.parquet", "robust.parquet"] {
        assert_eq!(parquet_bits(&out.join(f)), parquet_bits(&whole.join(f)), "{f}: resumed = uninterrupted");
    }
}

#[test]
fn earlier_results_are_neither_mixed_nor_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let file = study(dir.path(), "[1.1, 1.9, 2.7, 3.5]");
    let original = std::fs::read_to_string(&file).unwrap();
    let out = dir.path().join("out");
    let child = spawn_limit(&file, &out, "1");
    wait_for("the first finished configuration", || out.join(CHECKPOINT).exists());
    signal(&child, libc::SIGINT);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(EXIT_INTERRUPTED as i32), "{}", text(&o.stderr));
    let checkpoint = std::fs::read(out.join(CHECKPOINT)).unwrap();
    let refused = |o: &Output, words: &[&str]| {
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        for w in words {
            assert!(err.contains(w), "{w:?} in: {err}");
        }
        assert_eq!(std::fs::read(out.join(CHECKPOINT)).unwrap(), checkpoint, "the checkpoint is left as it was");
        assert!(!out.join("limits.parquet").exists());
    };
    // Without --resume or --force: refused, naming both.
    refused(&limit(&file, &out, &[]), &["interrupted limit search of this sweep", "--resume", "--force"]);
    // A resume against an edited sweep (a swept value, the base scenario, the [limit] table): refused, naming the file.
    let name = file.display().to_string();
    for (from, to) in [
        ("[20000.0, 28000.0, 36000.0]", "[20000.0, 28000.0, 37000.0]"),
        ("t_end = 3.0", "t_end = 3.5"),
        ("tolerance = 1.0e-4", "tolerance = 2.0e-4"),
    ] {
        assert!(original.contains(from), "{from}");
        std::fs::write(&file, original.replacen(from, to, 1)).unwrap();
        refused(&limit(&file, &out, &["--resume"]), &[&name, "different sweep", "--force"]);
    }
    // An edit of the layout only (a comment) is the same sweep.
    std::fs::write(&file, format!("# a note\n{original}")).unwrap();
    let o = limit(&file, &out, &["--resume"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let table = std::fs::read(out.join("limits.parquet")).unwrap();
    // Finished: a second search into DIR is refused; --resume has nothing to do; --force searches again.
    let o = limit(&file, &out, &[]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("already holds the limits of this sweep") && err.contains("--force"), "{err}");
    let o = limit(&file, &out, &["--resume"]);
    assert!(o.status.success() && text(&o.stdout).contains("nothing to do"), "{}", text(&o.stdout));
    std::fs::write(&file, &original).unwrap();
    let o = limit(&file, &out, &["--force"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(
        parquet_bits(&out.join("limits.parquet")),
        {
            let p = dir.path().join("before.parquet");
            std::fs::write(&p, &table).unwrap();
            parquet_bits(&p)
        },
        "--force recomputes the same table"
    );
    // Another sweep's finished table is not taken for this one's.
    std::fs::write(&file, original.replacen("t_end = 3.0", "t_end = 3.5", 1)).unwrap();
    let o = limit(&file, &out, &["--resume"]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("different sweep") && err.contains("--force"), "{err}");
}

#[test]
fn sigterm_during_the_setup_of_run_and_limit_exits_75_with_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    // 60,000 configurations: reading and checking them takes seconds before anything is written.
    let base = std::fs::read_to_string("sweeps/tbeam-20m.toml").unwrap();
    let file = dir.path().join("big.toml");
    std::fs::write(
        &file,
        format!(
            "{base}\n[sweep]\n\"bump.lateral\" = {{ from = 0.5, to = 3.0, count = 60000 }}\n\"bump.height\" = [0.0, 0.1]\n\n\
             [limit]\ncriterion = \"liftoff\"\n"
        ),
    )
    .unwrap();
    for cmd in ["run", "limit"] {
        let out = dir.path().join(cmd);
        let child = bin()
            .arg(cmd)
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(300));
        assert!(!out.exists(), "{cmd}: the set-up was over before the signal; the test needs a larger sweep");
        signal(&child, libc::SIGTERM);
        let t0 = Instant::now();
        let o = child.wait_with_output().unwrap();
        let exit_s = t0.elapsed().as_secs_f64();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(EXIT_INTERRUPTED as i32), "{cmd}: {err}");
        assert!(err.contains("interrupted during the set-up: nothing written"), "{cmd}: {err}");
        assert!(!out.exists(), "{cmd}: nothing written");
        assert!(exit_s < 5.0, "{cmd}: exit {exit_s} s after SIGTERM");
        eprintln!("{cmd}: SIGTERM in the set-up, exit 75 after {exit_s:.3} s");
    }
}
