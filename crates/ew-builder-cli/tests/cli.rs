//! The `ew-builder` binary: build with a profile file, check the result, reject bad input.

use std::process::Command;

fn ew_builder() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ew-builder"))
}

#[test]
fn build_then_check_with_a_profile_file() {
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("operator.toml");
    std::fs::write(
        &profile,
        "name = \"test operator\"\nforearm_m = 0.28\nresolution_m = 0.01\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let run = ew_builder()
        .args(["build", "--no-preview", "--allow-low-fidelity", "--profile"])
        .arg(&profile)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("recall") && stdout.contains("Hausdorff"),
        "{stdout}"
    );
    for name in ["ew.json", "ew.ply", "ew.obj", "ew.stl", "report.json"] {
        assert!(out.join(name).exists(), "{name} missing");
    }
    let check = ew_builder()
        .arg("check")
        .arg(out.join("ew.json"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&check.stdout);
    assert!(check.status.success(), "{text}");
    assert!(
        text.contains("valid EW file")
            && text.contains("test operator")
            && text.contains("fidelity: recall"),
        "{text}"
    );
}

#[test]
fn invalid_profile_fails_with_the_field_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("bad.toml");
    std::fs::write(&profile, "upper_arm_m = 3.0\n").unwrap();
    let out = dir.path().join("out");
    let run = ew_builder()
        .args(["build", "--profile"])
        .arg(&profile)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("upper_arm_m") && stderr.contains('3'),
        "{stderr}"
    );
    // The file, the field and its range, once each, on one line.
    assert_eq!(stderr.matches("bad.toml").count(), 1, "{stderr}");
    assert!(
        stderr
            .lines()
            .any(|line| line.contains("bad.toml: invalid operator profile")
                && line.contains("0.05..=1")),
        "{stderr}"
    );
    assert!(!out.join("ew.json").exists());
}

#[test]
fn check_rejects_a_corrupted_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ew.json");
    std::fs::write(
        &path,
        "{\"format\": \"ergonomic-workspace\", \"version\": 1}",
    )
    .unwrap();
    let run = ew_builder().arg("check").arg(&path).output().unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("ew.json"));
}

#[test]
fn profile_prints_the_default_profile_as_toml() {
    let run = ew_builder().arg("profile").output().unwrap();
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success());
    assert!(
        text.contains("upper_arm_m = 0.3") && text.contains("[sweep]"),
        "{text}"
    );
}
