//! A run too long to hold in memory, simulated as a stream.
//!
//! [`Scenario::build`] holds every reception of a run (about 200 bytes each
//! while it merges and corrupts them), which caps it at
//! [`super::scenario::MAX_RECEPTIONS`]. A day of the paper's quartet with
//! every pulse is 1.1e8 receptions. Here each source's receptions are
//! solved on a thread of its own, in blocks sent through a bounded channel;
//! the caller's thread merges them in time order, corrupts them with the
//! same random streams in the same order as [`Scenario::build`], and
//! reorders them by their noisy clock reading through a buffer that spans
//! the largest shift the noise can make. Memory stays a few MB per source
//! whatever the length, and the arrivals are those of [`Scenario::build`]
//! in the order a bag writer sorts them (clock reading, then simulator
//! order): a committed bag written either way is the same file.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};

use super::faults::{Corrupter, FaultKind, Pending};
use super::proper_time::ProperTime;
use super::receptions::{Beam, Reception};
use super::scenario::Scenario;
use super::truth::Truth;
use super::worldline::WorldLine;
use super::SimError;
use crate::arrival::Arrival;
use crate::frame::NullFrame;
use crate::gravity::Propagation;
use crate::time::{ClockDuration, ClockTime};

/// Most receptions a streamed run may have: the bound is now the disk
/// (about 40 bytes of bag per arrival, so 40 GB), not the memory.
pub const MAX_STREAMED_RECEPTIONS: u64 = 1_000_000_000;

/// Receptions per block a source thread sends (64 bytes each: 1 MB).
const BLOCK: usize = 16_384;
/// Blocks a source thread may have in flight before it waits.
const BLOCKS_IN_FLIGHT: usize = 2;

/// A block of one source's receptions, or why the source stopped.
type Block = Result<Vec<Pending>, SimError>;

/// A run being simulated: what the bag needs before the arrivals, then the
/// arrivals in order ([`StreamedRun::next_arrival`]).
pub struct StreamedRun {
    /// The preset name.
    pub name: String,
    /// The null frame of the sources.
    pub frame: NullFrame,
    /// The ground truth (by clock reading; it has no per-arrival times).
    pub truth: Truth,
    /// The gravitational delay the pulses carry.
    pub gravity: Propagation,
    /// Upper estimate of the number of receptions (for progress).
    pub estimated: u64,
    arrivals: ArrivalStream,
}

impl StreamedRun {
    /// The next arrival in (clock reading, simulator order), None at the end.
    pub fn next_arrival(&mut self) -> Option<Result<Arrival, SimError>> {
        self.arrivals.next()
    }

    /// Pulses dropped, outliers and spurious pulses so far.
    pub fn fault_counts(&self) -> (u64, u64, u64) {
        let s = &self.arrivals;
        (s.dropped, s.outliers, s.spurious)
    }
}

impl Scenario {
    /// Simulates the run as a stream and hands it to `consume`, which
    /// reads its arrivals while the sources are still being solved. The
    /// arrivals equal [`Scenario::build`]'s, ordered by clock reading (ties
    /// in simulator order); a source whose receptions would not come in
    /// time order (a clock model running backwards) is an error here.
    pub fn stream_with<R>(
        &self,
        consume: impl FnOnce(&mut StreamedRun) -> R,
    ) -> Result<R, SimError> {
        let (frame, proper) = self.prepare(MAX_STREAMED_RECEPTIONS)?;
        let estimated = self.estimate();
        let wl: &dyn WorldLine = &*self.worldline;
        let corrupter = Corrupter::new(&self.faults, &self.noise());
        // One millisecond beyond the largest shift: a reading can only
        // come out before one already written if its noise exceeded 12σ.
        let horizon = ClockDuration::from_seconds_f64(corrupter.max_shift_s() + 1e-3)?;
        let truth = Truth::new(
            self.worldline.clone(),
            proper.clone(),
            self.clock,
            Vec::new(),
        );
        let proper = &proper;
        Ok(std::thread::scope(|scope| {
            let mut heads = Vec::with_capacity(frame.len() + 1);
            for i in 0..frame.len() {
                let (tx, rx) = sync_channel::<Block>(BLOCKS_IN_FLIGHT);
                scope.spawn(move || self.produce(wl, proper, i, tx));
                heads.push(Head::from_channel(rx));
            }
            let (tx, rx) = sync_channel::<Block>(BLOCKS_IN_FLIGHT);
            scope.spawn(move || self.produce_spurious(proper, tx));
            heads.push(Head::from_channel(rx));
            let mut run = StreamedRun {
                name: self.name.clone(),
                frame,
                truth,
                gravity: self.gravity.clone(),
                estimated,
                arrivals: ArrivalStream::new(heads, corrupter, horizon),
            };
            let out = consume(&mut run);
            // Dropping the receivers stops any source still solving.
            drop(run);
            out
        }))
    }

    /// Solves source `i`'s visible receptions in time order and sends them
    /// in blocks; stops quietly once nobody listens.
    fn produce(&self, wl: &dyn WorldLine, proper: &ProperTime, i: usize, tx: SyncSender<Block>) {
        let beam = Beam::of(&self.sources[i]);
        let mut out = BlockSender::new(tx);
        let mut last: Option<ClockTime> = None;
        let mut sink = |r: Reception| -> Result<(), SimError> {
            let p = Pending {
                true_clock: self.reading(proper, r.t_s)?,
                t_s: r.t_s,
                source: i as u32,
                pulse: Some(r.pulse),
            };
            if !self.is_visible(wl, &p) {
                return Ok(());
            }
            if last.is_some_and(|l| p.true_clock < l) {
                return Err(SimError::NotTimeOrdered {
                    what: self.sources[i].name.clone(),
                });
            }
            last = Some(p.true_clock);
            out.push(p)
        };
        let solved = self.solve_source(wl, &beam, i, &mut sink);
        out.finish(solved);
    }

    /// Draws the spurious pulses in time order and sends them in blocks;
    /// stops quietly once nobody listens.
    fn produce_spurious(&self, proper: &ProperTime, tx: SyncSender<Block>) {
        let mut out = BlockSender::new(tx);
        let drawn = self.spurious(proper).try_for_each(|p| out.push(p?));
        out.finish(drawn);
    }
}

/// A producer's end of its channel: receptions gathered into blocks of
/// [`BLOCK`], each sent when full.
struct BlockSender {
    tx: SyncSender<Block>,
    block: Vec<Pending>,
}

impl BlockSender {
    fn new(tx: SyncSender<Block>) -> BlockSender {
        BlockSender {
            tx,
            block: Vec::with_capacity(BLOCK),
        }
    }

    /// Adds one reception; [`SimError::StreamClosed`] once nobody listens.
    fn push(&mut self, p: Pending) -> Result<(), SimError> {
        self.block.push(p);
        if self.block.len() == BLOCK {
            let full = std::mem::replace(&mut self.block, Vec::with_capacity(BLOCK));
            self.tx.send(Ok(full)).map_err(|_| SimError::StreamClosed)?;
        }
        Ok(())
    }

    /// Sends the last block, or why the producer stopped (nothing when
    /// nobody listens any more).
    fn finish(self, outcome: Result<(), SimError>) {
        let _ = match outcome {
            Ok(()) if self.block.is_empty() => Ok(()),
            Ok(()) => self.tx.send(Ok(self.block)),
            Err(SimError::StreamClosed) => Ok(()),
            Err(e) => self.tx.send(Err(e)),
        };
    }
}

/// One source's receptions as they come: the current block and the
/// channel the next ones come through (none once it has ended).
struct Head {
    block: Vec<Pending>,
    at: usize,
    rx: Option<Receiver<Block>>,
}

impl Head {
    fn from_channel(rx: Receiver<Block>) -> Head {
        Head {
            block: Vec::new(),
            at: 0,
            rx: Some(rx),
        }
    }

    /// The next reception, waiting for its block if needed; None when the
    /// source has no more.
    fn peek(&mut self) -> Result<Option<&Pending>, SimError> {
        while self.at == self.block.len() {
            let Some(rx) = &self.rx else {
                return Ok(None);
            };
            match rx.recv() {
                Ok(block) => {
                    self.block = block?;
                    self.at = 0;
                }
                Err(_) => {
                    self.rx = None;
                    self.block = Vec::new();
                    self.at = 0;
                    return Ok(None);
                }
            }
        }
        Ok(self.block.get(self.at))
    }
}

/// The order of the in-memory merge: noiseless reading, source, pulse.
type MergeKey = (ClockTime, u32, Option<i64>);

/// An arrival waiting in the reorder buffer, ordered by (reading, index).
struct Waiting {
    clock: ClockTime,
    index: u64,
    arrival: Arrival,
}

impl PartialEq for Waiting {
    fn eq(&self, o: &Self) -> bool {
        (self.clock, self.index) == (o.clock, o.index)
    }
}
impl Eq for Waiting {}
impl PartialOrd for Waiting {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Waiting {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (self.clock, self.index).cmp(&(o.clock, o.index))
    }
}

/// Merge, corrupt, reorder.
struct ArrivalStream {
    heads: Vec<Head>,
    corrupter: Corrupter,
    horizon: ClockDuration,
    waiting: BinaryHeap<Reverse<Waiting>>,
    /// The newest noiseless reading merged.
    newest: Option<ClockTime>,
    /// The last reading handed out.
    emitted: Option<ClockTime>,
    next_index: u64,
    merged_all: bool,
    dropped: u64,
    outliers: u64,
    spurious: u64,
}

impl ArrivalStream {
    fn new(heads: Vec<Head>, corrupter: Corrupter, horizon: ClockDuration) -> Self {
        ArrivalStream {
            heads,
            corrupter,
            horizon,
            waiting: BinaryHeap::new(),
            newest: None,
            emitted: None,
            next_index: 0,
            merged_all: false,
            dropped: 0,
            outliers: 0,
            spurious: 0,
        }
    }

    /// The earliest head (ties to the lower head, as the in-memory merge).
    fn merge_next(&mut self) -> Result<Option<Pending>, SimError> {
        let mut best: Option<(usize, MergeKey)> = None;
        for (h, head) in self.heads.iter_mut().enumerate() {
            if let Some(p) = head.peek()? {
                let k = (p.true_clock, p.source, p.pulse);
                if best.is_none_or(|(_, b)| k < b) {
                    best = Some((h, k));
                }
            }
        }
        Ok(best.map(|(h, _)| {
            let head = &mut self.heads[h];
            let p = head.block[head.at];
            head.at += 1;
            p
        }))
    }

    /// Whether the earliest waiting arrival can no longer be overtaken.
    fn front_is_final(&self) -> bool {
        match (self.waiting.peek(), self.newest) {
            (None, _) => false,
            (Some(_), _) if self.merged_all => true,
            (Some(Reverse(w)), Some(newest)) => w.clock + self.horizon < newest,
            (Some(_), None) => false,
        }
    }

    fn take(&mut self, p: Pending) -> Result<(), SimError> {
        self.newest = Some(p.true_clock);
        let (arrival, fault) = self.corrupter.apply(&p, self.next_index as usize);
        match fault.map(|f| f.kind) {
            Some(FaultKind::Dropped) => self.dropped += 1,
            Some(FaultKind::Outlier { .. }) => self.outliers += 1,
            Some(FaultKind::Spurious) => self.spurious += 1,
            None => {}
        }
        let Some(a) = arrival else {
            return Ok(());
        };
        if self.emitted.is_some_and(|e| a.clock < e) {
            return Err(SimError::NotTimeOrdered {
                what: format!(
                    "arrival {} (its noise exceeded the reorder span)",
                    self.next_index
                ),
            });
        }
        self.waiting.push(Reverse(Waiting {
            clock: a.clock,
            index: self.next_index,
            arrival: a,
        }));
        self.next_index += 1;
        Ok(())
    }
}

impl Iterator for ArrivalStream {
    type Item = Result<Arrival, SimError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if self.front_is_final() {
                let Reverse(w) = self.waiting.pop()?;
                self.emitted = Some(w.clock);
                return Some(Ok(w.arrival));
            }
            if self.merged_all {
                return None;
            }
            match self.merge_next() {
                Ok(Some(p)) => {
                    if let Err(e) = self.take(p) {
                        self.merged_all = true;
                        self.waiting.clear();
                        return Some(Err(e));
                    }
                }
                Ok(None) => self.merged_all = true,
                Err(e) => {
                    self.merged_all = true;
                    self.waiting.clear();
                    return Some(Err(e));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::FaultConfig;

    /// The in-memory run's arrivals in the order a bag writer sorts them.
    fn built_in_bag_order(sc: &Scenario) -> Vec<Arrival> {
        let sim = sc.build().unwrap();
        let mut a = sim.arrivals;
        a.sort_by_key(|a| a.clock);
        a
    }

    fn streamed(sc: &Scenario) -> (Vec<Arrival>, (u64, u64, u64)) {
        sc.stream_with(|run| {
            let all: Result<Vec<_>, _> = std::iter::from_fn(|| run.next_arrival()).collect();
            (all.unwrap(), run.fault_counts())
        })
        .unwrap()
    }

    #[test]
    fn a_streamed_run_equals_the_in_memory_run_with_every_fault() {
        // Every pulse for long enough that each source fills several
        // blocks, 1 µs noise (arrivals of different sources reorder),
        // dropouts, outliers of 1 ms and spurious pulses.
        let sc = Scenario::parkes()
            .duration_s(180.0)
            .every_pulse()
            .noise_s(1e-6)
            .faults(FaultConfig {
                dropout_prob: 0.1,
                outlier_prob: 0.01,
                outlier_s: 1e-3,
                spurious_rate_hz: 5.0,
            })
            .seed(7);
        let want = built_in_bag_order(&sc);
        let (got, (dropped, outliers, spurious)) = streamed(&sc);
        // Each of the four sources sends several blocks.
        assert!(want.len() > 4 * 3 * BLOCK, "{} arrivals", want.len());
        assert_eq!(got.len(), want.len());
        assert!(got == want, "the streamed arrivals differ");
        let log = sc.build().unwrap().faults;
        assert_eq!(dropped, log.dropped() as u64);
        assert_eq!(outliers, log.outliers() as u64);
        assert_eq!(spurious, log.spurious() as u64);
        assert!(dropped > 10_000 && outliers > 1000 && spurious > 500);
    }

    #[test]
    fn spurious_pulses_of_several_blocks_stream_the_same() {
        // Mostly spurious pulses: they are drawn on their own thread as
        // they are taken (blocks of BLOCK), not listed up front.
        let sc = Scenario::rest()
            .duration_s(100.0)
            .every_s(1.0)
            .noise_s(1e-6)
            .faults(FaultConfig {
                spurious_rate_hz: 500.0,
                ..FaultConfig::default()
            })
            .seed(5);
        let want = built_in_bag_order(&sc);
        let (got, (_, _, spurious)) = streamed(&sc);
        assert!(spurious > 3 * BLOCK as u64, "{spurious} spurious pulses");
        assert_eq!(spurious, sc.build().unwrap().faults.spurious() as u64);
        assert_eq!(got.len(), want.len());
        assert!(got == want, "the streamed arrivals differ");
    }

    #[test]
    fn a_sampled_noiseless_run_streams_the_same() {
        let sc = Scenario::leo()
            .duration_s(600.0)
            .every_s(1.0)
            .noise_s(0.0)
            .seed(3);
        let want = built_in_bag_order(&sc);
        assert!(want.len() > 3000);
        assert!(streamed(&sc).0 == want);
    }

    #[test]
    fn a_reader_that_stops_early_stops_the_sources() {
        let sc = Scenario::parkes().duration_s(600.0).every_pulse().seed(1);
        let first = sc
            .stream_with(|run| run.next_arrival().map(|a| a.unwrap()))
            .unwrap();
        assert!(first.is_some());
    }

    #[test]
    fn a_streamed_run_beyond_its_limit_is_refused() {
        let sc = Scenario::parkes()
            .duration_s(399.0 * 86_400.0)
            .every_pulse();
        match sc.stream_with(|_| ()) {
            Err(SimError::TooManyReceptions { estimated, limit }) => {
                assert_eq!(limit, MAX_STREAMED_RECEPTIONS);
                assert!(estimated > limit);
            }
            other => panic!("{other:?}"),
        }
    }
}
