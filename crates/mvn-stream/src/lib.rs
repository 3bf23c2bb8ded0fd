#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! Xsens MVN's real-time network stream (UDP datagrams `MXTP##`), read and written, and live
//! REBA over it.
//!
//! The protocol is Xsens's "MVN real-time network streaming protocol specification"
//! (revision N, September 2018); `docs/mvn-stream.md` gives the rules this crate checks.
//!
//! - [`DatagramHeader`] and [`Payload`]: one datagram, parsed with every field checked, and
//!   encoded (pose quaternions 02, joint angles 20, center of mass 24, time code 25, meta data
//!   12, scale information 13).
//! - [`Reassembler`]: datagrams to [`Message`]s, split samples put back together, unknown
//!   types skipped, corrupt and truncated datagrams counted and dropped ([`StreamStats`]).
//! - [`SampleAssembler`]: messages to one [`mvnx::Frame`] per sample and character, in the
//!   layout of [`live_header`], so that the recordings' [`mvnx::FrameScorer`] scores it.
//! - [`LiveReba`]: per-frame REBA, a sliding-window summary and the live optimal frame.
//! - [`Encoder`]: MVNX frames to datagrams (what `mvnx replay` sends).
//!
//! The crate does no I/O: the caller owns the socket and hands each datagram's bytes over.
//!
//! ```
//! use mvn_stream::{Encoder, EncoderSettings, Reassembler, SampleAssembler};
//! use mvnx::synthetic::{self, SyntheticPose};
//!
//! let header = synthetic::header(mvnx::Configuration::FullBody, 60.0, 4);
//! let frame = synthetic::frame(&header, &SyntheticPose::default(), 7, 7000.0 / 60.0);
//! let encoder = Encoder::new(&header, EncoderSettings::default())?;
//! let mut datagrams = Vec::new();
//! encoder.frame_datagrams(&frame, 7, &mut datagrams)?;
//!
//! let (mut reassembler, mut samples) = (Reassembler::new(), SampleAssembler::new());
//! let mut got = None;
//! for d in &datagrams {
//!     if let Some(message) = reassembler.push(d)? {
//!         got = samples.push(&message)?.or(got);
//!     }
//! }
//! let sample = got.expect("pose and joint angles make a sample");
//! assert_eq!(sample.sample_counter, 7);
//! assert_eq!(sample.frame.time_ms, 117.0); // the header's time code: whole milliseconds
//! # Ok::<(), mvn_stream::StreamError>(())
//! ```

pub mod datagram;
mod encode;
mod error;
pub mod live;
mod reassembly;
mod sample;

pub use datagram::{DatagramHeader, Payload};
pub use encode::{
    ETHERNET_DATAGRAM_BYTES, Encoder, EncoderSettings, MAX_DATAGRAMS_PER_SAMPLE,
    MIN_DATAGRAM_BYTES, datagram, segment_id,
};
pub use error::StreamError;
pub use live::{LiveReba, LiveSettings, WindowSummary};
pub use reassembly::{MAX_MESSAGE_BYTES, MAX_PARTIALS, Message, Reassembler, StreamStats, newer};
pub use sample::{LiveSample, MAX_SCALE_POINTS, SampleAssembler, SampleStats, live_header};
