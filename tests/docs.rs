//! The user documentation covers what the code accepts and writes: every
//! scenario and `[limit]` key appears in docs/input.md, every summary
//! column in docs/output.md.

#[test]
fn every_accepted_key_is_documented() {
    let doc = include_str!("../docs/input.md");
    let mut missing: Vec<String> = bumpsweep::scenario::accepted_keys()
        .into_iter()
        .chain(bumpsweep::sweep::limit::KEYS.iter().map(|k| format!("limit.{k}")))
        .filter(|k| !doc.contains(&format!("`{k}`")))
        .collect();
    missing.sort();
    assert!(missing.is_empty(), "keys accepted but not documented in docs/input.md: {missing:?}");
}

#[test]
fn every_summary_column_is_documented() {
    let doc = include_str!("../docs/output.md");
    let sc = bumpsweep::Scenario::from_toml_str(include_str!("../sweeps/tbeam-20m.toml"), "tbeam-20m.toml").unwrap();
    let (model, response) = bumpsweep::run_scenario(&sc, "tbeam-20m.toml", false).unwrap();
    let json = serde_json::to_value(bumpsweep::Summary::new(&sc, &model, &response)).unwrap();
    let missing: Vec<&String> = json.as_object().unwrap().keys().filter(|k| !doc.contains(&format!("`{k}`"))).collect();
    assert!(missing.is_empty(), "summary columns not documented in docs/output.md: {missing:?}");
}
