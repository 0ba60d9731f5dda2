//! What several end-to-end tests share: the workspace's plugins, really built.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

pub use peri_tests::workspace;

/// cargo, as running this test.
pub fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

/// Runs a cargo build, panicking with its output when it fails.
pub fn build(cmd: &mut Command) {
    let out = cmd.output().expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo build failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The workspace's plugins, built once into a target directory of their own (so this
/// never waits on the build lock of the test run itself); returns their directory.
pub fn plugin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let target = workspace().join("target/plugin-tests");
        build(
            cargo()
                .current_dir(workspace())
                .env("CARGO_TARGET_DIR", &target)
                .args(["build", "--release", "-q"])
                .args(peri_tests::PLUGIN_CRATES.iter().flat_map(|c| ["-p", c])),
        );
        target.join("release")
    })
}

/// `text` with every `plugin("NAME"` of a workspace plugin pointed at its built library.
pub fn with_built_plugins(text: &str) -> String {
    let mut out = text.to_owned();
    for name in ["microplastic", "fatigue", "pmb"] {
        let needle = format!("plugin(\"{name}\"");
        if out.contains(&needle) {
            let lib = plugin_dir().join(peri_plugin::host::file_name(name));
            out = out.replace(&needle, &format!("plugin(\"{}\"", lib.display()));
        }
    }
    out
}
