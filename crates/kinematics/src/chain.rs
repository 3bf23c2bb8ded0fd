//! Serial chains loaded from URDF: forward kinematics and the geometric Jacobian.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix6xX, Translation3, Unit, UnitQuaternion, Vector3};

use crate::KinematicsError;

/// What a movable joint does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum JointKind {
    /// Rotation about the axis, within position limits (rad).
    Revolute,
    /// Rotation about the axis without position limits (rad).
    Continuous,
    /// Translation along the axis, within position limits (m).
    Prismatic,
}

/// Limits of one movable joint, in the joint's unit: rad (revolute, continuous) or m (prismatic).
///
/// A missing limit is an infinity: continuous joints have infinite position limits, and URDF
/// files before 1.2 give no acceleration limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position (rad or m).
    pub lower: f64,
    /// Highest position (rad or m).
    pub upper: f64,
    /// Largest speed (rad/s or m/s); 0 when the file gives none.
    pub velocity: f64,
    /// Largest acceleration (rad/s² or m/s²); infinite when the file gives none.
    pub acceleration: f64,
    /// Largest effort (N·m or N); 0 when the file gives none.
    pub effort: f64,
}

/// One movable joint of a chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The URDF joint name.
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// The joint frame at zero position, in the frame of the previous movable joint (after its
    /// motion), or in the base link for the first joint. Fixed joints in between are folded in.
    pub previous_from_joint: Isometry3<f64>,
    /// Position, velocity, acceleration and effort limits.
    pub limits: JointLimits,
}

/// One link of a chain, placed relative to the movable joint that carries it.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// The URDF link name.
    pub name: String,
    /// Index of the movable joint that moves this link (`None`: fixed to the base).
    pub moved_by: Option<usize>,
    /// The link frame in the frame of that joint (after its motion), or in the base link.
    pub joint_from_link: Isometry3<f64>,
}

/// A serial kinematic chain from a base link to a tip link.
///
/// Built from a URDF robot (which may be a tree: only the path from base to tip is kept).
/// Joint positions are in chain order, base to tip, one per movable joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    robot_name: String,
    joints: Vec<Joint>,
    links: Vec<Link>,
    last_from_tip: Isometry3<f64>,
}

/// Converts a URDF origin to an isometry (URDF rpy: fixed-axis roll about x, pitch about y, yaw
/// about z, i.e. `R = Rz(yaw) Ry(pitch) Rx(roll)`).
fn isometry_from_pose(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

impl Chain {
    /// Loads the chain from `base_link` to `tip_link` from a URDF file.
    ///
    /// # Errors
    /// [`KinematicsError::ReadUrdf`] if the file cannot be read, and every error of
    /// [`Chain::from_urdf_str`].
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, KinematicsError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| KinematicsError::ReadUrdf {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        Self::from_urdf_str(&text, base_link, tip_link)
    }

    /// Loads the chain from `base_link` to `tip_link` from URDF text.
    ///
    /// # Errors
    /// [`KinematicsError::ParseUrdf`] for invalid XML, and every error of [`Chain::from_urdf`].
    pub fn from_urdf_str(
        urdf: &str,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, KinematicsError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| KinematicsError::ParseUrdf {
            message: e.to_string(),
        })?;
        Self::from_urdf(&robot, base_link, tip_link)
    }

    /// Extracts the chain from `base_link` to `tip_link` of a parsed URDF robot.
    ///
    /// Joints of type revolute, continuous, prismatic and fixed are supported on the chain;
    /// other joints may exist elsewhere in the tree.
    ///
    /// # Errors
    /// - [`KinematicsError::DuplicateLink`], [`KinematicsError::MissingLink`] (a joint names an
    ///   undeclared link), [`KinematicsError::ClosedLoop`] (a link with two parent joints, or a
    ///   cycle) anywhere in the file;
    /// - [`KinematicsError::UnknownLink`] or [`KinematicsError::NoPath`] for the requested links;
    /// - [`KinematicsError::UnsupportedJoint`] (floating, planar, spherical or mimic joints on the
    ///   chain), [`KinematicsError::InvalidAxis`] and [`KinematicsError::InvalidLimit`] for the
    ///   chain's joints.
    pub fn from_urdf(
        robot: &urdf_rs::Robot,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, KinematicsError> {
        let mut declared: HashMap<&str, ()> = HashMap::with_capacity(robot.links.len());
        for link in &robot.links {
            if declared.insert(link.name.as_str(), ()).is_some() {
                return Err(KinematicsError::DuplicateLink {
                    link: link.name.clone(),
                });
            }
        }
        // Child link -> index of the joint that carries it.
        let mut parent_joint: HashMap<&str, usize> = HashMap::with_capacity(robot.joints.len());
        for (index, joint) in robot.joints.iter().enumerate() {
            for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
                if !declared.contains_key(link.as_str()) {
                    return Err(KinematicsError::MissingLink {
                        joint: joint.name.clone(),
                        role,
                        link: link.clone(),
                    });
                }
            }
            if joint.parent.link == joint.child.link {
                return Err(KinematicsError::ClosedLoop {
                    link: joint.child.link.clone(),
                    joints: vec![joint.name.clone()],
                });
            }
            if let Some(&first) = parent_joint.get(joint.child.link.as_str()) {
                return Err(KinematicsError::ClosedLoop {
                    link: joint.child.link.clone(),
                    joints: vec![robot.joints[first].name.clone(), joint.name.clone()],
                });
            }
            parent_joint.insert(joint.child.link.as_str(), index);
        }
        for (role, link) in [("base", base_link), ("tip", tip_link)] {
            if !declared.contains_key(link) {
                return Err(KinematicsError::UnknownLink {
                    role,
                    link: link.to_owned(),
                });
            }
        }
        // Walk up from the tip to the base.
        let mut path = Vec::new();
        let mut link = tip_link;
        while link != base_link {
            let Some(&index) = parent_joint.get(link) else {
                return Err(KinematicsError::NoPath {
                    base: base_link.to_owned(),
                    tip: tip_link.to_owned(),
                });
            };
            if path.contains(&index) {
                return Err(KinematicsError::ClosedLoop {
                    link: link.to_owned(),
                    joints: path.iter().map(|&i| robot.joints[i].name.clone()).collect(),
                });
            }
            path.push(index);
            link = robot.joints[index].parent.link.as_str();
        }
        path.reverse();
        Self::from_path(robot, base_link, &path)
    }

    /// Builds the chain from the joints on the path, base to tip.
    fn from_path(
        robot: &urdf_rs::Robot,
        base_link: &str,
        path: &[usize],
    ) -> Result<Self, KinematicsError> {
        let mut joints = Vec::new();
        let mut links = vec![Link {
            name: base_link.to_owned(),
            moved_by: None,
            joint_from_link: Isometry3::identity(),
        }];
        // Transform from the last movable joint (after its motion) to the current link.
        let mut pending = Isometry3::identity();
        for &index in path {
            let urdf_joint = &robot.joints[index];
            let origin = isometry_from_pose(&urdf_joint.origin);
            let kind = match urdf_joint.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
                urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                urdf_rs::JointType::Floating => {
                    return Err(unsupported(urdf_joint, "type floating"));
                }
                urdf_rs::JointType::Planar => return Err(unsupported(urdf_joint, "type planar")),
                urdf_rs::JointType::Spherical => {
                    return Err(unsupported(urdf_joint, "type spherical"));
                }
            };
            match kind {
                None => pending *= origin,
                Some(kind) => {
                    if let Some(mimic) = &urdf_joint.mimic {
                        return Err(unsupported(
                            urdf_joint,
                            &format!(
                                "mimics joint {} (mimic joints are not supported)",
                                mimic.joint
                            ),
                        ));
                    }
                    joints.push(Joint {
                        name: urdf_joint.name.clone(),
                        kind,
                        axis: axis_of(urdf_joint)?,
                        previous_from_joint: pending * origin,
                        limits: limits_of(urdf_joint, kind)?,
                    });
                    pending = Isometry3::identity();
                }
            }
            links.push(Link {
                name: urdf_joint.child.link.clone(),
                moved_by: joints.len().checked_sub(1),
                joint_from_link: pending,
            });
        }
        Ok(Self {
            robot_name: robot.name.clone(),
            joints,
            links,
            last_from_tip: pending,
        })
    }

    /// The URDF robot's name.
    #[must_use]
    pub fn robot_name(&self) -> &str {
        &self.robot_name
    }

    /// Number of movable joints (the length of every joint vector).
    #[must_use]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The movable joints, base to tip.
    #[must_use]
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Every link of the chain, base to tip (the base link first, the tip link last).
    #[must_use]
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// The base link's name.
    #[must_use]
    pub fn base_link(&self) -> &str {
        self.links.first().map_or("", |l| l.name.as_str())
    }

    /// The tip link's name.
    #[must_use]
    pub fn tip_link(&self) -> &str {
        self.links.last().map_or("", |l| l.name.as_str())
    }

    /// Index of the movable joint called `name`.
    #[must_use]
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Sets every joint's acceleration limit (rad/s² or m/s²), e.g. for a robot whose URDF gives
    /// none.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] for a wrong length, and
    /// [`KinematicsError::InvalidLimit`] for a value that is not positive (infinity means none).
    pub fn set_acceleration_limits(&mut self, limits: &[f64]) -> Result<(), KinematicsError> {
        self.check_len("acceleration limits", limits.len())?;
        for (joint, &value) in self.joints.iter().zip(limits) {
            if value.is_nan() || value <= 0.0 {
                return Err(KinematicsError::InvalidLimit {
                    joint: joint.name.clone(),
                    field: "acceleration",
                    value,
                    allowed: "> 0 (infinity: none)".to_owned(),
                });
            }
        }
        for (joint, &value) in self.joints.iter_mut().zip(limits) {
            joint.limits.acceleration = value;
        }
        Ok(())
    }

    pub(crate) fn check_len(
        &self,
        what: &'static str,
        actual: usize,
    ) -> Result<(), KinematicsError> {
        if actual == self.joints.len() {
            Ok(())
        } else {
            Err(KinematicsError::DimensionMismatch {
                what,
                expected: self.joints.len(),
                actual,
            })
        }
    }

    /// Checks a joint vector's length and that every entry is finite.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] or [`KinematicsError::NonFinite`].
    pub fn check_positions(&self, positions: &[f64]) -> Result<(), KinematicsError> {
        self.check_len("joint positions", positions.len())?;
        check_finite("joint positions", positions)
    }

    /// Checks that every joint position is within its limits (with `tolerance`, in rad or m).
    ///
    /// # Errors
    /// [`KinematicsError::OutsideLimits`] naming the first joint outside, and the errors of
    /// [`Chain::check_positions`].
    pub fn check_within_limits(
        &self,
        positions: &[f64],
        tolerance: f64,
    ) -> Result<(), KinematicsError> {
        self.check_positions(positions)?;
        for (joint, &value) in self.joints.iter().zip(positions) {
            let JointLimits { lower, upper, .. } = joint.limits;
            if value < lower - tolerance || value > upper + tolerance {
                return Err(KinematicsError::OutsideLimits {
                    joint: joint.name.clone(),
                    value,
                    lower,
                    upper,
                });
            }
        }
        Ok(())
    }

    /// The tip link's pose in the base link (`base_from_tip`).
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] or [`KinematicsError::NonFinite`] for bad positions.
    pub fn tip_pose(&self, positions: &[f64]) -> Result<Isometry3<f64>, KinematicsError> {
        self.check_positions(positions)?;
        Ok(self.tip_pose_unchecked(positions))
    }

    /// The pose of every link of [`Chain::links`] in the base link (`base_from_link`), in order.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] or [`KinematicsError::NonFinite`] for bad positions.
    pub fn link_poses(&self, positions: &[f64]) -> Result<Vec<Isometry3<f64>>, KinematicsError> {
        self.check_positions(positions)?;
        let mut after_joint = Vec::with_capacity(self.joints.len());
        let mut frame = Isometry3::identity();
        for (joint, &q) in self.joints.iter().zip(positions) {
            frame = frame * joint.previous_from_joint * joint_motion(joint, q);
            after_joint.push(frame);
        }
        Ok(self
            .links
            .iter()
            .map(|link| match link.moved_by {
                None => link.joint_from_link,
                Some(j) => after_joint[j] * link.joint_from_link,
            })
            .collect())
    }

    /// The geometric Jacobian at the tip link's origin, in the base frame: rows 0–2 map joint
    /// rates to the tip's linear velocity (m/s), rows 3–5 to its angular velocity (rad/s).
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] or [`KinematicsError::NonFinite`] for bad positions.
    pub fn jacobian(&self, positions: &[f64]) -> Result<Matrix6xX<f64>, KinematicsError> {
        let mut jacobian = Matrix6xX::zeros(self.joints.len());
        self.tip_pose_and_jacobian(positions, &mut jacobian)?;
        Ok(jacobian)
    }

    /// The tip pose and the geometric Jacobian (as in [`Chain::jacobian`]) in one pass, writing
    /// into a caller-owned matrix: no allocation.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`] for bad positions or a Jacobian with the wrong
    /// number of columns, [`KinematicsError::NonFinite`] for non-finite positions.
    pub fn tip_pose_and_jacobian(
        &self,
        positions: &[f64],
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<Isometry3<f64>, KinematicsError> {
        self.check_positions(positions)?;
        self.check_len("jacobian columns", jacobian.ncols())?;
        Ok(self.tip_pose_and_jacobian_unchecked(positions, jacobian))
    }

    pub(crate) fn tip_pose_unchecked(&self, positions: &[f64]) -> Isometry3<f64> {
        let mut frame = Isometry3::identity();
        for (joint, &q) in self.joints.iter().zip(positions) {
            frame = frame * joint.previous_from_joint * joint_motion(joint, q);
        }
        frame * self.last_from_tip
    }

    pub(crate) fn tip_pose_and_jacobian_unchecked(
        &self,
        positions: &[f64],
        jacobian: &mut Matrix6xX<f64>,
    ) -> Isometry3<f64> {
        let mut frame = Isometry3::identity();
        // First pass: each joint's world axis into the angular rows and its origin into the
        // linear rows; the second pass turns origins into lever-arm cross products.
        for (i, (joint, &q)) in self.joints.iter().zip(positions).enumerate() {
            frame *= joint.previous_from_joint;
            let axis = frame.rotation * joint.axis.into_inner();
            let origin = frame.translation.vector;
            let mut column = jacobian.column_mut(i);
            column.fixed_rows_mut::<3>(0).copy_from(&origin);
            column.fixed_rows_mut::<3>(3).copy_from(&axis);
            frame *= joint_motion(joint, q);
        }
        let tip = frame * self.last_from_tip;
        let tip_origin = tip.translation.vector;
        for (i, joint) in self.joints.iter().enumerate() {
            let mut column = jacobian.column_mut(i);
            let axis: Vector3<f64> = column.fixed_rows::<3>(3).into_owned();
            match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    let origin: Vector3<f64> = column.fixed_rows::<3>(0).into_owned();
                    column
                        .fixed_rows_mut::<3>(0)
                        .copy_from(&axis.cross(&(tip_origin - origin)));
                }
                JointKind::Prismatic => {
                    column.fixed_rows_mut::<3>(0).copy_from(&axis);
                    column.fixed_rows_mut::<3>(3).fill(0.0);
                }
            }
        }
        tip
    }
}

/// The motion of one joint at position `q` (in the joint frame).
#[inline]
fn joint_motion(joint: &Joint, q: f64) -> Isometry3<f64> {
    match joint.kind {
        JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&joint.axis, q),
        ),
        JointKind::Prismatic => Isometry3::from_parts(
            Translation3::from(joint.axis.into_inner() * q),
            UnitQuaternion::identity(),
        ),
    }
}

fn unsupported(joint: &urdf_rs::Joint, reason: &str) -> KinematicsError {
    KinematicsError::UnsupportedJoint {
        joint: joint.name.clone(),
        reason: reason.to_owned(),
    }
}

fn axis_of(joint: &urdf_rs::Joint) -> Result<Unit<Vector3<f64>>, KinematicsError> {
    let axis = joint.axis.xyz.0;
    let vector = Vector3::from(axis);
    if !vector.iter().all(|v| v.is_finite()) {
        return Err(KinematicsError::InvalidAxis {
            joint: joint.name.clone(),
            axis,
        });
    }
    Unit::try_new(vector, 1e-12).ok_or_else(|| KinematicsError::InvalidAxis {
        joint: joint.name.clone(),
        axis,
    })
}

fn limits_of(joint: &urdf_rs::Joint, kind: JointKind) -> Result<JointLimits, KinematicsError> {
    let limit = &joint.limit;
    let invalid = |field: &'static str, value: f64, allowed: &str| KinematicsError::InvalidLimit {
        joint: joint.name.clone(),
        field,
        value,
        allowed: allowed.to_owned(),
    };
    let (lower, upper) = match kind {
        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        JointKind::Revolute | JointKind::Prismatic => {
            if !limit.lower.is_finite() {
                return Err(invalid("lower", limit.lower, "a finite number"));
            }
            if !limit.upper.is_finite() || limit.upper < limit.lower {
                return Err(invalid(
                    "upper",
                    limit.upper,
                    &format!("a finite number >= lower ({})", limit.lower),
                ));
            }
            (limit.lower, limit.upper)
        }
    };
    // URDF 1.2 writes an omitted velocity or effort as infinity: keep "none" as 0.
    let velocity = if limit.velocity.is_infinite() {
        0.0
    } else {
        limit.velocity
    };
    let effort = if limit.effort.is_infinite() {
        0.0
    } else {
        limit.effort
    };
    if velocity.is_nan() || velocity < 0.0 {
        return Err(invalid("velocity", limit.velocity, ">= 0"));
    }
    if effort.is_nan() || effort < 0.0 {
        return Err(invalid("effort", limit.effort, ">= 0"));
    }
    if limit.acceleration.is_nan() || limit.acceleration <= 0.0 {
        return Err(invalid(
            "acceleration",
            limit.acceleration,
            "> 0 (omit it for none)",
        ));
    }
    Ok(JointLimits {
        lower,
        upper,
        velocity,
        acceleration: limit.acceleration,
        effort,
    })
}

pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), KinematicsError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(KinematicsError::NonFinite {
            what,
            index,
            value: values[index],
        }),
    }
}
