//! docs/api.md maps the whole public API: every item a module re-exports is named there, so
//! the map grows only when the API does, and a new export without its line fails here.

use parallel_npd::prelude::*;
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
