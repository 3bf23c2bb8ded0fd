//! The ergonomics-based multimodal (pose/velocity) teleoperation controller and its baselines.
