//! Helpers shared by the CLI tests.

use std::path::Path;
use std::process::{Command, Output};

/// Runs the `fluidbed` binary with `args`.
#[allow(dead_code)]
pub fn fluidbed(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fluidbed"))
        .args(args)
        .output()
        .expect("run fluidbed")
}

/// The stderr of a run, as text.
#[allow(dead_code)]
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts that `page` (a report.html) exists, and that every `src="…"` / `href="…"` it holds
/// names a file that exists relative to it; returns the referenced paths.
#[allow(dead_code)]
pub fn report_references(page: &Path) -> Vec<String> {
    let html = std::fs::read_to_string(page).expect("report.html");
    let dir = page.parent().unwrap();
    let mut refs = Vec::new();
    for attr in ["src=\"", "href=\""] {
        for part in html.split(attr).skip(1) {
            let r = part.split('"').next().unwrap().to_string();
            assert!(
                dir.join(&r).is_file(),
                "{}: {r} does not exist",
                page.display()
            );
            refs.push(r);
        }
    }
    assert!(html.contains(env!("CARGO_PKG_VERSION")));
    refs
}
