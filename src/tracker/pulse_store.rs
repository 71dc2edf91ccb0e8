//! A compact, lossless store for a source's pulse history.
//!
//! A [`TrackedPulse`] is 32 bytes (an i128 clock reading in attoseconds, an
//! i64 count, an f64 sigma). The store keeps pulses in blocks of at most
//! [`BLOCK`] pulses; each block has a base clock reading and a base count,
//! and each pulse in it is packed into 16 bytes: its clock as an i64
//! attosecond offset from the base (±9.2 s), its count as an i32 offset, and
//! an index into the block's table of distinct sigmas (bit patterns). A pulse
//! whose offsets do not fit starts a new block, so any pulse is stored
//! exactly, and reads give back bit for bit what was stored.
//!
//! Blocks are taken from the front as the window slides and recycled at the
//! back, so the memory held beyond the pulses themselves is the front
//! block's consumed part and the back block's unfilled part (a block that
//! closes early, such as the single pulse of a sparse source, is shrunk to
//! its length).
//!
//! Reads are by value ([`PulseStore::get`], [`PulseStore::iter`],
//! [`PulseStore::range`]); searches are [`PulseStore::partition_point`]
//! (over blocks, then within one). Every change bumps
//! [`PulseStore::revision`], so a reader can tell that nothing changed.

use std::collections::VecDeque;
use std::fmt;
use std::ops::{Bound, RangeBounds};

use super::TrackedPulse;
use crate::time::ClockTime;

/// Largest number of pulses in one block (8 KiB of packed pulses).
pub const BLOCK: usize = 512;

/// One pulse relative to its block's base.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Packed {
    /// Clock reading less the block's base clock, attoseconds.
    dclock: i64,
    /// Count less the block's base count.
    dcount: i32,
    /// Index into the block's sigma table.
    sigma: u32,
}

/// A run of consecutive pulses with one base.
#[derive(Clone, Debug)]
struct Block {
    base_clock: i128,
    base_count: i64,
    /// `entries[head..]` are the pulses still held (the front ones were
    /// taken).
    head: usize,
    entries: Vec<Packed>,
    /// The distinct sigmas of the block's pulses, as bit patterns.
    sigmas: Vec<u64>,
    /// Virtual index (see [`PulseStore`]) of `entries[head]`.
    vstart: u64,
}

impl Block {
    /// An empty block based at `p`, reusing `buf` when there is one.
    fn based_at(p: &TrackedPulse, vstart: u64, buf: Option<(Vec<Packed>, Vec<u64>)>) -> Block {
        let (mut entries, mut sigmas) =
            buf.unwrap_or_else(|| (Vec::with_capacity(BLOCK), Vec::new()));
        entries.clear();
        sigmas.clear();
        Block {
            base_clock: p.clock.attos(),
            base_count: p.count,
            head: 0,
            entries,
            sigmas,
            vstart,
        }
    }

    fn live(&self) -> usize {
        self.entries.len() - self.head
    }

    #[inline]
    fn decode(&self, e: &Packed) -> TrackedPulse {
        TrackedPulse {
            // Exact: the sum is the reading that was packed.
            clock: ClockTime::from_attos(self.base_clock + i128::from(e.dclock)),
            count: self.base_count.wrapping_add(i64::from(e.dcount)),
            sigma_s: f64::from_bits(self.sigmas[e.sigma as usize]),
        }
    }

    #[inline]
    fn clock_at(&self, j: usize) -> ClockTime {
        ClockTime::from_attos(self.base_clock + i128::from(self.entries[j].dclock))
    }

    #[inline]
    fn at(&self, j: usize) -> TrackedPulse {
        self.decode(&self.entries[j])
    }

    fn first(&self) -> TrackedPulse {
        self.at(self.head)
    }

    fn last(&self) -> TrackedPulse {
        self.at(self.entries.len() - 1)
    }

    /// `p` relative to this block, or `None` when an offset does not fit.
    fn pack(&mut self, p: &TrackedPulse) -> Option<Packed> {
        let dclock = i64::try_from(p.clock.attos().checked_sub(self.base_clock)?).ok()?;
        let dcount = i32::try_from(i128::from(p.count) - i128::from(self.base_count)).ok()?;
        let bits = p.sigma_s.to_bits();
        // Usually the sigma of the previous pulse, or one of a few.
        let recent = self.sigmas.len().saturating_sub(16);
        let sigma = match self.sigmas[recent..].iter().rposition(|&s| s == bits) {
            Some(k) => recent + k,
            None => {
                self.sigmas.push(bits);
                self.sigmas.len() - 1
            }
        };
        Some(Packed {
            dclock,
            dcount,
            sigma: u32::try_from(sigma).ok()?,
        })
    }

    /// Packs `p` at the end if there is room and it fits.
    fn try_push(&mut self, p: &TrackedPulse) -> bool {
        if self.entries.len() >= BLOCK {
            return false;
        }
        let sigmas = self.sigmas.len();
        match self.pack(p) {
            Some(e) => {
                self.entries.push(e);
                true
            }
            None => {
                self.sigmas.truncate(sigmas);
                false
            }
        }
    }

    /// Packs `p` before `entries[j]` if there is room and it fits.
    fn try_insert(&mut self, j: usize, p: &TrackedPulse) -> bool {
        if self.entries.len() >= BLOCK {
            return false;
        }
        let sigmas = self.sigmas.len();
        match self.pack(p) {
            Some(e) => {
                self.entries.insert(j, e);
                true
            }
            None => {
                self.sigmas.truncate(sigmas);
                false
            }
        }
    }
}

/// A source's pulses in order, packed (see the module documentation).
///
/// Indices are positions among the pulses held, 0 the oldest. Internally
/// each block knows the virtual index of its first pulse: positions counted
/// from the first pulse ever pushed since the last [`PulseStore::clear`], so
/// that taking pulses from the front moves no other block's index.
#[derive(Clone, Default)]
pub struct PulseStore {
    blocks: VecDeque<Block>,
    len: usize,
    /// Virtual index of the first pulse held.
    popped: u64,
    /// A block's buffers kept for the next block.
    spare: Option<(Vec<Packed>, Vec<u64>)>,
    revision: u64,
    /// Bumped by every change but an append.
    edits: u64,
}

impl PulseStore {
    /// An empty store.
    pub fn new() -> PulseStore {
        PulseStore::default()
    }

    /// Number of pulses held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no pulse is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// A counter bumped by every change: equal revisions of one store mean
    /// equal contents.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// A counter bumped by every change except [`PulseStore::push_back`]:
    /// while it is unchanged, every pulse seen before is still there, at
    /// the same index.
    pub fn edits(&self) -> u64 {
        self.edits
    }

    /// Number of blocks (for tests and diagnostics).
    pub fn blocks(&self) -> usize {
        self.blocks.len()
    }

    /// Bytes of packed-pulse capacity allocated (for tests and
    /// diagnostics): the blocks' buffers and the spare one.
    pub fn capacity_bytes(&self) -> usize {
        let packed = std::mem::size_of::<Packed>();
        let blocks: usize = self
            .blocks
            .iter()
            .map(|b| b.entries.capacity() * packed + b.sigmas.capacity() * 8)
            .sum();
        let spare = self
            .spare
            .as_ref()
            .map_or(0, |(e, s)| e.capacity() * packed + s.capacity() * 8);
        blocks + spare
    }

    /// The oldest pulse.
    pub fn front(&self) -> Option<TrackedPulse> {
        self.blocks.front().map(Block::first)
    }

    /// The newest pulse.
    pub fn back(&self) -> Option<TrackedPulse> {
        self.blocks.back().map(Block::last)
    }

    /// The pulse at index `i` (0 the oldest).
    pub fn get(&self, i: usize) -> Option<TrackedPulse> {
        let (k, j) = self.locate(i)?;
        Some(self.blocks[k].at(j))
    }

    /// The clock reading of the newest pulse.
    pub fn back_clock(&self) -> Option<ClockTime> {
        self.blocks.back().map(|b| b.clock_at(b.entries.len() - 1))
    }

    /// [`PulseStore::partition_point`] of a predicate of the clock reading
    /// alone (reads nothing else of the pulses it probes).
    pub fn partition_by_clock(&self, mut pred: impl FnMut(ClockTime) -> bool) -> usize {
        let k = self
            .blocks
            .partition_point(|b| pred(b.clock_at(b.entries.len() - 1)));
        let Some(b) = self.blocks.get(k) else {
            return self.len;
        };
        let base = b.base_clock;
        let j = b.entries[b.head..]
            .partition_point(|e| pred(ClockTime::from_attos(base + i128::from(e.dclock))));
        (b.vstart - self.popped) as usize + j
    }

    /// Block and entry of index `i`.
    fn locate(&self, i: usize) -> Option<(usize, usize)> {
        if i >= self.len {
            return None;
        }
        let v = self.popped + i as u64;
        let last = self.blocks.len() - 1;
        let k = if v >= self.blocks[last].vstart {
            last
        } else {
            self.blocks.partition_point(|b| b.vstart <= v) - 1
        };
        let b = &self.blocks[k];
        Some((k, b.head + (v - b.vstart) as usize))
    }

    /// The index of the first pulse for which `pred` is false, `pred` being
    /// true for every pulse before it and false after (as
    /// [`slice::partition_point`]).
    pub fn partition_point(&self, mut pred: impl FnMut(&TrackedPulse) -> bool) -> usize {
        let k = self.blocks.partition_point(|b| pred(&b.last()));
        let Some(b) = self.blocks.get(k) else {
            return self.len;
        };
        let j = b.entries[b.head..].partition_point(|e| pred(&b.decode(e)));
        (b.vstart - self.popped) as usize + j
    }

    /// Every pulse, oldest first.
    pub fn iter(&self) -> Iter<'_> {
        self.range(..)
    }

    /// The pulses of an index range, oldest first (an empty iterator when
    /// the range is empty or reversed; clipped to the pulses held).
    pub fn range(&self, r: impl RangeBounds<usize>) -> Iter<'_> {
        let a = match r.start_bound() {
            Bound::Included(&a) => a,
            Bound::Excluded(&a) => a.saturating_add(1),
            Bound::Unbounded => 0,
        };
        let b = match r.end_bound() {
            Bound::Included(&b) => b.saturating_add(1),
            Bound::Excluded(&b) => b,
            Bound::Unbounded => self.len,
        }
        .min(self.len);
        match self.locate(a).filter(|_| a < b) {
            Some((block, pos)) => Iter {
                store: self,
                block,
                pos,
                left: b - a,
            },
            None => Iter {
                store: self,
                block: 0,
                pos: 0,
                left: 0,
            },
        }
    }

    /// Appends a pulse.
    pub fn push_back(&mut self, p: TrackedPulse) {
        self.revision += 1;
        self.len += 1;
        if let Some(b) = self.blocks.back_mut() {
            if b.try_push(&p) {
                return;
            }
            if b.entries.len() < b.entries.capacity() / 2 {
                // Closed early (an offset did not fit): keep only its pulses.
                b.entries.shrink_to_fit();
                b.sigmas.shrink_to_fit();
            }
        }
        let vstart = self.popped + (self.len - 1) as u64;
        let mut b = Block::based_at(&p, vstart, self.spare.take());
        // The base pulse itself always fits: zero offsets.
        let pushed = b.try_push(&p);
        debug_assert!(pushed);
        self.blocks.push_back(b);
    }

    /// Removes and returns the oldest pulse.
    pub fn pop_front(&mut self) -> Option<TrackedPulse> {
        let p = self.front()?;
        self.truncate_front(1);
        Some(p)
    }

    /// Removes the `n` oldest pulses (all of them if there are fewer).
    pub fn truncate_front(&mut self, n: usize) {
        let mut n = n.min(self.len);
        if n == 0 {
            return;
        }
        self.revision += 1;
        self.edits += 1;
        self.len -= n;
        self.popped += n as u64;
        while n > 0 {
            let Some(b) = self.blocks.front_mut() else {
                break;
            };
            let live = b.live();
            if n < live {
                b.head += n;
                b.vstart += n as u64;
                break;
            }
            n -= live;
            if let Some(b) = self.blocks.pop_front() {
                if b.entries.capacity() == BLOCK {
                    self.spare = Some((b.entries, b.sigmas));
                }
            }
        }
        if self.len == 0 {
            self.blocks.clear();
            self.popped = 0;
        }
    }

    /// Removes every pulse.
    pub fn clear(&mut self) {
        self.revision += 1;
        self.edits += 1;
        if let Some(b) = self.blocks.pop_front() {
            if b.entries.capacity() == BLOCK {
                self.spare = Some((b.entries, b.sigmas));
            }
        }
        self.blocks.clear();
        self.len = 0;
        self.popped = 0;
    }

    /// Inserts `p` before index `i` (at the end when `i` is the length or
    /// more). The caller keeps the order.
    pub fn insert(&mut self, i: usize, p: TrackedPulse) {
        let Some((k, j)) = self.locate(i) else {
            self.push_back(p);
            return;
        };
        self.revision += 1;
        self.edits += 1;
        self.len += 1;
        if !self.blocks[k].try_insert(j, &p) {
            // Full, or `p` does not fit the block's base: re-pack the block
            // with `p` in place (into as many blocks as that takes). A
            // partly filled next block joins the re-pack, so that fill-ins
            // into full blocks coalesce instead of leaving a trail of
            // one-pulse blocks.
            let old = &self.blocks[k];
            let vstart = old.vstart;
            let mut pulses: Vec<TrackedPulse> =
                (old.head..old.entries.len()).map(|e| old.at(e)).collect();
            pulses.insert(j - old.head, p);
            let with_next = self
                .blocks
                .get(k + 1)
                .is_some_and(|b| b.entries.len() - b.head < BLOCK);
            if with_next {
                let next = &self.blocks[k + 1];
                pulses.extend((next.head..next.entries.len()).map(|e| next.at(e)));
            }
            let fresh = pack_blocks(&pulses, vstart);
            let m = fresh.len();
            self.blocks.drain(k..k + 1 + usize::from(with_next));
            for (n, b) in fresh.into_iter().enumerate() {
                self.blocks.insert(k + n, b);
            }
            for b in self.blocks.range_mut(k + m..) {
                b.vstart += 1;
            }
            return;
        }
        for b in self.blocks.range_mut(k + 1..) {
            b.vstart += 1;
        }
    }

    /// Adds `by` to every count, saturating at the ends of i64 as
    /// `i64::saturating_add` does pulse by pulse.
    pub fn add_to_counts(&mut self, by: i64) {
        self.revision += 1;
        self.edits += 1;
        // Every count of a block is within 2^31 of its base: when the
        // shifted base stays 2^31 inside the i64 range, no count saturates
        // and moving the base moves them all.
        const MARGIN: i64 = 1 << 31;
        for b in self.blocks.iter_mut() {
            match b.base_count.checked_add(by) {
                Some(c) if (i64::MIN + MARGIN..=i64::MAX - MARGIN).contains(&c) => {
                    b.base_count = c;
                }
                _ => {
                    // Pulse by pulse. Saturation is monotone and never
                    // widens a difference, so every count stays within an
                    // i32 of the shifted base.
                    let old = b.base_count;
                    let base = old.saturating_add(by);
                    for e in b.entries.iter_mut() {
                        let c = old.wrapping_add(i64::from(e.dcount)).saturating_add(by);
                        e.dcount = (i128::from(c) - i128::from(base)) as i32;
                    }
                    b.base_count = base;
                }
            }
        }
    }
}

/// Packs `pulses` into new blocks, the first at virtual index `vstart`.
fn pack_blocks(pulses: &[TrackedPulse], vstart: u64) -> Vec<Block> {
    let mut out: Vec<Block> = Vec::new();
    for (i, p) in pulses.iter().enumerate() {
        if out.last_mut().is_some_and(|b| b.try_push(p)) {
            continue;
        }
        let mut b = Block::based_at(p, vstart + i as u64, None);
        let pushed = b.try_push(p);
        debug_assert!(pushed);
        out.push(b);
    }
    // Blocks made for a few pulses keep only what they hold.
    for b in out.iter_mut().filter(|b| b.entries.len() < BLOCK / 2) {
        b.entries.shrink_to_fit();
        b.sigmas.shrink_to_fit();
    }
    out
}

impl PartialEq for PulseStore {
    /// The same pulses in the same order (however they are packed).
    fn eq(&self, other: &PulseStore) -> bool {
        self.len == other.len && self.iter().eq(other.iter())
    }
}

impl fmt::Debug for PulseStore {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl FromIterator<TrackedPulse> for PulseStore {
    fn from_iter<I: IntoIterator<Item = TrackedPulse>>(iter: I) -> PulseStore {
        let mut s = PulseStore::new();
        s.extend(iter);
        s
    }
}

impl Extend<TrackedPulse> for PulseStore {
    fn extend<I: IntoIterator<Item = TrackedPulse>>(&mut self, iter: I) {
        for p in iter {
            self.push_back(p);
        }
    }
}

impl<'a> IntoIterator for &'a PulseStore {
    type Item = TrackedPulse;
    type IntoIter = Iter<'a>;
    fn into_iter(self) -> Iter<'a> {
        self.iter()
    }
}

/// Pulses of a [`PulseStore`] by value, oldest first.
#[derive(Clone)]
pub struct Iter<'a> {
    store: &'a PulseStore,
    block: usize,
    pos: usize,
    left: usize,
}

impl fmt::Debug for Iter<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Iter({} pulses left)", self.left)
    }
}

impl Iterator for Iter<'_> {
    type Item = TrackedPulse;

    #[inline]
    fn next(&mut self) -> Option<TrackedPulse> {
        if self.left == 0 {
            return None;
        }
        let mut b = &self.store.blocks[self.block];
        if self.pos == b.entries.len() {
            self.block += 1;
            b = &self.store.blocks[self.block];
            self.pos = b.head;
        }
        let p = b.at(self.pos);
        self.pos += 1;
        self.left -= 1;
        Some(p)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

impl ExactSizeIterator for Iter<'_> {}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pulse as bits (NaN sigmas compare equal to themselves).
    fn bits(p: &TrackedPulse) -> (i128, i64, u64) {
        (p.clock.attos(), p.count, p.sigma_s.to_bits())
    }

    fn same(s: &PulseStore, model: &VecDeque<TrackedPulse>) {
        assert_eq!(s.len(), model.len());
        let got: Vec<_> = s.iter().map(|p| bits(&p)).collect();
        let want: Vec<_> = model.iter().map(bits).collect();
        assert_eq!(got, want);
        assert_eq!(s.front().map(|p| bits(&p)), model.front().map(bits));
        assert_eq!(s.back().map(|p| bits(&p)), model.back().map(bits));
        for i in [
            0,
            1,
            model.len() / 2,
            model.len().saturating_sub(1),
            model.len(),
        ] {
            assert_eq!(
                s.get(i).map(|p| bits(&p)),
                model.get(i).map(bits),
                "index {i}"
            );
        }
    }

    /// Seeded xorshift64*.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }
        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }
    }

    fn pulse(attos: i128, count: i64, sigma_s: f64) -> TrackedPulse {
        TrackedPulse {
            clock: ClockTime::from_attos(attos),
            count,
            sigma_s,
        }
    }

    #[test]
    fn packed_pulses_are_16_bytes() {
        assert_eq!(std::mem::size_of::<Packed>(), 16);
    }

    #[test]
    fn round_trip_at_the_ends_of_i128_clocks_and_i64_counts() {
        let sigmas = [
            1e-9,
            f64::MIN_POSITIVE,
            5e-324,
            -0.0,
            f64::NAN,
            f64::INFINITY,
        ];
        let ends = [
            pulse(i128::MIN, i64::MIN, sigmas[0]),
            pulse(i128::MIN + 1, i64::MIN + 1, sigmas[1]),
            pulse(-1, -1, sigmas[2]),
            pulse(0, 0, sigmas[3]),
            pulse(i128::MAX - 1, i64::MAX - 1, sigmas[4]),
            pulse(i128::MAX, i64::MAX, sigmas[5]),
        ];
        let s: PulseStore = ends.iter().copied().collect();
        same(&s, &ends.iter().copied().collect());
        // Each jump between the pairs is far beyond an i64 of attoseconds
        // and an i32 of counts: a block per pair.
        assert_eq!(s.blocks(), 3);
        // Counts shifted at the ends saturate pulse by pulse, as
        // `i64::saturating_add`.
        for by in [i64::MAX, 1, -1, i64::MIN, 0] {
            let mut t = s.clone();
            t.add_to_counts(by);
            let want: VecDeque<TrackedPulse> = ends
                .iter()
                .map(|p| TrackedPulse {
                    count: p.count.saturating_add(by),
                    ..*p
                })
                .collect();
            same(&t, &want);
        }
    }

    #[test]
    fn many_sigmas_and_gaps_over_nine_seconds() {
        let mut rng = Rng(7);
        let mut model = VecDeque::new();
        let mut s = PulseStore::new();
        let mut t: i128 = 1_000 * 1_000_000_000_000_000_000;
        let mut c: i64 = 1 << 40;
        for k in 0..20_000 {
            // Mostly 1.5 ms apart; every 97th a gap of 9.3 to 20 s; every
            // 89th a count jump past an i32.
            t += if k % 97 == 0 {
                9_300_000_000_000_000_000 + rng.below(1 << 62) as i128
            } else {
                1_557_806_468_511_000 + rng.below(1000) as i128
            };
            c += if k % 89 == 0 { 1 << 33 } else { 1 };
            // 3000 distinct sigmas, in no order.
            let sigma = 1e-7 * (1.0 + rng.below(3000) as f64);
            let p = pulse(t, c, sigma);
            s.push_back(p);
            model.push_back(p);
        }
        same(&s, &model);
        for probe in 0..200 {
            let at = model[(probe * 97) % model.len()].clock;
            let want = model.partition_point(|p| p.clock < at);
            assert_eq!(s.partition_point(|p| p.clock < at), want);
            let want = model.partition_point(|p| p.clock <= at);
            assert_eq!(s.partition_point(|p| p.clock <= at), want);
            assert_eq!(s.partition_by_clock(|c| c <= at), want);
        }
        assert_eq!(s.back_clock(), model.back().map(|p| p.clock));
        let r: Vec<_> = s.range(123..4567).map(|p| bits(&p)).collect();
        let w: Vec<_> = model.range(123..4567).map(bits).collect();
        assert_eq!(r, w);
        let (hi, lo) = (10, 5);
        assert_eq!(s.range(hi..lo).count(), 0, "a reversed range is empty");
        assert_eq!(s.range(19_990..30_000).count(), 10);
    }

    #[test]
    fn random_edits_match_a_deque() {
        let mut rng = Rng(0x5eed);
        let mut model: VecDeque<TrackedPulse> = VecDeque::new();
        let mut s = PulseStore::new();
        let mut t: i128 = 0;
        let mut c: i64 = 0;
        for step in 0..60_000 {
            match rng.below(100) {
                0..=69 => {
                    // Keep a gap behind for later insertions.
                    t += 2_000_000_000_000_000 + rng.below(1 << 20) as i128;
                    if rng.below(500) == 0 {
                        t += 30 * 1_000_000_000_000_000_000;
                    }
                    c += 2;
                    let p = pulse(t, c, [1e-6, 2e-6, 3e-7][rng.below(3) as usize]);
                    s.push_back(p);
                    model.push_back(p);
                }
                70..=84 if !model.is_empty() => {
                    // A late pulse between two held ones.
                    let i = rng.below(model.len() as u64) as usize;
                    let before = model[i];
                    let p = pulse(before.clock.attos() - 1, before.count - 1, 5e-7);
                    if i == 0 || model[i - 1].count < p.count {
                        s.insert(i, p);
                        model.insert(i, p);
                    }
                }
                85..=96 => {
                    let n = rng.below(300) as usize;
                    let edits = s.edits();
                    s.truncate_front(n);
                    assert_eq!(s.edits() == edits, n == 0 || model.is_empty());
                    model.drain(..n.min(model.len()));
                }
                97..=98 => {
                    let by = rng.below(2001) as i64 - 1000;
                    s.add_to_counts(by);
                    for p in model.iter_mut() {
                        p.count = p.count.saturating_add(by);
                    }
                }
                _ => {
                    if rng.below(20) == 0 {
                        s.clear();
                        model.clear();
                    }
                }
            }
            if step % 997 == 0 {
                same(&s, &model);
                if let Some(mid) = model.get(model.len() / 3) {
                    let at = mid.clock;
                    let want = model.partition_point(|p| p.clock <= at);
                    assert_eq!(s.partition_point(|p| p.clock <= at), want);
                    assert_eq!(s.partition_by_clock(|c| c < at), want - 1);
                }
            }
        }
        same(&s, &model);
        assert_eq!(s, model.iter().copied().collect::<PulseStore>());
    }

    #[test]
    fn a_sliding_window_holds_at_most_about_one_spare_block() {
        // 2 ms pulses, a 60 s window slid over 10 minutes.
        let mut s = PulseStore::new();
        let step: i128 = 2_000_000_000_000_000;
        let window = 30_000;
        let mut worst = 0;
        for k in 0..300_000i64 {
            s.push_back(pulse(i128::from(k) * step, k, 1e-6));
            if s.len() > window {
                s.truncate_front(s.len() - window);
            }
            worst = worst.max(s.capacity_bytes());
        }
        let packed = window * 16;
        assert!(
            worst <= packed + 3 * BLOCK * 16 + 4096,
            "{worst} bytes for {packed} of pulses"
        );
        assert!(worst >= packed, "{worst}");
        let revision = s.revision();
        assert_eq!(s.clone().revision(), revision);
        s.truncate_front(0);
        assert_eq!(s.revision(), revision, "nothing removed, nothing changed");
    }

    #[test]
    fn filling_in_between_the_pulses_of_full_blocks_keeps_the_store_compact() {
        // Even counts first (four full blocks), then every odd one in order:
        // each fill-in lands in a full block.
        let step: i128 = 1_000_000_000_000_000;
        let mut s = PulseStore::new();
        let mut model = VecDeque::new();
        for k in (0..4096i64).step_by(2) {
            let p = pulse(i128::from(k) * step, k, 1e-6);
            s.push_back(p);
            model.push_back(p);
        }
        for k in (1..4096i64).step_by(2) {
            let p = pulse(i128::from(k) * step, k, 1e-6);
            let i = model
                .iter()
                .position(|q| q.count > k)
                .unwrap_or(model.len());
            s.insert(i, p);
            model.insert(i, p);
        }
        same(&s, &model);
        let packed = 4096 * 16;
        assert!(s.blocks() <= 2 * 4096 / BLOCK + 2, "{} blocks", s.blocks());
        assert!(
            s.capacity_bytes() <= 3 * packed,
            "{} bytes for {packed} of pulses",
            s.capacity_bytes()
        );
    }

    #[test]
    fn a_sparse_source_does_not_hold_a_block_per_pulse() {
        // One pulse every 100 s: no two fit one base.
        let mut s = PulseStore::new();
        for k in 0..1000i64 {
            s.push_back(pulse(i128::from(k) * 100_000_000_000_000_000_000, k, 1e-6));
        }
        assert_eq!(s.blocks(), 1000);
        assert!(
            s.capacity_bytes() <= 1000 * 64 + BLOCK * 16,
            "{} bytes",
            s.capacity_bytes()
        );
    }
}
