#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! Writes the output files of one run as a set: all of them or none.
//!
//! Every tool of the workspace writes its outputs through an [`OutputSet`]:
//!
//! 1. Each file is written under a temporary name in its destination folder
//!    (`.NAME.PID-N.tmp`), either whole ([`OutputSet::write`]) or streamed
//!    ([`OutputSet::create`] and [`OutputFile::finish`]), and synced.
//! 2. [`OutputSet::commit`] renames them into place only when every file of the set is
//!    complete, then syncs the folders, so the folder holds either the previous set or the
//!    whole new one.
//! 3. On any error, or when the set is dropped without a commit, the temporary files are
//!    removed. A command-line tool calls [`remove_temporaries_on_signal`] once at start-up so
//!    that SIGINT, SIGTERM and SIGHUP also remove them (a commit under way is finished first).
//!
//! What a destination may be:
//!
//! - a missing file or a regular file: staged and renamed; a replaced file keeps its
//!   permissions; a **read-only** file (no write bit) is refused, not replaced;
//! - a **character device or a FIFO** (`/dev/null`, `/dev/stdout`, a named pipe): written
//!   straight into, never renamed over (so `-o /dev/null` does not destroy `/dev/null`);
//!   such a file cannot be taken back, so whole-file contents ([`OutputSet::write`]) go out at
//!   the commit, after every staged file is complete and before any is renamed;
//! - a **symbolic link** is followed: its target is what gets replaced, the link stays (a
//!   dangling link is refused);
//! - anything else (a folder, a block device, a socket) is refused with the reason.
//!
//! Standard output is written with [`print()`], which reports a closed or full stdout as an
//! error instead of a panic; [`is_broken_pipe`] tells a closed pipe (`tool | head`), which the
//! tools end quietly with status [`BROKEN_PIPE_EXIT_STATUS`], from a real failure.
//!
//! ```
//! # fn main() -> Result<(), output_set::OutputError> {
//! # let dir = tempfile::tempdir().map_err(|cause| output_set::OutputError::Io { path: ".".into(), cause })?;
//! use std::io::Write as _;
//!
//! let mut set = output_set::OutputSet::new();
//! set.write(dir.path().join("summary.json"), b"{}\n")?;
//! let mut frames = set.create(dir.path().join("frames.csv"))?;
//! writeln!(frames, "frame,score").map_err(|cause| frames.error(cause))?;
//! frames.finish()?;
//! let written = set.commit()?; // both files appear together, or neither does
//! assert_eq!(written.len(), 2);
//! # Ok(())
//! # }
//! ```

#[cfg(feature = "testing")]
pub mod testing;

use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// The exit status of a tool whose standard output was closed early (`tool | head`): 128 + 13
/// (SIGPIPE), what a shell reports for a program the closed pipe ended.
pub const BROKEN_PIPE_EXIT_STATUS: u8 = 141;

/// An output that could not be written, or a destination that is not replaced.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// Creating, writing, syncing or renaming failed.
    #[error("cannot write {}: {cause}", path.display())]
    Io {
        /// The destination.
        path: PathBuf,
        /// What the system said.
        cause: io::Error,
    },
    /// The destination is a folder.
    #[error("{} is a folder, not a file", path.display())]
    IsFolder {
        /// The destination.
        path: PathBuf,
    },
    /// The destination is a regular file without any write permission.
    #[error("{} is read-only: not replacing it", path.display())]
    ReadOnly {
        /// The destination.
        path: PathBuf,
    },
    /// The destination is neither a regular file, a character device nor a FIFO.
    #[error(
        "{} is a {kind}: an output must be a regular file, a character device or a FIFO",
        path.display()
    )]
    Unsupported {
        /// The destination.
        path: PathBuf,
        /// What it is (`block device`, `socket`).
        kind: &'static str,
    },
    /// The destination is a symbolic link whose target does not exist.
    #[error("{} is a symbolic link to {}, which does not exist", path.display(), target.display())]
    DanglingLink {
        /// The destination.
        path: PathBuf,
        /// Where the link points.
        target: PathBuf,
    },
    /// The destination's folder does not exist.
    #[error("cannot write {}: folder {} does not exist", path.display(), folder.display())]
    NoFolder {
        /// The destination.
        path: PathBuf,
        /// Its folder.
        folder: PathBuf,
    },
    /// Two outputs of one set name the same file.
    #[error("{} is named twice in one set of outputs", path.display())]
    Duplicate {
        /// The destination.
        path: PathBuf,
    },
    /// A streamed file was not finished before the set was committed.
    #[error("{} was not finished before the outputs were committed", path.display())]
    Unfinished {
        /// The destination.
        path: PathBuf,
    },
    /// Standard output is closed or cannot take the text.
    #[error("cannot write to standard output: {cause}")]
    Stdout {
        /// What the system said.
        cause: io::Error,
    },
    /// The signal handler could not be installed.
    #[error("cannot install the SIGINT/SIGTERM handler: {cause}")]
    Signal {
        /// What the system said.
        cause: io::Error,
    },
}

impl OutputError {
    /// The system's error behind this one, if any.
    #[must_use]
    pub fn io_cause(&self) -> Option<&io::Error> {
        match self {
            Self::Io { cause, .. } | Self::Stdout { cause } | Self::Signal { cause } => Some(cause),
            _ => None,
        }
    }
}

/// Whether `error` (one link of an error chain) is a closed standard output or pipe.
///
/// A tool checks every link of its error chain (`anyhow::Error::chain`) and, when one is,
/// ends quietly with [`BROKEN_PIPE_EXIT_STATUS`].
#[must_use]
pub fn is_broken_pipe(error: &(dyn std::error::Error + 'static)) -> bool {
    let io = error
        .downcast_ref::<OutputError>()
        .and_then(OutputError::io_cause)
        .or_else(|| error.downcast_ref::<io::Error>());
    io.is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe)
}

/// Writes `text` to standard output and flushes it.
///
/// # Errors
/// [`OutputError::Stdout`] when stdout is closed (a broken pipe, see [`is_broken_pipe`]) or
/// cannot take the text (a full disk).
pub fn print(text: impl std::fmt::Display) -> Result<(), OutputError> {
    let mut out = io::stdout().lock();
    write!(out, "{text}")
        .and_then(|()| out.flush())
        .map_err(|cause| OutputError::Stdout { cause })
}

/// [`print()`] followed by a newline.
///
/// # Errors
/// As [`print()`].
pub fn println(text: impl std::fmt::Display) -> Result<(), OutputError> {
    print(format_args!("{text}\n"))
}

/// The temporary files of every set not yet committed or removed, for the signal handler.
/// A commit holds the lock from its first rename to its last, so a signal waits for it.
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Numbers the temporary files of this process.
static NEXT_TEMPORARY: AtomicU64 = AtomicU64::new(0);

fn temporaries() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves the list as it was: still usable.
    TEMPORARIES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn forget(list: &mut Vec<PathBuf>, path: &Path) {
    if let Some(i) = list.iter().position(|p| p == path) {
        list.swap_remove(i);
    }
}

/// Removes every temporary file of this process on SIGINT, SIGTERM or SIGHUP, then exits with
/// 128 + the signal's number. A commit under way is finished first (its set is then whole).
/// Call it once, at the start of `main`; calling it again does nothing.
///
/// # Errors
/// [`OutputError::Signal`] when the handler cannot be registered.
pub fn remove_temporaries_on_signal() -> Result<(), OutputError> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    static INSTALLED: AtomicBool = AtomicBool::new(false);
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return Ok(());
    }
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])
        .map_err(|cause| OutputError::Signal { cause })?;
    std::thread::Builder::new()
        .name("output-set-signals".to_owned())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                let mut list = temporaries();
                for path in list.drain(..) {
                    let _ = fs::remove_file(&path);
                }
                std::process::exit(128 + signal);
            }
        })
        .map_err(|cause| OutputError::Signal { cause })?;
    Ok(())
}

/// Where one output goes.
#[derive(Debug)]
enum Destination {
    /// Written under `temporary`, renamed to `path` at the commit.
    Staged { temporary: PathBuf, path: PathBuf },
    /// A character device or FIFO, written straight into; `pending` holds whole-file contents
    /// that go out at the commit.
    Direct {
        path: PathBuf,
        pending: Option<Vec<u8>>,
    },
}

#[derive(Debug)]
struct Entry {
    /// The path as the caller named it (what errors and the commit's list show).
    named: PathBuf,
    destination: Destination,
    finished: Arc<AtomicBool>,
}

/// The output files of one run, written all together or not at all (see the crate's docs).
#[derive(Debug, Default)]
pub struct OutputSet {
    entries: Vec<Entry>,
}

impl OutputSet {
    /// An empty set.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a file whose whole content is `bytes`.
    ///
    /// # Errors
    /// A destination that is not replaced (see the crate's docs), a name already in the set, or
    /// the temporary file's I/O error; the set is unchanged.
    pub fn write(&mut self, path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), OutputError> {
        let named = path.as_ref().to_owned();
        let target = self.check(&named)?;
        let finished = Arc::new(AtomicBool::new(true));
        match target {
            Target::Regular { path, replaced } => {
                let (temporary, file) = create_temporary(&named, &path, replaced.as_ref())?;
                let mut writer = BufWriter::new(file);
                let result = writer
                    .write_all(bytes)
                    .and_then(|()| writer.flush())
                    .and_then(|()| writer.get_ref().sync_all());
                if let Err(cause) = result {
                    drop(writer);
                    remove_temporary(&temporary);
                    return Err(OutputError::Io { path: named, cause });
                }
                self.entries.push(Entry {
                    named,
                    destination: Destination::Staged { temporary, path },
                    finished,
                });
            }
            Target::Direct { path } => self.entries.push(Entry {
                named,
                destination: Destination::Direct {
                    path,
                    pending: Some(bytes.to_vec()),
                },
                finished,
            }),
        }
        Ok(())
    }

    /// Adds a file to be streamed: write into the returned [`OutputFile`], then call its
    /// [`OutputFile::finish`] before [`OutputSet::commit`]. A character device or FIFO is opened
    /// now and receives the data as it is written.
    ///
    /// # Errors
    /// As [`OutputSet::write`].
    pub fn create(&mut self, path: impl AsRef<Path>) -> Result<OutputFile, OutputError> {
        let named = path.as_ref().to_owned();
        let target = self.check(&named)?;
        let finished = Arc::new(AtomicBool::new(false));
        let (destination, file, sync) = match target {
            Target::Regular { path, replaced } => {
                let (temporary, file) = create_temporary(&named, &path, replaced.as_ref())?;
                (Destination::Staged { temporary, path }, file, true)
            }
            Target::Direct { path } => {
                let file = OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .map_err(|cause| OutputError::Io {
                        path: named.clone(),
                        cause,
                    })?;
                (
                    Destination::Direct {
                        path,
                        pending: None,
                    },
                    file,
                    false,
                )
            }
        };
        self.entries.push(Entry {
            named: named.clone(),
            destination,
            finished: Arc::clone(&finished),
        });
        Ok(OutputFile {
            writer: BufWriter::with_capacity(1 << 16, file),
            named,
            sync,
            finished,
        })
    }

    /// The paths in the set so far, as they were named.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.entries.iter().map(|e| e.named.as_path())
    }

    /// Puts every file of the set in place: whole-file contents for devices and FIFOs are
    /// written, then every staged file is renamed to its name and the folders are synced.
    /// Returns the paths as they were named, in the order they were added.
    ///
    /// # Errors
    /// [`OutputError::Unfinished`] when a streamed file was not finished, or the first I/O
    /// error; before the first rename nothing is replaced and every temporary file is removed.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        if let Some(entry) = self
            .entries
            .iter()
            .find(|e| !e.finished.load(Ordering::SeqCst))
        {
            return Err(OutputError::Unfinished {
                path: entry.named.clone(),
            });
        }
        for entry in &mut self.entries {
            if let Destination::Direct { path, pending } = &mut entry.destination {
                if let Some(bytes) = pending.take() {
                    OpenOptions::new()
                        .write(true)
                        .open(&*path)
                        .and_then(|mut f| f.write_all(&bytes).and_then(|()| f.flush()))
                        .map_err(|cause| OutputError::Io {
                            path: entry.named.clone(),
                            cause,
                        })?;
                }
            }
        }
        let mut folders: Vec<PathBuf> = Vec::new();
        {
            let mut list = temporaries();
            for entry in &self.entries {
                if let Destination::Staged { temporary, path } = &entry.destination {
                    fs::rename(temporary, path).map_err(|cause| OutputError::Io {
                        path: entry.named.clone(),
                        cause,
                    })?;
                    forget(&mut list, temporary);
                    let folder = folder_of(path).to_owned();
                    if !folders.contains(&folder) {
                        folders.push(folder);
                    }
                }
            }
        }
        let entries = std::mem::take(&mut self.entries);
        for folder in &folders {
            File::open(folder)
                .and_then(|f| f.sync_all())
                .map_err(|cause| OutputError::Io {
                    path: folder.clone(),
                    cause,
                })?;
        }
        Ok(entries.into_iter().map(|e| e.named).collect())
    }

    /// Checks a destination before anything is written to it.
    fn check(&self, named: &Path) -> Result<Target, OutputError> {
        let target = classify(named)?;
        let resolved = match &target {
            Target::Regular { path, .. } | Target::Direct { path } => path,
        };
        let taken = self.entries.iter().any(|e| match &e.destination {
            Destination::Staged { path, .. } | Destination::Direct { path, .. } => path == resolved,
        });
        if taken {
            return Err(OutputError::Duplicate {
                path: named.to_owned(),
            });
        }
        Ok(target)
    }
}

impl Drop for OutputSet {
    /// Removes the temporary files of a set that was not committed.
    fn drop(&mut self) {
        for entry in &self.entries {
            if let Destination::Staged { temporary, .. } = &entry.destination {
                remove_temporary(temporary);
            }
        }
    }
}

/// A file of an [`OutputSet`] being streamed. Buffered; [`OutputFile::finish`] flushes and
/// syncs it, and only a finished file lets the set commit.
#[derive(Debug)]
pub struct OutputFile {
    writer: BufWriter<File>,
    named: PathBuf,
    sync: bool,
    finished: Arc<AtomicBool>,
}

impl OutputFile {
    /// The path as it was named.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.named
    }

    /// An [`OutputError::Io`] naming this file, for an error of a write into it.
    #[must_use]
    pub fn error(&self, cause: io::Error) -> OutputError {
        OutputError::Io {
            path: self.named.clone(),
            cause,
        }
    }

    /// Flushes and syncs the file: it is complete.
    ///
    /// # Errors
    /// The I/O error, naming the file.
    pub fn finish(mut self) -> Result<(), OutputError> {
        let result = self.writer.flush().and_then(|()| {
            if self.sync {
                self.writer.get_ref().sync_all()
            } else {
                Ok(())
            }
        });
        result.map_err(|cause| self.error(cause))?;
        self.finished.store(true, Ordering::SeqCst);
        Ok(())
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.writer.write_all(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush()
    }
}

/// What a destination is, once symbolic links are followed.
#[derive(Debug)]
enum Target {
    /// A regular file (`replaced` holds its metadata when it exists) or a new one.
    Regular {
        path: PathBuf,
        replaced: Option<fs::Metadata>,
    },
    /// A character device or a FIFO.
    Direct { path: PathBuf },
}

fn classify(named: &Path) -> Result<Target, OutputError> {
    let io_error = |cause| OutputError::Io {
        path: named.to_owned(),
        cause,
    };
    let mut path = named.to_owned();
    let metadata = match fs::symlink_metadata(&path) {
        Ok(m) if m.file_type().is_symlink() => match fs::metadata(&path) {
            Ok(m) => {
                path = fs::canonicalize(&path).map_err(io_error)?;
                Some(m)
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Err(OutputError::DanglingLink {
                    path: named.to_owned(),
                    target: fs::read_link(named).unwrap_or_default(),
                });
            }
            Err(e) => return Err(io_error(e)),
        },
        Ok(m) => Some(m),
        Err(e) if e.kind() == io::ErrorKind::NotFound => None,
        Err(e) => return Err(io_error(e)),
    };
    let Some(metadata) = metadata else {
        let folder = folder_of(&path);
        return if folder.is_dir() {
            // The folder resolved, so that two names of one file (`d/x`, `d/sub/../x`, a
            // linked folder) are one destination of the set.
            let folder = fs::canonicalize(folder).map_err(io_error)?;
            Ok(Target::Regular {
                path: folder.join(path.file_name().unwrap_or_default()),
                replaced: None,
            })
        } else {
            Err(OutputError::NoFolder {
                path: named.to_owned(),
                folder: folder.to_owned(),
            })
        };
    };
    let kind = metadata.file_type();
    if kind.is_file() {
        if metadata.permissions().readonly() {
            return Err(OutputError::ReadOnly {
                path: named.to_owned(),
            });
        }
        return Ok(Target::Regular {
            path: fs::canonicalize(&path).map_err(io_error)?,
            replaced: Some(metadata),
        });
    }
    if kind.is_dir() {
        return Err(OutputError::IsFolder {
            path: named.to_owned(),
        });
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if kind.is_char_device() || kind.is_fifo() {
            return Ok(Target::Direct { path });
        }
        let what = if kind.is_block_device() {
            "block device"
        } else if kind.is_socket() {
            "socket"
        } else {
            "special file"
        };
        Err(OutputError::Unsupported {
            path: named.to_owned(),
            kind: what,
        })
    }
    #[cfg(not(unix))]
    Err(OutputError::Unsupported {
        path: named.to_owned(),
        kind: "special file",
    })
}

/// The folder a file is in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    }
}

/// Creates a new temporary file beside `path`, with the permissions of the file it replaces.
fn create_temporary(
    named: &Path,
    path: &Path,
    replaced: Option<&fs::Metadata>,
) -> Result<(PathBuf, File), OutputError> {
    let io_error = |cause| OutputError::Io {
        path: named.to_owned(),
        cause,
    };
    let mut name = OsString::from(".");
    name.push(path.file_name().unwrap_or_default());
    name.push(format!(
        ".{}-{}.tmp",
        std::process::id(),
        NEXT_TEMPORARY.fetch_add(1, Ordering::Relaxed)
    ));
    let temporary = folder_of(path).join(name);
    // Registered before it exists, so a signal between the two still removes it.
    temporaries().push(temporary.clone());
    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temporary)
        .map_err(|cause| {
            forget(&mut temporaries(), &temporary);
            io_error(cause)
        })?;
    if let Some(metadata) = replaced {
        if let Err(cause) = file.set_permissions(metadata.permissions()) {
            drop(file);
            remove_temporary(&temporary);
            return Err(io_error(cause));
        }
    }
    Ok((temporary, file))
}

fn remove_temporary(temporary: &Path) {
    let mut list = temporaries();
    // Best effort: it may already be gone.
    let _ = fs::remove_file(temporary);
    forget(&mut list, temporary);
}
