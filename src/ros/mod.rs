//! The ROS 2 adapter (ros2-client 0.12, DDS backend, Kilted): `--ros-args`
//! parsing, the DDS participant, the navigator node with its parameters and
//! diagnostics, and the DDS side of `record` / `replay`.
//!
//! The core never imports this module. Parameters come from the shared
//! [`crate::params`] table, messages from [`crate::msg::convert`] (the same
//! conversions as the offline `solve`).

pub mod args;
pub mod bagio;
pub mod context;
pub mod diagnostics;
pub mod echo;
pub mod node;
pub mod params;
pub mod qos_overrides;
