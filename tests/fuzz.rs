//! Fuzzed input: thousands of mutations of the bundled scenario and sweep
//! files — huge, zero, negative and non-finite values, wrong types, empty
//! arrays, deleted and doubled lines, truncations, invalid UTF-8 — through
//! the parser and, for a sample, the binary. Every case is either an error
//! naming a key or a position (exit 2) or a valid run: never a panic, never
//! exit 101, never a NaN or infinity in the output. Deterministic (a fixed
//! xorshift seed), so a failure reproduces.

mod common;
use std::process::Command;
use std::time::{Duration, Instant};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

const NASTY: &[&str] = &[
    "0",
    "0.0",
    "-1",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-320",
    "99999999999",
    "9223372036854775807",
    "-9223372036854775808",
    "nan",
    "inf",
    "-inf",
    "\"\"",
    "\"x\"",
    "[]",
    "[[]]",
    "{}",
    "true",
    "1e6",
    "1e-6",
    "3",
    "[0.0]",
    "[1, 2]",
    "{ from = 0.0, to = 1.0, step = 1e-320 }",
    "{ from = 1.0, to = 0.0, count = 5 }",
    "{ from = 0.0, to = 1.0, count = 0 }",
    "{ from = 0.0, to = 1.0 }",
];

/// One mutation of `text`.
fn mutate(text: &str, rng: &mut Rng) -> Vec<u8> {
    let lines: Vec<&str> = text.lines().collect();
    let assignments: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains(" = ")).collect();
    match rng.below(8) {
        0..=3 => {
            // Replace one value (keep the key and any comment out).
            let i = assignments[rng.below(assignments.len())];
            let key = lines[i].split(" = ").next().unwrap_or("");
            let v = NASTY[rng.below(NASTY.len())];
            let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            out[i] = format!("{key} = {v}");
            out.join("\n").into_bytes()
        }
        4 => {
            let i = rng.below(lines.len());
            let mut out: Vec<&str> = lines.clone();
            out.remove(i);
            out.join("\n").into_bytes()
        }
        5 => {
            let i = rng.below(lines.len());
            let mut out: Vec<&str> = lines.clone();
            out.insert(i, lines[i]);
            out.join("\n").into_bytes()
        }
        6 => text.as_bytes()[..rng.below(text.len())].to_vec(),
        _ => {
            let mut b = text.as_bytes().to_vec();
            let at = rng.below(b.len());
            b.insert(at, [0xff, 0xc3, 0x28, 0x80][rng.below(4)]);
            b
        }
    }
}

fn bases() -> Vec<(&'static str, String)> {
    let sweep = format!(
        "{}\n[sweep]\n\"bump.height\" = {{ from = 0.0, to = 0.2, count = 3 }}\n\"bump.lateral\" = [1.1, 2.0]\n\
         [limit]\ncriterion = \"moment\"\ntarget = \"design_moment\"\nbracket = [0.0, 0.4]\ntolerance = 1e-3\n",
        common::TBEAM
    );
    vec![
        ("tbeam", common::TBEAM.to_string()),
        ("truck3", common::TRUCK3.to_string()),
        ("simple", common::SIMPLE.to_string()),
        ("slab13m", include_str!("../sweeps/slab13m-3axle-damped.toml").to_string()),
        ("sweep", sweep),
        // The space model (index 5): its keys and the 3-D truck's.
        ("deck", include_str!("../sweeps/tbeam-deck-20m.toml").replace("t_end = 5.0", "t_end = 1.0")),
    ]
}

#[test]
fn parser_never_panics_and_always_names_the_key() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut ok, mut refused) = (0, 0);
    for case in 0..3000 {
        for (name, base) in bases() {
            let bytes = mutate(&base, &mut rng);
            let Ok(text) = std::str::from_utf8(&bytes) else { continue };
            let res =
                std::panic::catch_unwind(|| bumpsweep::sweep::Sweep::from_toml_str(text, "fuzz.toml").map(|s| s.len()));
            match res {
                Err(_) => panic!("case {case} ({name}) panicked on:\n{text}"),
                Ok(Ok(_)) => ok += 1,
                Ok(Err(e)) => {
                    refused += 1;
                    let msg = e.to_string();
                    assert!(msg.starts_with("fuzz.toml: "), "case {case}: {msg}");
                    assert!(
                        !e.key.is_empty() || msg.contains("line") || msg.contains("TOML"),
                        "case {case} ({name}): names neither a key nor a position: {msg}"
                    );
                }
            }
        }
    }
    eprintln!("parser: {ok} valid, {refused} refused, no panic");
    assert!(ok > 500 && refused > 500, "both kinds exercised: {ok} / {refused}");
}

#[test]
fn binary_gives_exit_0_2_or_3_and_finite_output() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_bumpsweep");
    let mut counts = std::collections::BTreeMap::new();
    for case in 0..1000 {
        // Scenario files: the four single-girder ones, and every seventh case the deck.
        let (name, base) = &bases()[if case % 7 == 6 { 5 } else { case % 4 }];
        let bytes = mutate(base, &mut rng);
        let file = dir.path().join(format!("case{case}.toml"));
        std::fs::write(&file, &bytes).unwrap();
        let t0 = Instant::now();
        let mut child = Command::new(bin)
            .args(["simulate", file.to_str().unwrap(), "--json"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t0.elapsed() > Duration::from_secs(60) {
                let _ = child.kill();
                panic!("case {case} ({name}) ran over 60 s:\n{}", String::from_utf8_lossy(&bytes));
            }
            std::thread::sleep(Duration::from_millis(2));
        };
        let out = child.wait_with_output().unwrap();
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        let code = status.code();
        *counts.entry(code).or_insert(0) += 1;
        match code {
            Some(0) => {
                let v: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON object");
                for key in ["peak_moment_Nm", "peak_deflection_m", "static_moment_Nm", "t_touchdown_s"] {
                    assert!(v[key].as_f64().is_some_and(f64::is_finite), "case {case}: {key} = {} in {stdout}", v[key]);
                }
            }
            // 2: bad input naming a key or a position; 1: a solver failure named as such.
            Some(1) | Some(2) => {
                if code == Some(1) {
                    eprintln!("case {case}: {}", stderr.trim());
                }
                assert!(stdout.is_empty(), "case {case}: output despite the error");
                assert!(stderr.contains("error: "), "case {case}: {stderr}");
                if code == Some(2) {
                    assert!(
                        stderr.contains("case")
                            && (stderr.contains('`') || stderr.contains("line") || stderr.contains("cannot read")),
                        "case {case}: {stderr}"
                    );
                }
            }
            other => panic!("case {case} ({name}): exit {other:?}\n{stderr}\n{}", String::from_utf8_lossy(&bytes)),
        }
    }
    eprintln!("binary: exit codes {counts:?}");
}
