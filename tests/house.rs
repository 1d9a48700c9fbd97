//! The shape docs/dev/architecture.md claims for `src/`: no circle of
//! imports between its modules, no import that runs up the floors, and no
//! function over 150 lines (`scripts/house.py`, which prints what breaks).

use std::process::Command;

#[test]
fn the_house_has_no_circle_no_import_up_and_no_function_over_150_lines() {
    let o = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/house.py"))
        .args(["--max-fn", "150"])
        .output()
        .expect("python3 runs scripts/house.py");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("circles: 0") && out.contains("running up the floors: 0"), "{out}");
}
