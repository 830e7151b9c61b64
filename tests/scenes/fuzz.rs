//! The scene parser on hostile input: mutated shipped scenes (wrong types, missing and unknown
//! fields, huge, negative and non-finite numbers, truncation), deep nesting, empty files and
//! binary junk, on point and platform scenes. Every case ends in `Ok` or an error message, none
//! in a panic.

use parallel_npd::scene::parse;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Point and platform scenes: every kind of robot is read by the same parser.
const SCENES: [&str; 7] = [
    include_str!("../../scenes/paper.toml"),
    include_str!("../../scenes/tuned_uncertain.toml"),
    include_str!("../../scenes/schedule.toml"),
    include_str!("../../scenes/payload.toml"),
    include_str!("../../scenes/platform/three_rrr.toml"),
    include_str!("../../scenes/platform/four_rrr_circle.toml"),
    include_str!("../../scenes/platform/four_rrr_drop_in.toml"),
];

const TOKENS: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "-1.0",
    "0",
    "1e308",
    "-1e308",
    "1e-320",
    "\"text\"",
    "[]",
    "{}",
    "true",
    "[1, 2, 3]",
    "{ x = 1 }",
    "9999999999999999999999",
    "-0.0",
];

/// One edit of a scene, line by line.
#[derive(Debug, Clone)]
enum Mutation {
    /// Drop a line (a missing field or section header).
    Delete(usize),
    /// Replace the value of a `key = value` line by a token.
    Retype(usize, usize),
    /// Insert an unknown field after a line.
    Unknown(usize),
    /// Duplicate a line (a duplicate key).
    Duplicate(usize),
    /// Cut the file at a byte.
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Delete),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(l, t)| Mutation::Retype(l, t)),
        any::<usize>().prop_map(Mutation::Unknown),
        any::<usize>().prop_map(Mutation::Duplicate),
        any::<usize>().prop_map(Mutation::Truncate),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    if lines.is_empty() {
        return text.to_string();
    }
    let n = lines.len();
    match *m {
        Mutation::Delete(l) => {
            lines.remove(l % n);
        }
        Mutation::Retype(l, t) => {
            let line = &mut lines[l % n];
            if let Some((key, _)) = line.split_once('=') {
                *line = format!("{key}= {}", TOKENS[t]);
            }
        }
        Mutation::Unknown(l) => lines.insert(l % n + 1, "surprise_field = 1".into()),
        Mutation::Duplicate(l) => {
            let line = lines[l % n].clone();
            lines.insert(l % n, line);
        }
        Mutation::Truncate(b) => {
            let t = lines.join("\n");
            let mut cut = b % (t.len() + 1);
            while !t.is_char_boundary(cut) {
                cut -= 1;
            }
            return t[..cut].to_string();
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None,
        // Deterministic in CI; change the seed (or drop it) to explore further.
        rng_seed: RngSeed::Fixed(20261214), ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenes_end_in_ok_or_an_error_message(
        scene in 0..SCENES.len(),
        edits in prop::collection::vec(mutation(), 1..4),
    ) {
        let mut text = SCENES[scene].to_string();
        for e in &edits {
            text = apply(&text, e);
        }
        match parse(&text, "fuzz.toml") {
            Ok(p) => {
                // Accepted scenes are usable: finite start, a controller that builds.
                let (finite, builds) = parallel_npd::for_any_scene!(&p, q => (
                    q.x0().iter().all(|v| v.is_finite()),
                    q.controller().is_ok(),
                ));
                prop_assert!(finite);
                prop_assert!(builds);
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    #[test]
    fn binary_junk_is_an_error(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let text = String::from_utf8_lossy(&bytes);
        prop_assert!(parse(&text, "junk.toml").is_err());
    }
}

#[test]
fn empty_and_whitespace_files_are_errors() {
    for text in ["", "\n\n", "   ", "# only a comment\n"] {
        let e = parse(text, "empty.toml").unwrap_err().to_string();
        assert!(e.contains("empty.toml"), "{e}");
    }
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    for depth in [100, 10_000, 100_000] {
        let text = format!(
            "description = \"deep\"\nx = {}{}\n",
            "[".repeat(depth),
            "]".repeat(depth)
        );
        assert!(parse(&text, "deep.toml").is_err());
        let inline = format!(
            "description = \"deep\"\nx = {}1{}\n",
            "{ a = ".repeat(depth),
            " }".repeat(depth)
        );
        assert!(parse(&inline, "deep.toml").is_err());
    }
}

#[test]
fn nan_and_infinite_numbers_name_the_field() {
    let base = include_str!("../../scenes/tuned.toml");
    for (from, to, field) in [
        ("kp = 400.0", "kp = nan", "kp"),
        ("kv = 20.0", "kv = inf", "kv"),
        ("dt = 0.001", "dt = -0.001", "dt"),
        ("duration = 10.0", "duration = 1e308", "duration"),
        ("x = [0.1, 0.24]", "x = [nan, 0.24]", "target"),
    ] {
        let text = base.replacen(from, to, 1);
        assert_ne!(text, base, "{from} not found in the tuned scene");
        let e = parse(&text, "tuned.toml").unwrap_err().to_string();
        assert!(e.contains(field), "{to}: {e}");
    }
}
