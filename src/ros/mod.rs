//! The ROS 2 adapter (ros2-client 0.12, DDS backend, Kilted): `--ros-args`
//! parsing, the DDS participant, the navigator node with its parameters and
//! diagnostics, and the DDS side of `record` / `replay`.
//!
//! The core never imports this module; messages become core values at the
//! border ([`convert`], [`crate::msg`]).

pub mod args;
pub mod bagio;
pub mod context;
pub mod convert;
pub mod diagnostics;
pub mod fixture;
pub mod node;
pub mod offline;
pub mod params;
pub mod setup;
pub mod value;
