//! End-to-end tests of the `teleop-sim` binary: scenario names that would leave the output
//! folder (a closed or full stdout: `outputs.rs`).

use std::path::Path;
use std::process::Command;

fn teleop_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_teleop-sim"))
}

/// A short scenario named `name` on the first-order follower.
fn scenario(name: &str) -> String {
    format!(
        "name = {name:?}\n[simulation]\nmax_duration_s = 1.0\n[follower]\nmodel = \"kinematic\"\n\
         [[steps]]\nkind = \"pause\"\nduration_s = 0.2\n"
    )
}

/// Every file below `dir`, relative to it.
fn files_below(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(folder) = stack.pop() {
        for entry in std::fs::read_dir(&folder).expect("the folder lists") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                stack.push(path.clone());
            }
            let relative = path.strip_prefix(dir).expect("below dir");
            found.push(relative.display().to_string());
        }
    }
    found.sort();
    found
}

#[test]
fn a_scenario_name_that_leaves_the_output_folder_or_is_empty_is_refused() {
    for name in ["../../escape", "sub/dir", "..", "", "   "] {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.toml");
        std::fs::write(&file, scenario(name)).unwrap();
        let out = dir.path().join("a/b/out");
        let run = teleop_sim()
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .args(["--coarse", "--controllers", "proposed"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{name:?}: {stderr}");
        assert!(
            stderr.starts_with(&format!(
                "error: invalid scenario {}, field name = {name:?} (allowed a non-empty name without '/'",
                file.display()
            )),
            "{name:?}: {stderr}"
        );
        assert_eq!(stderr.lines().count(), 1, "{name:?}: {stderr}");
        // Nothing written anywhere: not in --out, not above it.
        assert_eq!(files_below(dir.path()), ["s.toml"], "{name:?}");
    }
}
