// Index loops mirror the tensor notation of the paper (eta_MN, f^N).
#![allow(clippy::needless_range_loop)]
//! pulsar-nav: relativistic positioning from the arrival times of pulses.
//!
//! The pure core (no ROS, no I/O, no clock reads):
//! [`dd`], [`dd_matrix`], [`time`], [`source`], [`frame`],
//! [`tracker`], [`solver`], [`engine`], [`pipeline`], [`sim`], [`crb`],
//! [`evaluate`], [`ephemeris`] (SPK kernels as bytes), [`timescale`],
//! [`gravity`], [`beacon`] (emitters on known world-lines).
//!
//! Thin adapters around it: [`msg`] (ROS 2 wire types, and in
//! [`msg::convert`] the conversions at the border), [`bag`] (rosbag2 MCAP),
//! [`timing`] (tempo2 text), [`params`] (ROS 2 parameter files → one typed
//! configuration), [`offline`] (simulate / solve / import / export / report
//! on bags), [`plot`], and the CLI ([`cli`], `main.rs`).

pub mod arrival;
pub mod bag;
pub mod beacon;
pub mod cli;
pub mod crb;
pub mod dd;
pub mod dd_matrix;
pub mod engine;
pub mod ephemeris;
pub mod evaluate;
pub mod filter;
pub mod frame;
pub mod gravity;
pub mod msg;
pub mod name_key;
pub mod names;
pub mod offline;
pub mod params;
pub mod pipeline;
pub mod plot;
pub mod ros;
pub mod sim;
pub mod solver;
pub mod source;
pub mod time;
pub mod timescale;
pub mod timing;
pub mod tracker;
pub mod visibility;
