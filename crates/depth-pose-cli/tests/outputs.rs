//! `-o` naming what is not a regular file (#23): a device node or FIFO is written into and
//! stays what it is, a symbolic link stays a link with its target replaced, a read-only file
//! is refused and kept.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn depth_pose(args: &[&str], output: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_depth-pose"))
        .args(args)
        .arg("-o")
        .arg(output)
        .output()
        .expect("the binary runs")
}

/// A synthesised three-frame sequence and the `score` arguments that read it.
fn sequence(dir: &Path) -> Vec<String> {
    let seq = dir.join("seq");
    let made = Command::new(env!("CARGO_BIN_EXE_depth-pose"))
        .arg("synth")
        .arg("--out")
        .arg(&seq)
        .args(["--frames", "3"])
        .output()
        .expect("the binary runs");
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let s = seq.display();
    vec![
        "score".to_owned(),
        "--keypoints".to_owned(),
        format!("{s}/keypoints"),
        "--depth".to_owned(),
        format!("{s}/depth"),
        "--intrinsics".to_owned(),
        format!("{s}/intrinsics.json"),
        "--settings".to_owned(),
        format!("{s}/settings.json"),
    ]
}

fn args(owned: &[String]) -> Vec<&str> {
    owned.iter().map(String::as_str).collect()
}

fn file_type(path: &Path) -> std::fs::FileType {
    std::fs::symlink_metadata(path).expect("exists").file_type()
}

#[test]
fn a_fifo_and_a_device_node_are_written_into_not_replaced() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = tempfile::tempdir().expect("tempdir");
    let score = sequence(dir.path());

    let fifo = dir.path().join("rula.pipe");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .expect("mkfifo")
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::Builder::new()
            .name("fifo-reader".to_owned())
            .spawn(move || std::fs::read_to_string(fifo).expect("read the fifo"))
            .expect("thread")
    };
    let run = depth_pose(&args(&score), &fifo);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let csv = reader.join().expect("reader");
    assert!(
        csv.starts_with("frame,") && csv.lines().count() == 4,
        "{csv}"
    );
    assert!(file_type(&fifo).is_fifo());

    // A null device of our own (root only: mknod), so that the old behaviour would destroy
    // this node and not the machine's /dev/null.
    let node: PathBuf = dir.path().join("null");
    let made = Command::new("mknod")
        .arg(&node)
        .args(["c", "1", "3"])
        .status();
    if made.is_ok_and(|s| s.success()) {
        let run = depth_pose(&args(&score), &node);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert!(file_type(&node).is_char_device());
    }
}

#[test]
fn a_symbolic_link_is_followed_and_a_read_only_file_refused() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().expect("tempdir");
    let score = sequence(dir.path());

    std::fs::create_dir(dir.path().join("results")).expect("mkdir");
    let target = dir.path().join("results/rula.csv");
    std::fs::write(&target, "old").expect("write");
    let link = dir.path().join("latest.csv");
    std::os::unix::fs::symlink("results/rula.csv", &link).expect("symlink");
    let run = depth_pose(&args(&score), &link);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(file_type(&link).is_symlink());
    assert!(
        std::fs::read_to_string(&target)
            .expect("read")
            .starts_with("frame,")
    );

    let locked = dir.path().join("locked.csv");
    std::fs::write(&locked, "keep").expect("write");
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o444)).expect("chmod");
    let run = depth_pose(&args(&score), &locked);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr
            .trim_end()
            .ends_with("locked.csv is read-only: not replacing it"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&locked).expect("read"), "keep");
}
