//! Messages fit for a terminal: no raw control characters, no 300-digit numbers, no
//! kilobyte-long quoted values.

use parallel_npd::scene::printable;

#[test]
fn control_characters_huge_numbers_and_long_values_are_tamed() {
    assert_eq!(printable("bell \u{7} here"), "bell \\u{7} here");
    let huge = format!("got {}", 1e300f64);
    assert!(huge.len() > 300);
    assert_eq!(printable(&huge), "got 1e300");
    assert_eq!(printable("got 0.001 and 12345"), "got 0.001 and 12345");
    let long = format!("found the string \"{}\"", "a".repeat(500));
    let shown = printable(&long);
    assert!(
        shown.len() < 160 && shown.ends_with("(500 characters)"),
        "{shown}"
    );
    assert_eq!(printable("two\nlines"), "two\nlines");
}

#[test]
fn a_scene_with_a_long_odd_value_gets_a_short_error() {
    let text = format!(
        "description = \"x\"\n[robot]\npreset = \"{}\\u0007\"\n[initial]\nx = [0.1, 0.2]\n\
         [target]\nx = [0.1, 0.24]\n[controller]\nlaw = \"zero_torque\"\n[simulation]\n\
         model = \"both\"\ndt = 0.001\ncontrol_period = 0.001\nduration = 1.0\n",
        "a".repeat(300)
    );
    let e = parallel_npd::scene::parse(&text, "odd.toml")
        .unwrap_err()
        .to_string();
    let shown = printable(&e);
    assert!(shown.len() < 260 && !shown.contains('\u{7}'), "{shown}");
}
