#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! Streaming reader and writer for Xsens MVN MVNX recordings, and REBA scoring of their frames.
//!
//! - [`Reader`] reads the header (subject, segments, sensors, joints,
//!   ergonomic joint angles, foot contacts, finger tracking) at once and then
//!   one [`Frame`] at a time, so memory stays bounded by one frame whatever
//!   the file size. MVNX 3 and 4, the `http://www.xsens.com/mvn/mvnx`
//!   namespace (default or prefixed) and gzip (`.mvnx.gz`) are supported.
//!   Arrays are looked up by the names the file defines ([`Header::segment`],
//!   [`Header::joint`]), never by position.
//! - [`Writer`] writes what the reader reads; [`synthetic`] builds recordings
//!   with known angles for tests and benchmarks.
//! - [`FrameScorer`] maps a frame's joint angles and segment positions to
//!   rula-core's REBA ([`ScoringSettings::imu_thesis`] or
//!   [`ScoringSettings::standard`]).
//! - [`optimal_frame`] finds the ergonomically optimal frame and its `h` and
//!   `d` for the cobot (spec `cobot-handover.md`, step 4).
//! - [`pass`] runs the whole pass over a recording (time window, idle filter, REBA per
//!   frame, summary, optimal frame) as `mvnx score`, `mvnx optimal` and `handover` do;
//!   [`frames_csv`] is its per-frame CSV.
//!
//! ```
//! use mvnx::rula_core::reba::profile::TaskInputs;
//! use mvnx::synthetic::{self, SyntheticPose};
//! use mvnx::{Configuration, FrameScorer, Reader, ScoringSettings, Writer, WriterSettings};
//!
//! // Write a one-frame recording with a 30° trunk flexion, then read and score it.
//! let header = synthetic::header(Configuration::FullBody, 60.0, 4);
//! let mut pose = SyntheticPose::default();
//! pose.measured.trunk_flexion_deg = 30.0;
//! let mut writer = Writer::new(Vec::new(), &header, WriterSettings::default())?;
//! writer.write_frame(&synthetic::frame(&header, &pose, 0, 0.0))?;
//! let bytes = writer.finish()?;
//!
//! let mut reader = Reader::new(bytes.as_slice())?;
//! let scorer = FrameScorer::new(reader.header(), ScoringSettings::standard(TaskInputs::default()))?;
//! let mut frame = mvnx::Frame::default();
//! assert!(reader.read_frame(&mut frame)?);
//! let score = scorer.score(&frame)?;
//! assert!((score.measured.trunk_flexion_deg - 30.0).abs() < 1e-9);
//! assert_eq!(score.reba.trunk.base, 3); // (20°, 60°] flexion
//! assert!(!reader.read_frame(&mut frame)?); // the end
//! # Ok::<(), mvnx::MvnxError>(())
//! ```

mod error;
#[cfg(feature = "figure")]
pub mod figure;
mod frame;
pub mod frames_csv;
mod header;
pub mod idle;
mod numbers;
pub mod optimal;
pub mod pass;
mod reader;
pub mod scoring;
pub mod summary;
pub mod synthetic;
mod writer;

pub use error::{Location, MvnxError};
pub use frame::{Channel, ChannelSet, Frame, FrameKind};
pub use header::{
    Configuration, ContactDefinition, ErgonomicJointAngle, Header, Joint, JointId, MvnInfo,
    Segment, SegmentId, SegmentPoint, Subject,
};
pub use nalgebra;
pub use optimal::{
    AnteroposteriorAxis, Handedness, OptimalFrame, OptimalRule, OptimalSearch, OptimalSettings,
    optimal_frame, optimal_frame_from_read, optimal_frame_from_reader,
};
pub use reader::{Frames, InputProgress, MVNX_NAMESPACE, Reader, ReaderSettings};
pub use rula_core;
pub use scoring::{BodyPoints, FrameScore, FrameScorer, LegsSource, ScoringSettings, TrunkFlexion};
pub use writer::{Writer, WriterSettings};
