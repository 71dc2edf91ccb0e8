//! tempo2 text formats: `.par` timing models and FORMAT 1 `.tim` arrival
//! times, turned into the frame's [`Source`](crate::source::Source)s and the
//! engine's [`Arrival`](crate::arrival::Arrival)s.
//!
//! * [`par`]: `.par` text → [`ParFile`] (pure, no I/O);
//! * [`tim`]: `.tim` text → [`TimFile`] with exact clock readings (pure);
//! * [`build`]: (par, tim) pairs → [`TimingSet`] (sources + arrivals);
//! * [`load`]: reading files, `.gz` included.

pub mod build;
pub mod load;
pub mod par;
pub mod scale;
pub mod tim;

pub use build::{arrivals_from_pairs, BuildError, TimingSet};
pub use load::{load_pairs, load_par, load_par_with, load_tim, LoadError};
pub use par::{
    parse_par, parse_par_with, ParError, ParFile, ParLine, ParOptions, Unmodelled, UnmodelledKind,
};
pub use scale::toa_timescale;
pub use tim::{earliest_epoch_mjd, parse_tim, rebase_to_common_epoch, TimError, TimFile, TimToa};
