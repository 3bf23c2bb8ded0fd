//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong while building, checking or writing an Ergonomic Workspace.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EwBuilderError {
    /// A profile field is out of its allowed range (or not finite).
    #[error("invalid operator profile: {field} = {value} (allowed: {allowed})")]
    InvalidProfile {
        /// The offending field, as a dotted path (`sweep.elbow_bend_deg.step_deg`).
        field: String,
        /// The value found, as text.
        value: String,
        /// The allowed range or set.
        allowed: String,
    },
    /// A build setting is out of its allowed range (or not finite).
    #[error("invalid build setting: {field} = {value} (allowed: {allowed})")]
    InvalidSetting {
        /// The offending field, as a dotted path (`simplify.max_error_m`).
        field: &'static str,
        /// The value found.
        value: f64,
        /// The allowed range.
        allowed: &'static str,
    },
    /// The arm-only RULA thresholds in the profile were rejected by rula-core.
    #[error("invalid operator profile: rula thresholds: {cause}")]
    InvalidRula {
        /// rula-core's report (names the threshold and its range).
        cause: rula_core::RulaError,
    },
    /// A profile file failed validation: the file, then the reason.
    #[error("{path}: {cause}")]
    InProfileFile {
        /// The file (or `<string>`).
        path: PathBuf,
        /// What validation said ([`EwBuilderError::InvalidProfile`] or
        /// [`EwBuilderError::InvalidRula`]).
        cause: Box<EwBuilderError>,
    },
    /// A profile file could not be parsed.
    #[error("cannot parse profile {path}: {message}")]
    ProfileParse {
        /// The file (or `<string>`).
        path: PathBuf,
        /// Where (line and column where known) and what the parser said.
        message: String,
    },
    /// A profile file has an extension other than `.toml` or `.json`.
    #[error("profile {path} has an unknown extension (allowed: .toml, .json)")]
    ProfileFormat {
        /// The file.
        path: PathBuf,
    },
    /// The sweep produced no RULA-1 configuration, so there is no workspace to mesh.
    #[error("the sweep found no RULA-1 configuration ({configurations} configurations scored)")]
    EmptyWorkspace {
        /// How many configurations were scored.
        configurations: u64,
    },
    /// The reconstructed mesh failed a topological check (a bug or a pathological profile).
    #[error("reconstructed mesh is invalid: {reason}")]
    InvalidMesh {
        /// Which check failed, naming the offending element.
        reason: String,
    },
    /// The fidelity figures miss the required targets.
    #[error("fidelity below target: {figure} = {value} (required {required})")]
    FidelityBelowTarget {
        /// `recall`, `precision` or `hausdorff_m`.
        figure: &'static str,
        /// The measured value.
        value: f64,
        /// The target, with its direction (`>= 0.995`).
        required: String,
    },
    /// ew-query rejected the mesh or the file.
    #[error(transparent)]
    Ew(#[from] ew_query::EwError),
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] output_set::OutputError),
    /// Reading or writing a file failed.
    #[error("cannot {action} {path}: {cause}")]
    Io {
        /// `read` or `write`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        cause: std::io::Error,
    },
}

impl EwBuilderError {
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::InvalidProfile {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
