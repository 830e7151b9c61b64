//! docs/api.md maps the whole public API: every item a module re-exports is named there, so
//! the map grows only when the API does, and a new export without its line fails here; and
//! every item the map's tables name exists in the source, so a removed item cannot linger.

use std::path::Path;

/// The names in `pub use path::{a, b::c, d as e};` and `pub use path::a;` lines.
fn exported(text: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut statement = String::new();
    for line in text.lines() {
        let line = line.trim();
        if statement.is_empty() && !line.starts_with("pub use ") {
            continue;
        }
        statement.push_str(line);
        statement.push(' ');
        if !line.ends_with(';') {
            continue;
        }
        let body = statement
            .trim_start_matches("pub use ")
            .trim_end_matches("; ");
        let list = match body.find('{') {
            Some(i) => body[i + 1..].trim_end_matches(['}', ';', ' ']).to_string(),
            None => body.to_string(),
        };
        for item in list.split(',') {
            let item = item.trim();
            let name = item.rsplit([':', ' ']).next().unwrap_or(item);
            if !name.is_empty() && name != "*" && name != "self" {
                names.push(name.to_string());
            }
        }
        statement.clear();
    }
    names
}

#[test]
fn every_re_exported_item_is_in_the_api_map() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let map = std::fs::read_to_string(root.join("docs/api.md")).unwrap();
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(root.join("src")).unwrap().flatten() {
        let module = entry.path().join("mod.rs");
        let Ok(text) = std::fs::read_to_string(&module) else {
            continue;
        };
        for name in exported(&text) {
            if !map.contains(&name) {
                missing.push(format!("{}: {name}", module.display()));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "not in docs/api.md:\n{}",
        missing.join("\n")
    );
}

#[test]
fn the_export_reader_sees_lists_paths_and_renames() {
    let text = "pub use a::{B, c::D,\n    E};\npub(crate) use x::Y;\npub use rapier2d as rapier;\n";
    assert_eq!(exported(text), ["B", "D", "E", "rapier"]);
}

/// The identifiers inside the backticks of the first cell of every table row of `map`.
fn mapped(map: &str) -> Vec<String> {
    let mut names = Vec::new();
    for line in map.lines().filter(|l| l.starts_with("| `")) {
        let cell = line.split('|').nth(1).unwrap_or("");
        for (k, part) in cell.split('`').enumerate() {
            if k % 2 == 0 {
                continue;
            }
            let mut word = String::new();
            for c in part.chars().chain(std::iter::once(' ')) {
                if c.is_alphanumeric() || c == '_' {
                    word.push(c);
                } else if !word.is_empty() {
                    names.push(std::mem::take(&mut word));
                }
            }
        }
    }
    names
}

/// Every source text of the workspace's Rust packages.
fn sources(dir: &Path, out: &mut String) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push_str(&std::fs::read_to_string(&path).unwrap_or_default());
        }
    }
}

#[test]
fn every_item_the_api_map_names_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let map = std::fs::read_to_string(root.join("docs/api.md")).unwrap();
    let mut text = String::new();
    sources(&root.join("src"), &mut text);
    sources(&root.join("cli/src"), &mut text);
    let defined = |name: &str| {
        ["fn ", "struct ", "enum ", "trait ", "const ", "type ", "mod ", "macro_rules! ", "as "]
            .iter()
            .any(|k| {
                text.match_indices(&format!("{k}{name}")).any(|(i, m)| {
                    let next = text[i + m.len()..].chars().next().unwrap_or(' ');
                    !(next.is_alphanumeric() || next == '_')
                })
            })
            // An enum's variant or a method's receiver-qualified name.
            || text.contains(&format!("    {name}(")) || text.contains(&format!("    {name} {{"))
    };
    let missing: Vec<String> = mapped(&map)
        .into_iter()
        .filter(|n| n.len() > 1 && !defined(n))
        .collect();
    assert!(
        missing.is_empty(),
        "named in docs/api.md but not in the source: {missing:?}"
    );
}
