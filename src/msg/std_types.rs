//! The standard ROS 2 message types pulsar-nav publishes or records, as serde
//! structs whose field order is the CDR layout. Their `.msg` texts are in
//! `src/msg/std_defs/`.

use serde::{Deserialize, Serialize};

use super::big_array;

macro_rules! ros_type {
    ($t:ident, $name:literal) => {
        impl $crate::msg::RosMessage for $t {
            const TYPE_NAME: &'static str = $name;
        }
    };
    ($t:ident, $name:literal, sample: $sample:expr) => {
        impl $crate::msg::RosMessage for $t {
            const TYPE_NAME: &'static str = $name;
            fn sample() -> Self {
                $sample
            }
        }
    };
}
pub(crate) use ros_type;

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0 ..= 999 999 999.
    pub nanosec: u32,
}
ros_type!(Time, "builtin_interfaces/msg/Time");

impl Time {
    /// From nanoseconds since the epoch (floor split, so `nanosec` is always
    /// in range). Saturates at the i32 seconds limits.
    pub fn from_nanos(ns: i64) -> Time {
        let sec = ns.div_euclid(1_000_000_000);
        Time {
            sec: sec.clamp(i32::MIN as i64, i32::MAX as i64) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time stamp.
    pub stamp: Time,
    /// Frame of reference.
    pub frame_id: String,
}
ros_type!(Header, "std_msgs/msg/Header");

/// `geometry_msgs/msg/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}
ros_type!(Point, "geometry_msgs/msg/Point");

/// `geometry_msgs/msg/Quaternion` (default: identity, as the `.msg` says).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}
ros_type!(Quaternion, "geometry_msgs/msg/Quaternion");

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}
ros_type!(Pose, "geometry_msgs/msg/Pose");

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// Pose.
    pub pose: Pose,
    /// Row-major 6x6 covariance of (x, y, z, rot x, rot y, rot z).
    #[serde(with = "big_array")]
    pub covariance: [f64; 36],
}
ros_type!(PoseWithCovariance, "geometry_msgs/msg/PoseWithCovariance");

impl Default for PoseWithCovariance {
    fn default() -> Self {
        PoseWithCovariance {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `geometry_msgs/msg/PoseWithCovarianceStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovarianceStamped {
    /// Header.
    pub header: Header,
    /// Pose with covariance.
    pub pose: PoseWithCovariance,
}
ros_type!(
    PoseWithCovarianceStamped,
    "geometry_msgs/msg/PoseWithCovarianceStamped"
);

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}
ros_type!(Vector3, "geometry_msgs/msg/Vector3");

/// `geometry_msgs/msg/Twist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity.
    pub linear: Vector3,
    /// Angular velocity.
    pub angular: Vector3,
}
ros_type!(Twist, "geometry_msgs/msg/Twist");

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// Twist.
    pub twist: Twist,
    /// Row-major 6x6 covariance.
    #[serde(with = "big_array")]
    pub covariance: [f64; 36],
}
ros_type!(TwistWithCovariance, "geometry_msgs/msg/TwistWithCovariance");

impl Default for TwistWithCovariance {
    fn default() -> Self {
        TwistWithCovariance {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `nav_msgs/msg/Odometry`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Header (frame of the pose).
    pub header: Header,
    /// Frame of the twist.
    pub child_frame_id: String,
    /// Pose.
    pub pose: PoseWithCovariance,
    /// Twist.
    pub twist: TwistWithCovariance,
}
ros_type!(Odometry, "nav_msgs/msg/Odometry");

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}
ros_type!(KeyValue, "diagnostic_msgs/msg/KeyValue");

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of the `LEVEL_*` constants.
    pub level: u8,
    /// Name of the component.
    pub name: String,
    /// Human-readable status.
    pub message: String,
    /// Hardware id.
    pub hardware_id: String,
    /// Key/value details.
    pub values: Vec<KeyValue>,
}
ros_type!(DiagnosticStatus, "diagnostic_msgs/msg/DiagnosticStatus", sample: DiagnosticStatus {
    values: vec![KeyValue::default()],
    ..Default::default()
});

impl DiagnosticStatus {
    /// `OK`.
    pub const LEVEL_OK: u8 = 0;
    /// `WARN`.
    pub const LEVEL_WARN: u8 = 1;
    /// `ERROR`.
    pub const LEVEL_ERROR: u8 = 2;
    /// `STALE`.
    pub const LEVEL_STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Header.
    pub header: Header,
    /// Statuses.
    pub status: Vec<DiagnosticStatus>,
}
ros_type!(DiagnosticArray, "diagnostic_msgs/msg/DiagnosticArray", sample: DiagnosticArray {
    status: vec![DiagnosticStatus::default()],
    ..Default::default()
});

/// `geometry_msgs/msg/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation of the child frame in the parent frame.
    pub translation: Vector3,
    /// Rotation of the child frame in the parent frame.
    pub rotation: Quaternion,
}
ros_type!(Transform, "geometry_msgs/msg/Transform");

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Header (the parent frame, the time of the transform).
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The transform.
    pub transform: Transform,
}
ros_type!(TransformStamped, "geometry_msgs/msg/TransformStamped");

/// `tf2_msgs/msg/TFMessage` (what `/tf` carries).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
ros_type!(TFMessage, "tf2_msgs/msg/TFMessage", sample: TFMessage {
    transforms: vec![TransformStamped::default()],
});

/// The `lifecycle_msgs` messages of a managed node (in their own module:
/// `State` and `Transition` are names too common to export at the top).
pub mod lifecycle_msgs {
    use serde::{Deserialize, Serialize};

    /// `lifecycle_msgs/msg/State`: a state of the managed-node state machine
    /// (ids are the `PRIMARY_STATE_*` and `TRANSITION_STATE_*` constants).
    #[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct State {
        /// State id.
        pub id: u8,
        /// State label (`unconfigured`, `inactive`, ...).
        pub label: String,
    }
    ros_type!(State, "lifecycle_msgs/msg/State");

    /// `lifecycle_msgs/msg/Transition`: a transition of the managed-node state
    /// machine (ids are the `TRANSITION_*` constants).
    #[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Transition {
        /// Transition id.
        pub id: u8,
        /// Transition label (`configure`, `activate`, ...).
        pub label: String,
    }
    ros_type!(Transition, "lifecycle_msgs/msg/Transition");

    /// `lifecycle_msgs/msg/TransitionDescription`.
    #[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct TransitionDescription {
        /// The transition.
        pub transition: Transition,
        /// Where it starts.
        pub start_state: State,
        /// Where it goes.
        pub goal_state: State,
    }
    ros_type!(
        TransitionDescription,
        "lifecycle_msgs/msg/TransitionDescription"
    );

    /// `lifecycle_msgs/msg/TransitionEvent` (what `~/transition_event` carries).
    #[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct TransitionEvent {
        /// When it happened, ns of the node's clock.
        pub timestamp: u64,
        /// The transition taken.
        pub transition: Transition,
        /// The state it left.
        pub start_state: State,
        /// The state it reached.
        pub goal_state: State,
    }
    ros_type!(TransitionEvent, "lifecycle_msgs/msg/TransitionEvent");
}
