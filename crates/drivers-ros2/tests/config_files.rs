//! The parameters files shipped in `config/` hold the defaults: each, read as a node reads
//! `--params-file`, gives the same parameters as no file at all.

use std::path::PathBuf;

use drivers_ros::commander::CommanderParams;
use drivers_ros::follower::FollowerParams;
use drivers_ros::handover_node::HandoverParams;
use drivers_ros::leader_sim::LeaderSimParams;
use drivers_ros::params::ParamValue;
use drivers_ros::rula_node::RulaParams;
use drivers_ros2::args::RosArgs;
use drivers_ros2::config::{CommanderIo, FollowerIo};
use drivers_ros2::handover::HandoverQos;
use drivers_ros2::params::ParamSet;
use drivers_ros2::rula::RulaQos;

fn load(file: Option<&str>, node: &str) -> ParamSet {
    let mut argv = vec!["--ros-args".to_owned()];
    if let Some(f) = file {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("config")
            .join(f);
        argv.extend(["--params-file".to_owned(), path.display().to_string()]);
    }
    let args = RosArgs::parse(argv).expect("the arguments parse");
    let mut set = ParamSet::load(&args, "/", node).expect("the file reads");
    set.set("ew_file", ParamValue::String("ew.json".into()));
    set
}

#[test]
fn commander_yaml_holds_the_defaults() {
    let file = load(Some("commander.yaml"), "commander");
    let none = load(None, "commander");
    // Every key of the file is one the commander reads: a default is not a typo.
    assert!(
        file.names().count() > 40,
        "{:?}",
        file.names().collect::<Vec<_>>()
    );
    assert_eq!(
        CommanderParams::from_source(&file).unwrap(),
        CommanderParams::from_source(&none).unwrap()
    );
    assert_eq!(
        CommanderIo::from_source(&file).unwrap(),
        CommanderIo::from_source(&none).unwrap()
    );
}

#[test]
fn follower_yaml_holds_the_defaults() {
    let file = load(Some("follower.yaml"), "follower");
    let none = load(None, "follower");
    assert_eq!(
        FollowerParams::from_source(&file).unwrap(),
        FollowerParams::from_source(&none).unwrap()
    );
    assert_eq!(
        FollowerIo::from_source(&file).unwrap(),
        FollowerIo::from_source(&none).unwrap()
    );
}

#[test]
fn leader_sim_yaml_holds_the_defaults() {
    let file = load(Some("leader_sim.yaml"), "leader_sim");
    let none = load(None, "leader_sim");
    assert_eq!(
        LeaderSimParams::from_source(&file).unwrap(),
        LeaderSimParams::from_source(&none).unwrap()
    );
}

#[test]
fn rula_yaml_holds_the_defaults() {
    let file = load(Some("rula.yaml"), "rula");
    let none = load(None, "rula");
    // 4 parameters and 5 topics' QoS (3 keys each), plus the ew_file every load sets.
    assert_eq!(
        file.names().count(),
        4 + 5 * 3 + 1,
        "{:?}",
        file.names().collect::<Vec<_>>()
    );
    assert_eq!(
        RulaParams::from_source(&file).unwrap(),
        RulaParams::from_source(&none).unwrap()
    );
    assert_eq!(
        RulaQos::from_source(&file).unwrap(),
        RulaQos::from_source(&none).unwrap()
    );
    let mut changed = file;
    changed.set("qos.keypoints.depth", ParamValue::Int(11));
    assert_ne!(
        RulaQos::from_source(&changed).unwrap(),
        RulaQos::from_source(&none).unwrap()
    );
}

#[test]
fn handover_yaml_holds_the_defaults() {
    let with_task = |file| {
        let mut set = load(file, "handover");
        // The one parameter without a default.
        set.set("task", ParamValue::String("task.toml".into()));
        set
    };
    let file = with_task(Some("handover.yaml"));
    let none = with_task(None);
    // 12 parameters and 2 topics' QoS (3 keys each), plus the task and the ew_file set here.
    assert_eq!(
        file.names().count(),
        12 + 2 * 3 + 2,
        "{:?}",
        file.names().collect::<Vec<_>>()
    );
    assert_eq!(
        HandoverParams::from_source(&file).unwrap(),
        HandoverParams::from_source(&none).unwrap()
    );
    assert_eq!(
        HandoverQos::from_source(&file).unwrap(),
        HandoverQos::from_source(&none).unwrap()
    );
    let mut changed = file;
    changed.set("max_speed_m_per_s", ParamValue::Double(0.07));
    assert_ne!(
        HandoverParams::from_source(&changed).unwrap(),
        HandoverParams::from_source(&none).unwrap()
    );
}

#[test]
fn a_changed_default_is_seen() {
    // The comparison above can fail: a file value that differs from the default shows.
    let mut file = load(Some("commander.yaml"), "commander");
    file.set("rate_hz", ParamValue::Double(999.0));
    assert_ne!(
        CommanderParams::from_source(&file).unwrap(),
        CommanderParams::from_source(&load(None, "commander")).unwrap()
    );
}
