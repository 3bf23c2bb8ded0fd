//! Per-topic QoS, settable as parameters `qos.<topic key>.reliability` (`best_effort` /
//! `reliable`), `qos.<topic key>.depth` (1 to 10000, keep-last history) and
//! `qos.<topic key>.durability` (`volatile` / `transient_local`).
//!
//! Defaults follow ROS 2 practice: streams of sensor data (the leader's pose, the measured
//! `/joint_states`) best effort, commands and references reliable, states that late joiners
//! need (`~/modes`, the static part of `/tf`) transient local.

use drivers_ros::params::{self, ParamSource};

use crate::Error;

/// Reliability of a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// Samples may be lost; never waits (sensor data).
    BestEffort,
    /// Lost samples are resent (commands).
    Reliable,
}

/// Durability of a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Late joiners get nothing sent before they joined.
    Volatile,
    /// Late joiners get the last `depth` samples.
    TransientLocal,
}

/// One topic's QoS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicQos {
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// Keep-last depth.
    pub depth: usize,
}

impl TopicQos {
    /// Sensor data: best effort, volatile, depth 10 (`rclcpp::SensorDataQoS` uses 5; a
    /// 1 kHz stream read once per period keeps a few more).
    pub const SENSOR: Self = Self {
        reliability: Reliability::BestEffort,
        durability: Durability::Volatile,
        depth: 10,
    };
    /// Commands: reliable, volatile, depth 10 (ROS 2's default profile).
    pub const COMMAND: Self = Self {
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
        depth: 10,
    };
    /// A state for late joiners: reliable, transient local, depth 1.
    pub const LATCHED: Self = Self {
        reliability: Reliability::Reliable,
        durability: Durability::TransientLocal,
        depth: 1,
    };

    /// The QoS of topic `key` (`leader`, `reference`, ...): `default` with the parameters'
    /// overrides.
    ///
    /// # Errors
    ///
    /// [`Error::Core`] naming the parameter and the allowed values.
    pub fn from_params(p: &dyn ParamSource, key: &str, default: Self) -> Result<Self, Error> {
        let name = |field: &str| format!("qos.{key}.{field}");
        let reliability = match p.get(&name("reliability"))? {
            None => default.reliability,
            Some(_) => match params::choice(p, &name("reliability"), &["best_effort", "reliable"])?
            {
                "best_effort" => Reliability::BestEffort,
                _ => Reliability::Reliable,
            },
        };
        let durability = match p.get(&name("durability"))? {
            None => default.durability,
            Some(_) => {
                match params::choice(p, &name("durability"), &["volatile", "transient_local"])? {
                    "transient_local" => Durability::TransientLocal,
                    _ => Durability::Volatile,
                }
            }
        };
        #[allow(clippy::cast_precision_loss, reason = "depth below 10000")]
        let depth = params::f64_in(p, &name("depth"), default.depth as f64, 1.0, 10_000.0)?;
        if depth.fract() != 0.0 {
            return Err(Error::invalid(
                &name("depth"),
                depth,
                "a whole number in [1, 10000]",
            ));
        }
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "in [1, 1e4]"
        )]
        Ok(Self {
            reliability,
            durability,
            depth: depth as usize,
        })
    }
}

#[cfg(test)]
mod tests {
    use drivers_ros::params::{MapParams, ParamValue};

    use super::*;

    #[test]
    fn overrides_apply_per_field_and_bad_values_are_named() {
        let p = MapParams::new()
            .with(
                "qos.leader.reliability",
                ParamValue::String("reliable".into()),
            )
            .with("qos.leader.depth", ParamValue::Int(100));
        let q = TopicQos::from_params(&p, "leader", TopicQos::SENSOR).unwrap();
        assert_eq!(q.reliability, Reliability::Reliable);
        assert_eq!(q.durability, Durability::Volatile);
        assert_eq!(q.depth, 100);
        assert_eq!(
            TopicQos::from_params(&p, "wrench", TopicQos::SENSOR).unwrap(),
            TopicQos::SENSOR
        );
        let bad =
            MapParams::new().with("qos.leader.reliability", ParamValue::String("fast".into()));
        let e = TopicQos::from_params(&bad, "leader", TopicQos::SENSOR).unwrap_err();
        assert!(e.to_string().contains("qos.leader.reliability"), "{e}");
        let bad = MapParams::new().with("qos.leader.depth", ParamValue::Double(2.5));
        let e = TopicQos::from_params(&bad, "leader", TopicQos::SENSOR).unwrap_err();
        assert!(e.to_string().contains("a whole number"), "{e}");
        let bad = MapParams::new().with("qos.leader.depth", ParamValue::Int(0));
        assert!(TopicQos::from_params(&bad, "leader", TopicQos::SENSOR).is_err());
    }
}
