#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! ROS 2 nodes around the ergonomics-aware teleoperation controller, on teleop-runtime: the
//! commander, the RULA node, the follower node, the handover node and a leader simulator,
//! for a lab whose drivers run ROS 2 (Jazzy or later).
//!
//! Everything that decides something is plain Rust, tested without ROS 2: the command line
//! ([`args`]: `--ros-args -p`, `--params-file`, `-r`, `__ns`), parameters files
//! ([`params`]), topic names and remaps ([`names`]), per-topic QoS ([`qos`]), what each node
//! connects to ([`config`]), the device-to-base alignment ([`frames`]), the standard message
//! types ([`msg`]), what the nodes' message handling shares ([`node`]: the gate's rejection
//! counters, stamps, `/diagnostics`), the commander's core ([`commander`]), the RULA node's messages
//! ([`rula`], and with depth-pose's pipeline [`rula_depth`]) and the handover node's
//! ([`handover`]), over drivers-ros's ROS-free cores. The
//! `ros2` feature adds the ros2-client adapters and the node binaries; the default build needs
//! neither ROS 2 nor ros2-client.
//!
//! # Examples
//!
//! ```
//! use drivers_ros2::{args::RosArgs, names, params::ParamSet};
//! use drivers_ros::params::{ParamSource, ParamValue};
//!
//! let argv = ["--ros-args", "-p", "rate_hz:=500", "-r", "__ns:=/lab",
//!             "-r", "leader/pose:=/sigma7/pose"];
//! let args = RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap();
//! let set = ParamSet::load(&args, args.namespace(), "commander").unwrap();
//! assert_eq!(set.get("~rate_hz").unwrap(), Some(ParamValue::Int(500)));
//! let topic = names::resolve("leader/pose", args.namespace(), "commander", &args.remaps).unwrap();
//! assert_eq!(names::dds_topic(&topic), "rt/sigma7/pose");
//! ```

mod error;

pub mod args;
pub mod commander;
pub mod config;
pub mod frames;
pub mod handover;
pub mod msg;
pub mod names;
pub mod node;
pub mod params;
pub mod qos;
pub mod rula;
pub mod rula_depth;

pub use error::Error;

#[cfg(feature = "ros2")]
pub mod ros2;
