//! `docs/scene-format.md` documents every key of the scene, sweep and suite files, of every kind
//! of robot (one format): a field of their serde types that the page does not name fails this
//! test.

use std::path::Path;

/// The fields of every `pub struct` in `text` that derives `Deserialize`: `(struct, field)`.
fn deserialized_fields(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut derives = false;
    let mut current: Option<String> = None;
    for line in text.lines() {
        if line.starts_with("#[derive(") {
            derives = line.contains("Deserialize");
        }
        if let Some(rest) = line.strip_prefix("pub struct ") {
            current = rest
                .strip_suffix(" {")
                .filter(|_| derives)
                .map(str::to_string);
            continue;
        }
        if line == "}" {
            current = None;
        }
        if let Some(s) = &current
            && let Some(field) = line.trim().strip_prefix("pub ")
            && let Some((name, _)) = field.split_once(':')
        {
            out.push((s.clone(), name.to_string()));
        }
    }
    out
}

#[test]
fn every_scene_sweep_and_suite_key_is_on_the_scene_format_page() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let page = std::fs::read_to_string(root.join("docs/scene-format.md")).unwrap();
    let sources = [
        "src/scene/spec.rs",
        "src/sweep/spec.rs",
        "src/suite/mod.rs",
        "src/robot/mod.rs",
        "src/robot/platform.rs",
        "src/runner/disturbance.rs",
        "src/runner/error.rs",
        "src/engine/frame.rs",
        "src/control/target.rs",
    ];
    // The library's own description types, read from scenes through `[robot]` (a platform
    // branch is a branch's keys and `attach`, flattened); `Robot` and the like are not file
    // keys.
    let not_keys = ["RobotDescription", "PlatformDescription", "PlatformBranch"];
    let mut missing = Vec::new();
    let mut seen = 0;
    for src in sources {
        let text = std::fs::read_to_string(root.join(src)).unwrap();
        for (s, field) in deserialized_fields(&text) {
            if not_keys.contains(&s.as_str()) {
                continue;
            }
            seen += 1;
            let named = page.contains(&format!("`{field}`"))
                || page.contains(&format!(".{field}`"))
                || page.contains(&format!("`{field}."));
            if !named {
                missing.push(format!("{src}: {s}.{field}"));
            }
        }
    }
    assert!(seen > 100, "the reader found only {seen} fields");
    assert!(
        missing.is_empty(),
        "not on docs/scene-format.md:\n{}",
        missing.join("\n")
    );
}
