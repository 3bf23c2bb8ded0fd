//! What the tools' own tests hand a child process as its standard output to check how it ends
//! (feature `testing`, for dev-dependencies only): a pipe whose reader has gone, as in
//! `tool | head` after `head` has exited, and a device that is always full.

use std::process::Stdio;

/// The write end of a pipe whose read end is already closed: every write the child makes gets
/// a broken pipe (EPIPE), however soon it writes.
///
/// # Panics
///
/// When the system cannot make a pipe (a test set-up failure, not a result).
#[must_use]
pub fn closed_pipe() -> Stdio {
    let (reader, writer) = std::io::pipe().expect("a pipe for the test");
    drop(reader);
    Stdio::from(writer)
}

/// `/dev/full`: every write fails with ENOSPC, as on a full disk.
///
/// # Panics
///
/// When `/dev/full` cannot be opened for writing (a test set-up failure, not a result).
#[must_use]
pub fn full_device() -> Stdio {
    Stdio::from(
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full opens for writing"),
    )
}

#[cfg(test)]
mod tests {
    use std::io::Write as _;
    use std::process::Command;

    #[test]
    fn a_child_writing_into_the_closed_pipe_gets_a_broken_pipe() {
        // `sh` ignores nothing here: its `echo` builtin fails with EPIPE and the shell reports it.
        let out = Command::new("sh")
            .args(["-c", "trap '' PIPE; echo x || echo failed >&2"])
            .stdout(super::closed_pipe())
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        assert!(String::from_utf8_lossy(&out.stderr).contains("failed"));
    }

    #[test]
    fn the_full_device_refuses_every_write() {
        let mut full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let e = full.write_all(b"x").unwrap_err();
        assert_eq!(e.raw_os_error(), Some(28));
        let out = Command::new("sh")
            .args(["-c", "echo x || echo failed >&2"])
            .stdout(super::full_device())
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        assert!(String::from_utf8_lossy(&out.stderr).contains("failed"));
    }
}
