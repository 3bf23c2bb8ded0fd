//! The crate's one error type.

use std::path::PathBuf;

/// Why a node refuses to start, or a value is refused.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A command-line argument of the `--ros-args` section is malformed.
    #[error("command line: argument {index} `{arg}`: {reason}")]
    Argument {
        /// Position among the process's arguments (1 is the first after the program).
        index: usize,
        /// The argument as given.
        arg: String,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// A `--params-file` is unreadable or malformed.
    #[error("parameters file {}: {reason}", path.display())]
    ParamsFile {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line or the parameter's path where known.
        reason: String,
    },
    /// A topic name or a remap rule is not a valid ROS 2 name.
    #[error("name `{name}`: {reason}")]
    Name {
        /// The name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A parameter refused by a node's core (drivers-ros's parameter readers).
    #[error(transparent)]
    Core(#[from] drivers_ros::Error),
}

impl Error {
    pub(crate) fn invalid(
        name: &str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::Core(drivers_ros::Error::InvalidParameter {
            name: name.to_owned(),
            value: value.to_string(),
            allowed: allowed.into(),
        })
    }
}
