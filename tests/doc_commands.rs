//! Every command the README and docs/ (with docs/dev/) print runs as written: each `sh`
//! block's lines and each inline `bumpsweep …` / `cargo run --release -- …`
//! command with concrete arguments (not a placeholder such as `SWEEP.toml`
//! or `DIR`), in the order a reader meets them, in a scratch copy of the
//! repository's sweeps, scripts and docs (so a command that writes a figure
//! into docs/figures/ does not touch the checkout). `cargo run --release
//! --` is this build's binary. Commands of other programs are listed in
//! [`ELSEWHERE`] with the CI step that runs them.

use std::path::Path;
use std::process::Command;

/// Commands this test does not run, and who does.
const ELSEWHERE: &[(&str, &str)] = &[
    ("cargo test", "CI runs the test suite itself (.ci/run)"),
    ("duckdb ", "scripts/ci-recipes.sh runs the recipes' SQL with DuckDB"),
    ("python3 scripts/recipes/", "scripts/ci-recipes.sh"),
    ("python3 scripts/compare_runs.py", "a developer's tool: docs/dev/measuring.md"),
    ("python3 scripts/eigen_accuracy.py", "a developer's tool: docs/dev/measuring.md"),
    ("cargo run --release --example", "a developer's tool: docs/dev/measuring.md"),
    ("scripts/bench-sweep.sh", "a benchmark, minutes of wall clock: docs/dev/measuring.md"),
    ("BASE=", "a benchmark against another binary: docs/dev/measuring.md"),
    ("cargo bench", "a benchmark: docs/dev/measuring.md"),
    ("farm-bench", "a benchmark against another binary, paired: docs/dev/measuring.md"),
    ("valgrind", "minutes under valgrind: docs/dev/measuring.md"),
    ("callgrind_annotate", "reads valgrind's output: docs/dev/measuring.md"),
    ("RUSTFLAGS=", "a second release build: docs/dev/measuring.md"),
    ("perf ", "a profiler, not in CI: docs/dev/measuring.md"),
    ("scripts/compare-binaries.sh", "needs the binary before a change; issue branches run it: docs/dev/measuring.md"),
    ("sbatch", "scripts/slurm/ci-test.sh submits to a real SLURM cluster"),
    ("kubectl", "a Kubernetes cluster is not available in CI (scripts/k8s/)"),
];

/// The commands of one markdown text, in order.
fn commands(md: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in md.lines() {
        let t = line.trim_start();
        if let Some(lang) = t.strip_prefix("```") {
            in_sh = !in_sh && matches!(lang.trim(), "sh" | "bash" | "console" | "shell");
            continue;
        }
        if in_sh {
            let l = t.strip_prefix("$ ").unwrap_or(t);
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            // A trailing comment is not part of the command; a trailing backslash continues it.
            let l = match l.find("  #").or_else(|| l.find(" # ")) {
                Some(i) if !l[..i].contains('"') || l[..i].matches('"').count() % 2 == 0 => &l[..i],
                _ => l,
            };
            if let Some(head) = l.trim_end().strip_suffix('\\') {
                pending.push_str(head.trim());
                pending.push(' ');
                continue;
            }
            pending.push_str(l.trim());
            out.push(std::mem::take(&mut pending));
        } else {
            for (i, span) in line.split('`').enumerate() {
                let cmd = span.trim();
                if i % 2 == 1
                    && (cmd.starts_with("bumpsweep ") || cmd.starts_with("cargo run --release -- "))
                    && concrete(cmd)
                {
                    out.push(cmd.to_string());
                }
            }
        }
    }
    out
}

/// Whether an inline command has arguments and names real files, not placeholders.
fn concrete(cmd: &str) -> bool {
    cmd.split_whitespace().skip(2).any(|w| !w.starts_with('-'))
        && !cmd.split_whitespace().skip(1).any(|w| {
            w.starts_with('[')
                || w.contains("...")
                || w.contains('|')
                || (w.chars().any(|c| c.is_ascii_uppercase()) && !w.starts_with('-') && !w.contains('/'))
                || w.chars().filter(|c| c.is_ascii_alphabetic()).all(|c| c.is_ascii_uppercase())
                    && w.chars().any(|c| c.is_ascii_alphabetic())
        })
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn every_printed_command_runs_as_written() {
    let scratch = tempfile::tempdir().unwrap();
    for d in ["sweeps", "scripts", "docs"] {
        copy_dir(Path::new(d), &scratch.path().join(d));
    }
    let bin = env!("CARGO_BIN_EXE_bumpsweep");
    let mut files: Vec<String> = ["docs", "docs/dev"]
        .iter()
        .flat_map(|d| std::fs::read_dir(d).unwrap().flatten())
        .map(|e| e.path().to_string_lossy().into_owned())
        .filter(|p| p.ends_with(".md"))
        .collect();
    files.sort();
    // The README last: its recipes read the limit study that docs/examples.md runs.
    files.push("README.md".into());
    let (mut ran, mut failed) = (0, Vec::new());
    for f in &files {
        for cmd in commands(&std::fs::read_to_string(f).unwrap()) {
            if let Some((_, who)) = ELSEWHERE.iter().find(|(p, _)| cmd.starts_with(p)) {
                eprintln!("{f}: not run here ({who}): {cmd}");
                continue;
            }
            let line = if let Some(rest) = cmd.strip_prefix("cargo run --release -- ") {
                format!("'{bin}' {rest}")
            } else if let Some(rest) = cmd.strip_prefix("cargo run --release -q -- ") {
                format!("'{bin}' {rest}")
            } else if let Some(rest) = cmd.strip_prefix("bumpsweep ") {
                format!("'{bin}' {rest}")
            } else {
                cmd.clone()
            };
            let o = Command::new("bash").arg("-c").arg(&line).current_dir(scratch.path()).output().unwrap();
            ran += 1;
            if !o.status.success() {
                failed.push(format!(
                    "{f}: `{cmd}` exited {:?}: {}",
                    o.status.code(),
                    String::from_utf8_lossy(&o.stderr)
                ));
            }
        }
    }
    assert!(failed.is_empty(), "{} of {ran} printed commands failed:\n{}", failed.len(), failed.join("\n"));
    assert!(ran >= 8, "only {ran} commands found: is the extraction broken?");
}

#[test]
fn the_extraction_finds_blocks_and_inline_commands() {
    let md = "Run `bumpsweep simulate sweeps/a.toml` or `bumpsweep plan SWEEP.toml`.\n\
              ```sh\n# comment\nbumpsweep run sweeps/a.toml --out r \\\n  --resume   # keep work\n```\n\
              `bumpsweep report DIR [--out FILE]`";
    assert_eq!(commands(md), vec!["bumpsweep simulate sweeps/a.toml", "bumpsweep run sweeps/a.toml --out r --resume"]);
}
