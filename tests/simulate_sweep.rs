//! `bumpsweep simulate` on a sweep file, through the binary: every bundled
//! sweep simulates its base scenario — the same answer as the file with its
//! `[sweep]` and `[limit]` tables cut out — with a note on stderr naming the
//! tables left out, and `--json` stdout still one clean JSON object. Unknown
//! keys stay errors naming the key and the file.

use std::path::Path;
use std::process::{Command, Output};

fn simulate(file: &Path, json: bool) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bumpsweep"));
    c.arg("simulate").arg(file);
    if json {
        c.arg("--json");
    }
    c.output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).to_string()
}

#[test]
fn every_bundled_sweep_simulates_its_base_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let mut sweeps = 0;
    let mut files: Vec<_> = std::fs::read_dir("sweeps").unwrap().flatten().map(|e| e.path()).collect();
    files.sort();
    for path in files.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
        let mut table: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
        let present: Vec<&str> = ["sweep", "limit", "sample"].into_iter().filter(|k| table.contains_key(*k)).collect();
        let o = simulate(path, true);
        let (out, err) = (text(&o.stdout), text(&o.stderr));
        assert!(o.status.success(), "{}: {err}", path.display());
        let summary: serde_json::Value = serde_json::from_str(&out)
            .unwrap_or_else(|e| panic!("{}: stdout is not one JSON object ({e}): {out}", path.display()));
        if present.is_empty() {
            assert!(!err.contains("note:"), "{}: a scenario file gets no note: {err}", path.display());
            continue;
        }
        sweeps += 1;
        // The note names each table left out, and only those.
        let note = err
            .lines()
            .find(|l| l.starts_with("note:"))
            .unwrap_or_else(|| panic!("{}: no note: {err}", path.display()));
        assert!(note.contains(&path.display().to_string()), "{note}");
        for t in ["sweep", "limit", "sample"] {
            assert_eq!(note.contains(&format!("[{t}]")), present.contains(&t), "{}: {note}", path.display());
        }
        // The same answer as the file without those tables, read as a plain scenario.
        for t in &present {
            table.remove(*t);
        }
        let cut = dir.path().join(path.file_name().unwrap());
        std::fs::write(&cut, toml::to_string(&table).unwrap()).unwrap();
        let plain = simulate(&cut, true);
        assert!(plain.status.success(), "{}: {}", cut.display(), text(&plain.stderr));
        assert!(!text(&plain.stderr).contains("note:"));
        let expect: serde_json::Value = serde_json::from_str(&text(&plain.stdout)).unwrap();
        assert_eq!(summary, expect, "{}: the base scenario", path.display());
    }
    assert!(sweeps >= 8, "only {sweeps} bundled sweep files found");
}

#[test]
fn the_readable_summary_of_a_sweep_file_keeps_its_note_on_stderr() {
    let o = simulate(Path::new("sweeps/slab13m-3axle-damped.toml"), false);
    let (out, err) = (text(&o.stdout), text(&o.stderr));
    assert!(o.status.success(), "{err}");
    assert!(out.starts_with("bumpsweep simulate  sweeps/slab13m-3axle-damped.toml"), "{out}");
    assert!(out.contains("h = 0.0700 m"), "the base scenario's height (docs/examples.md §3): {out}");
    assert!(!out.contains("note:"), "{out}");
    assert!(err.contains("[sweep] (155 scenarios") && err.contains("[limit]"), "{err}");
}

#[test]
fn unknown_keys_in_a_sweep_file_are_still_errors() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string("sweeps/slab13m-3axle-damped.toml").unwrap();
    for (from, to, key) in [
        ("\nheight = 0.07", "\nheigth = 0.07", "`bump.heigth`"),
        ("\n[limit]\n", "\n[limit]\ntargt = 1.0\n", "`limit.targt`"),
        ("\n[sweep]\n", "\n[sweep]\n\"bump.heigth\" = [0.1]\n", "bump.heigth"),
    ] {
        assert!(base.contains(from), "{from:?} in the bundled file");
        let file = dir.path().join("typo.toml");
        std::fs::write(&file, base.replacen(from, to, 1)).unwrap();
        let o = simulate(&file, true);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(err.contains(key) && err.contains(&file.display().to_string()), "names the key and the file: {err}");
        assert!(o.stdout.is_empty(), "no partial output: {}", text(&o.stdout));
    }
}
