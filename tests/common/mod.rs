//! Helpers shared by the integration tests (`mod common;`). Not every test
//! uses every helper.
#![allow(dead_code)]

pub mod netns;
pub mod pint;
pub mod sim;
