//! The parameters files shipped in `config/` hold the defaults: each, read as a node reads
//! `--params-file`, gives the same parameters as no file at all.

use std::path::PathBuf;

use drivers_ros::commander::CommanderParams;
use drivers_ros::follower::FollowerParams;
use drivers_ros::handover_node::HandoverParams;
use drivers_ros::leader_sim::LeaderSimParams;
use drivers_ros::params::ParamValue;
use drivers_ros::rula_depth::DepthRulaParams;
use drivers_ros::rula_node::RulaParams;
use drivers_ros2::args::RosArgs;
use drivers_ros2::config::{CommanderIo, FollowerIo};
use drivers_ros2::handover::HandoverQos;
use drivers_ros2::params::ParamSet;
use drivers_ros2::qos::{Durability, Reliability, TopicQos};
use drivers_ros2::rula::RulaQos;
use drivers_ros2::rula_depth::DepthRulaQos;

fn config(f: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(f)
}

fn load(file: Option<&str>, node: &str) -> ParamSet {
    load_path(file.map(config), node)
}

fn load_path(file: Option<PathBuf>, node: &str) -> ParamSet {
    let mut argv = vec!["--ros-args".to_owned()];
    if let Some(path) = file {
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

#[test]
fn rula_depth_yaml_holds_the_documented_depth_pipeline_parameters() {
    let file = load(Some("rula_depth.yaml"), "rula");
    // 6 parameters and 8 topics' QoS (3 keys each), plus the ew_file every load sets.
    assert_eq!(
        file.names().count(),
        6 + 8 * 3 + 1,
        "{:?}",
        file.names().collect::<Vec<_>>()
    );
    // The node takes the depth pipeline from this file (the default is arm_keypoints).
    assert_eq!(
        drivers_ros::params::choice(&file, "~pipeline", &["arm_keypoints", "depth_pose"]).unwrap(),
        "depth_pose"
    );
    // The values the README documents, written out here, not taken from the code's defaults.
    let p = DepthRulaParams::from_source(&file).unwrap();
    assert_eq!(p.side, depth_pose::Side::Right);
    assert!((p.handle_timeout_s - 0.5).abs() < 1e-12);
    assert!((p.max_skew_s - 0.05).abs() < 1e-12);
    assert_eq!(p.plumb_bob_as, depth_pose::DistortionModel::BrownConrady);
    assert_eq!(p.settings, depth_pose::LiveSettings::default());
    let sensor = TopicQos {
        reliability: Reliability::BestEffort,
        durability: Durability::Volatile,
        depth: 10,
    };
    let reliable = TopicQos {
        reliability: Reliability::Reliable,
        ..sensor
    };
    let q = DepthRulaQos::from_source(&file).unwrap();
    for (name, got, want) in [
        ("camera_info", q.camera_info, sensor),
        ("depth", q.depth, sensor),
        ("keypoints", q.node.keypoints, sensor),
        ("leader", q.node.leader, sensor),
        ("rula", q.node.rula, reliable),
        ("rula_score", q.node.rula_score, reliable),
        ("shoulder_pose", q.shoulder_pose, reliable),
        ("diagnostics", q.node.diagnostics, reliable),
    ] {
        assert_eq!(got, want, "qos.{name}");
    }
    // And they are the node's defaults: the file changes nothing but the pipeline.
    let none = load(None, "rula");
    assert_eq!(p, DepthRulaParams::from_source(&none).unwrap());
    assert_eq!(q, DepthRulaQos::from_source(&none).unwrap());
}

#[test]
fn a_bad_value_in_rula_depth_yaml_is_named() {
    let text = std::fs::read_to_string(config("rula_depth.yaml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for (from, to, named) in [
        (
            "depth_max_skew_s: 0.05",
            "depth_max_skew_s: 5.0",
            "parameter `~depth_max_skew_s` is 5, allowed a finite number in [0.001, 1]",
        ),
        (
            "plumb_bob_as: brown_conrady",
            "plumb_bob_as: kannala_brandt4",
            "parameter `~plumb_bob_as` is \"kannala_brandt4\", allowed one of",
        ),
        (
            "settings_file: \"\"",
            "settings_file: /nonexistent/depth-pose.json",
            "parameter `~settings_file` is /nonexistent/depth-pose.json, allowed a readable file",
        ),
        (
            "depth: {reliability: best_effort",
            "depth: {reliability: sometimes",
            "parameter `qos.depth.reliability` is \"sometimes\", allowed one of",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let path = dir.path().join("rula_depth.yaml");
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let set = load_path(Some(path), "rula");
        let e = DepthRulaParams::from_source(&set)
            .err()
            .map(|e| e.to_string())
            .or_else(|| DepthRulaQos::from_source(&set).err().map(|e| e.to_string()))
            .unwrap_or_else(|| panic!("{to} was accepted"));
        assert!(e.starts_with(named), "{to}: {e}");
    }
}
