//! The core's settings enums as clap values: their names (and only their
//! names) are the accepted flag values, so `--method`, the parameter file
//! and the metadata spell them the same way.

use clap::builder::PossibleValue;
use clap::ValueEnum;

use crate::engine::OriginMode;
use crate::solver::{Alignment, SolverKind};

macro_rules! value_enum {
    ($($t:ty),+) => {$(
        impl ValueEnum for $t {
            fn value_variants<'a>() -> &'a [Self] {
                <$t>::ALL
            }
            fn to_possible_value(&self) -> Option<PossibleValue> {
                Some(PossibleValue::new(self.name()))
            }
        }
    )+};
}

value_enum!(SolverKind, Alignment, OriginMode);
