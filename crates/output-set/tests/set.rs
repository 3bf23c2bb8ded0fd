//! The output set's promises, checked on a real file system: all files or none, no temporary
//! file left, what is not a regular file never replaced, and a signal mid-run cleaned up.

#![allow(clippy::unwrap_used, reason = "tests")]

use std::io::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};

use output_set::{OutputError, OutputSet};

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn a_set_appears_whole_and_a_failed_set_leaves_the_previous_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut set = OutputSet::new();
    set.write(d.join("a.txt"), b"new a").unwrap();
    let mut b = set.create(d.join("b.csv")).unwrap();
    b.write_all(b"new b").unwrap();
    b.finish().unwrap();
    // Nothing is in place before the commit; only the two temporary files exist.
    assert_eq!(names(d).iter().filter(|n| n.ends_with(".tmp")).count(), 2);
    assert!(!d.join("a.txt").exists());
    let written = set.commit().unwrap();
    assert_eq!(written, [d.join("a.txt"), d.join("b.csv")]);
    assert_eq!(names(d), ["a.txt", "b.csv"]);

    // A second run whose third output is a folder: nothing of it lands.
    std::fs::create_dir(d.join("c.json")).unwrap();
    let mut set = OutputSet::new();
    set.write(d.join("a.txt"), b"newer a").unwrap();
    set.write(d.join("b.csv"), b"newer b").unwrap();
    let error = set.write(d.join("c.json"), b"{}").unwrap_err();
    assert!(matches!(error, OutputError::IsFolder { .. }), "{error}");
    assert_eq!(
        error.to_string(),
        format!("{} is a folder, not a file", d.join("c.json").display())
    );
    drop(set);
    assert_eq!(names(d), ["a.txt", "b.csv", "c.json"]);
    assert_eq!(read(&d.join("a.txt")), "new a");
    assert_eq!(read(&d.join("b.csv")), "new b");
}

#[test]
fn an_unfinished_stream_stops_the_commit_and_replaces_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("frames.csv"), "old").unwrap();
    let mut set = OutputSet::new();
    set.write(d.join("summary.json"), b"{}").unwrap();
    let mut frames = set.create(d.join("frames.csv")).unwrap();
    frames.write_all(b"half").unwrap();
    drop(frames); // an early return: never finished
    let error = set.commit().unwrap_err();
    assert!(matches!(error, OutputError::Unfinished { .. }), "{error}");
    assert_eq!(names(d), ["frames.csv"]);
    assert_eq!(read(&d.join("frames.csv")), "old");
}

#[test]
fn the_same_file_twice_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut set = OutputSet::new();
    set.write(dir.path().join("x"), b"1").unwrap();
    let error = set.write(dir.path().join(".").join("x"), b"2").unwrap_err();
    assert!(matches!(error, OutputError::Duplicate { .. }), "{error}");
    // Another spelling of the same file, through a folder and `..`, is the same destination.
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let error = set
        .write(dir.path().join("sub").join("..").join("x"), b"3")
        .unwrap_err();
    assert!(matches!(error, OutputError::Duplicate { .. }), "{error}");
    drop(set);
    // And for a file that exists, through a linked folder.
    std::fs::write(dir.path().join("y"), "old").unwrap();
    std::os::unix::fs::symlink(dir.path(), dir.path().join("sub/up")).unwrap();
    let mut set = OutputSet::new();
    set.write(dir.path().join("y"), b"1").unwrap();
    let error = set.write(dir.path().join("sub/up/y"), b"2").unwrap_err();
    assert!(matches!(error, OutputError::Duplicate { .. }), "{error}");
}

#[test]
fn a_read_only_file_is_refused_and_kept() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("locked.csv");
    std::fs::write(&path, "keep").unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).unwrap();
    let mut set = OutputSet::new();
    let error = set.write(&path, b"new").unwrap_err();
    assert!(matches!(error, OutputError::ReadOnly { .. }), "{error}");
    assert_eq!(read(&path), "keep");
    assert_eq!(names(dir.path()), ["locked.csv"]);
}

#[test]
fn a_replaced_file_keeps_its_permissions() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.sh");
    std::fs::write(&path, "old").unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o750)).unwrap();
    let mut set = OutputSet::new();
    set.write(&path, b"new").unwrap();
    set.commit().unwrap();
    let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o750);
    assert_eq!(read(&path), "new");
}

#[test]
fn a_symbolic_link_is_followed_and_stays_a_link() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("real")).unwrap();
    std::fs::write(d.join("real/out.csv"), "old").unwrap();
    std::os::unix::fs::symlink("real/out.csv", d.join("link.csv")).unwrap();
    let mut set = OutputSet::new();
    set.write(d.join("link.csv"), b"new").unwrap();
    set.commit().unwrap();
    assert!(
        std::fs::symlink_metadata(d.join("link.csv"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(read(&d.join("real/out.csv")), "new");
    assert_eq!(names(&d.join("real")), ["out.csv"]);

    std::os::unix::fs::symlink("nowhere/x", d.join("dangling")).unwrap();
    let error = OutputSet::new()
        .write(d.join("dangling"), b"x")
        .unwrap_err();
    assert!(matches!(error, OutputError::DanglingLink { .. }), "{error}");
}

#[test]
fn a_missing_folder_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/out.csv");
    let error = OutputSet::new().write(&path, b"x").unwrap_err();
    assert!(matches!(error, OutputError::NoFolder { .. }), "{error}");
    assert!(error.to_string().contains("no/such"), "{error}");
}

#[test]
fn a_character_device_is_written_into_not_replaced() {
    use std::os::unix::fs::FileTypeExt as _;
    let mut set = OutputSet::new();
    set.write("/dev/null", b"whole").unwrap();
    let mut stream = set.create("/dev/zero").unwrap();
    stream.write_all(b"streamed").unwrap();
    stream.finish().unwrap();
    set.commit().unwrap();
    assert!(
        std::fs::symlink_metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn a_fifo_gets_the_bytes_and_stays_a_fifo() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::Builder::new()
            .name("fifo-reader".to_owned())
            .spawn(move || std::fs::read(fifo).unwrap())
            .unwrap()
    };
    let mut set = OutputSet::new();
    set.write(dir.path().join("beside.txt"), b"file").unwrap();
    set.write(&fifo, b"through the pipe").unwrap();
    set.commit().unwrap();
    assert_eq!(reader.join().unwrap(), b"through the pipe");
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    assert_eq!(read(&dir.path().join("beside.txt")), "file");
}

#[test]
fn a_broken_pipe_is_told_from_other_errors() {
    let pipe = OutputError::Stdout {
        cause: std::io::Error::from(std::io::ErrorKind::BrokenPipe),
    };
    let full = OutputError::Stdout {
        cause: std::io::Error::from(std::io::ErrorKind::StorageFull),
    };
    assert!(output_set::is_broken_pipe(&pipe));
    assert!(!output_set::is_broken_pipe(&full));
    assert!(output_set::is_broken_pipe(&std::io::Error::from(
        std::io::ErrorKind::BrokenPipe
    )));
}

/// The child half of the signal test: stages one file, starts a second, says "ready" and
/// waits to be killed. Runs only when the parent test starts it.
#[test]
fn signal_child() {
    let Some(dir) = std::env::var_os("OUTPUT_SET_SIGNAL_CHILD_DIR") else {
        return;
    };
    let dir = Path::new(&dir);
    output_set::remove_temporaries_on_signal().unwrap();
    let mut set = OutputSet::new();
    set.write(dir.join("a.txt"), b"new a").unwrap();
    let mut b = set.create(dir.join("b.txt")).unwrap();
    b.write_all(b"partial").unwrap();
    b.flush().unwrap();
    println!("ready");
    std::io::stdout().flush().unwrap();
    std::thread::sleep(std::time::Duration::from_secs(60));
    panic!("not killed");
}

#[test]
fn sigterm_and_sigint_remove_the_temporary_files_and_keep_the_old_set() {
    use std::io::BufRead as _;
    for (signal, status) in [("TERM", 143), ("INT", 130)] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("a.txt"), "old a").unwrap();
        std::fs::write(d.join("b.txt"), "old b").unwrap();
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "signal_child", "--nocapture", "--test-threads=1"])
            .env("OUTPUT_SET_SIGNAL_CHILD_DIR", d)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
        assert!(
            lines.any(|l| l.is_ok_and(|l| l.trim_end().ends_with("ready"))),
            "the child never got ready"
        );
        assert_eq!(names(d).iter().filter(|n| n.ends_with(".tmp")).count(), 2);
        let killed = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let exit = child.wait().unwrap();
        assert_eq!(exit.code(), Some(status), "SIG{signal}");
        assert_eq!(names(d), ["a.txt", "b.txt"], "SIG{signal}");
        assert_eq!(read(&d.join("a.txt")), "old a");
        assert_eq!(read(&d.join("b.txt")), "old b");
    }
}
