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

/// The files whose text may point into docs/: the code, the tests, the
/// scripts and the pages themselves.
fn repository_texts() -> Vec<std::path::PathBuf> {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p
                .extension()
                .is_some_and(|x| ["rs", "md", "sh", "py", "toml"].contains(&x.to_str().unwrap_or("")))
            {
                out.push(p);
            }
        }
    }
    let mut out = vec!["README.md".into(), "Cargo.toml".into()];
    for d in ["src", "tests", "benches", "examples", "scripts", "docs", "sweeps"] {
        walk(std::path::Path::new(d), &mut out);
    }
    out.sort();
    out
}

/// A heading's anchor as GitHub makes it: lower case, punctuation dropped, spaces as hyphens.
fn heading_slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a markdown page: its `<a id="…">` tags and its headings' slugs.
fn anchors(page: &str) -> Vec<String> {
    let mut out: Vec<String> =
        page.split("<a id=\"").skip(1).filter_map(|r| r.split('"').next()).map(String::from).collect();
    out.extend(page.lines().filter(|l| l.starts_with('#')).map(|l| heading_slug(l.trim_start_matches('#'))));
    out
}

#[test]
fn every_link_into_a_docs_anchor_resolves() {
    let is_anchor = |c: char| c.is_alphanumeric() || matches!(c, '-' | '_');
    let is_path = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '/' | '.');
    let (mut checked, mut bad) = (0, Vec::new());
    for file in repository_texts() {
        let Ok(text) = std::fs::read_to_string(&file) else { continue };
        let dir = file.parent().unwrap_or(std::path::Path::new(""));
        // `model.md#truck` (a page and its anchor), and `](#truck)` within a page.
        let mut links: Vec<(std::path::PathBuf, String)> = Vec::new();
        for (i, _) in text.match_indices(".md#") {
            let start = text[..i].rfind(|c: char| !is_path(c)).map_or(0, |j| j + 1);
            let page = format!("{}.md", &text[start..i]);
            let anchor: String = text[i + 4..].chars().take_while(|c| is_anchor(*c)).collect();
            let found = [dir.join(&page), page.clone().into(), std::path::Path::new("docs").join(&page)]
                .into_iter()
                .find(|p| p.is_file())
                .unwrap_or_else(|| page.into());
            links.push((found, anchor));
        }
        if file.extension().is_some_and(|x| x == "md") {
            for r in text.split("](#").skip(1) {
                links.push((file.clone(), r.chars().take_while(|c| is_anchor(*c)).collect()));
            }
        }
        for (page, anchor) in links.into_iter().filter(|(_, a)| !a.is_empty()) {
            checked += 1;
            let ok = std::fs::read_to_string(&page).is_ok_and(|p| anchors(&p).contains(&anchor));
            if !ok {
                bad.push(format!("{}: {}#{anchor}", file.display(), page.display()));
            }
        }
    }
    assert!(bad.is_empty(), "links to anchors that do not exist:\n{}", bad.join("\n"));
    assert!(checked >= 20, "only {checked} anchored links found: is the search broken?");
}

/// The code and the tests point into docs/ (`docs/model.md#truck`), never
/// into documents that are not in the repository: the specification and
/// the numbered sections of the design notes the project started from.
#[test]
fn no_reference_to_documents_outside_the_repository() {
    let spec = ["SP", "EC"].concat();
    let notes = ["MOD", "EL"].concat();
    let word_at = |t: &str, i: usize, w: &str| {
        let before = t[..i].chars().next_back().is_none_or(|c| !c.is_alphanumeric() && c != '_');
        let after = t[i + w.len()..].chars().next().is_none_or(|c| !c.is_alphanumeric() && c != '_');
        before && after
    };
    let mut bad = Vec::new();
    for file in repository_texts() {
        let s = file.to_string_lossy();
        if !(s.starts_with("src") || s.starts_with("tests") || s.starts_with("benches") || s.starts_with("examples")) {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&file) else { continue };
        for (n, line) in text.lines().enumerate() {
            let hit = line.match_indices(&spec).any(|(i, w)| word_at(line, i, w))
                || line.match_indices(&notes).any(|(i, w)| {
                    word_at(line, i, w) && {
                        let rest = line[i + w.len()..].trim_start_matches(".md").trim_start();
                        rest.starts_with(|c: char| c.is_ascii_digit()) || rest.starts_with("section")
                    }
                });
            if hit {
                bad.push(format!("{s}:{}: {}", n + 1, line.trim()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "references to documents not in the repository (point into docs/ instead):\n{}",
        bad.join("\n")
    );
}
