//! The commit the library is built from, for the metadata of every recording and sweep:
//! `PARALLEL_NPD_GIT_COMMIT`, read from a git checkout or from the `.cargo_vcs_info.json`
//! that `cargo package` writes into a published crate; unset when neither is there.

use std::path::Path;
use std::process::Command;

fn main() {
    let root = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let root = Path::new(&root);
    // Watch only files that exist: a missing one would rebuild the crate every time.
    if root.join(".cargo_vcs_info.json").exists() {
        println!("cargo:rerun-if-changed=.cargo_vcs_info.json");
    } else {
        println!("cargo:rerun-if-changed=build.rs");
    }
    if let Some(commit) = published_commit(root).or_else(|| checkout_commit(root)) {
        println!("cargo:rustc-env=PARALLEL_NPD_GIT_COMMIT={commit}");
    }
}

/// `"sha1": "..."` of a published crate's `.cargo_vcs_info.json`.
fn published_commit(root: &Path) -> Option<String> {
    let text = std::fs::read_to_string(root.join(".cargo_vcs_info.json")).ok()?;
    let after = text.split("\"sha1\"").nth(1)?;
    let sha = after.split('"').nth(1)?;
    Some(sha.chars().take(12).collect())
}

/// `git rev-parse` in a checkout. The build script runs again when HEAD or the branch it names
/// moves.
fn checkout_commit(root: &Path) -> Option<String> {
    let git = |args: &[&str]| {
        let out = Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()?;
        out.status
            .success()
            .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
    };
    let mut watched = vec![git(&["rev-parse", "--git-path", "HEAD"])?];
    watched.extend(git(&["rev-parse", "--git-path", "packed-refs"]));
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watched.extend(git(&["rev-parse", "--git-path", &branch]));
    }
    for path in watched {
        let path = root.join(path);
        if path.exists() {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    git(&["rev-parse", "--short=12", "HEAD"])
}
