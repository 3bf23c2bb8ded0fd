//! Start-up work that takes long, with progress: building the EW's query structure (the
//! surface grid takes seconds on the default EW, minutes on a fine one).

use ew_query::{Acceleration, ErgonomicWorkspace, EwError, EwFile};

use crate::ports::Clock;

/// A start-up step's progress, for the adapter to log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartupProgress {
    /// A step started.
    Started {
        /// What it does.
        step: &'static str,
        /// How large the input is (e.g. the EW's triangle count).
        size: usize,
    },
    /// A step finished.
    Finished {
        /// What it did.
        step: &'static str,
        /// How long it took, s (on the loop's clock).
        elapsed_s: f64,
    },
}

impl std::fmt::Display for StartupProgress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Started { step, size } => write!(f, "{step}: started ({size} triangles)"),
            Self::Finished { step, elapsed_s } => write!(f, "{step}: done in {elapsed_s:.2} s"),
        }
    }
}

/// Builds the EW's query structure from a file already read, reporting when the build starts
/// and how long it took (ew-query's build has no finer progress to give).
///
/// # Errors
///
/// ew-query's [`EwError`] when the mesh is rejected (the adapter names the file).
pub fn build_workspace(
    file: &EwFile,
    acceleration: Acceleration,
    clock: &impl Clock,
    progress: &mut dyn FnMut(StartupProgress),
) -> Result<ErgonomicWorkspace, EwError> {
    let step = match acceleration {
        Acceleration::Bvh => "ew query structure (bvh)",
        _ => "ew query structure (bvh and surface grid)",
    };
    progress(StartupProgress::Started {
        step,
        size: file.triangles.len(),
    });
    let start_ns = clock.now_ns();
    let ew = ErgonomicWorkspace::from_file_with(file, acceleration)?;
    #[allow(clippy::cast_precision_loss, reason = "seconds for a log line")]
    let elapsed_s = clock.now_ns().saturating_sub(start_ns) as f64 * 1e-9;
    progress(StartupProgress::Finished { step, elapsed_s });
    Ok(ew)
}
