//! Thesis III E, in support of its clock: the evaluator's findings that do not depend on the
//! fusion's state, remembered per hypothesis.
//!
//! Everything III D computes for a hypothesis but its contextual doubt depends on the two
//! networks alone: the same parts give the same local doubt, minimum disparity, neighbour pairs,
//! occlusion excuses and fused points however often they are evaluated. The control structure
//! re-evaluates the same hypotheses over and over as their context changes (on Teddy at block 4,
//! nine evaluations in ten repeat one made before), so the memo keeps the context-free part and
//! only the contextual doubt is recomputed. Answers are exactly those of [`evaluate`]: early
//! termination is replayed from the bound it happened at (see [`Alone`]).
//!
//! A hypothesis is known by its *key*, a 128-bit signature of its parts ([`Memo::key_of`]):
//! the sum of a fixed pseudo-random word per part, so that an expansion's key is its match's
//! plus its region's word, made in constant time however many parts the match has (a key of
//! the parts themselves was hundreds of words at full size, copied, hashed and compared at
//! every lookup and copied again at every learning). Two hypotheses share a key only if the
//! sums of their words agree, which for distinct sets of parts happens with probability 2⁻¹²⁸
//! per pair (their difference holds some word with coefficient ±1): among a full-size
//! fusion's 10⁸ distinct hypotheses (5·10¹⁵ pairs), about 10⁻²³. Then the memo would answer
//! for the wrong hypothesis; the words are fixed, so even that would be deterministic.
//!
//! Memory is bounded, in two generations: when the entries made since the last turn reach half
//! of [`MEMO_BYTES`], the older generation is forgotten and the newer becomes the older (an
//! entry found there is brought back). Forgetting changes the time taken, never the fusion.
//!
//! [`evaluate`]: crate::evaluate::evaluate

use crate::evaluate::Expansion;
use crate::evaluate::{
    evaluate_alone_expanding, Alone, AloneEvaluation, Bounds, Context, Evaluated, EvaluatorParams,
};
use crate::evaluate::{Hypothesis, OcclusionExcuse};
use crate::view::View;
use protocol::Side;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

type Table = HashMap<Key, Alone, BuildHasherDefault<FxHasher>>;

/// A hypothesis's key (see the module's documentation).
pub type Key = u128;

/// The word of region `region` of image `side` in the keys of the hypotheses holding it: two
/// rounds of SplitMix64 (Steele, Lea and Flood 2014) on distinct seeds, so that the words of a
/// pair's regions behave as independent uniform draws.
pub fn part_word(side: Side, region: u32) -> Key {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    let n = 2 * region as u64 + u64::from(side == Side::Right);
    (Key::from(mix(n)) << 64) | Key::from(mix(n ^ 0x5851_f42d_4c95_7f2d))
}

/// The most the memo may hold, in (estimated) bytes of its entries: the process's heap for it is
/// about twice as much (allocator and table overheads).
pub const MEMO_BYTES: usize = 32 << 20;

/// Remembered evaluations, by their hypothesis's key.
pub struct Memo {
    /// The newer generation and the older one.
    entries: Table,
    older: Table,
    /// Estimated bytes of the newer generation.
    bytes: usize,
    budget: usize,
    /// Evaluations answered from memory, and the times a generation was forgotten.
    pub hits: u64,
    pub resets: u64,
    /// The thread freeing the generation forgotten last, if one does ([`Memo::forget`]).
    forgetting: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Memo {
    fn drop(&mut self) {
        if let Some(thread) = self.forgetting.take() {
            // Nothing is lost if it panicked: it only frees.
            let _ = thread.join();
        }
    }
}

impl Default for Memo {
    fn default() -> Self {
        Memo::with_budget(MEMO_BYTES)
    }
}

impl Memo {
    /// A memo whose two generations hold at most about `budget` bytes.
    pub fn with_budget(budget: usize) -> Self {
        Memo {
            entries: HashMap::default(),
            older: HashMap::default(),
            bytes: 0,
            budget,
            hits: 0,
            resets: 0,
            forgetting: None,
        }
    }

    /// Frees a forgotten generation: on a thread of its own when the fusion has threads to
    /// spare, so that the one thread that learns does not wait for tens of thousands of
    /// evaluations to be freed (a twentieth of a full-size fusion's serial work, measured). One
    /// generation at a time: the last must be freed before the next is handed over.
    fn forget(&mut self, generation: Table) {
        if let Some(thread) = self.forgetting.take() {
            let _ = thread.join();
        }
        if crate::pool::threads() < 2 || generation.is_empty() {
            return;
        }
        // A thread that cannot be made drops the generation here, with its closure.
        self.forgetting = std::thread::Builder::new()
            .name("eyes-forget".into())
            .spawn(move || drop(generation))
            .ok();
    }

    /// [`crate::evaluate::evaluate`], answered from memory where the hypothesis was evaluated
    /// before far enough.
    pub fn evaluate(
        &mut self,
        left: &View,
        right: &View,
        hypothesis: Hypothesis,
        params: EvaluatorParams,
        context: &impl Context,
        bounds: Bounds,
    ) -> Option<Evaluated> {
        match self.alone(left, right, hypothesis, params, bounds.local, || None) {
            Alone::Possible(alone) => alone.in_context(context, bounds),
            Alone::Impossible | Alone::Exceeds(_) => None,
        }
    }

    /// [`crate::evaluate::evaluate_alone`] under `local_bound` (from the lines of `expansion`'s
    /// match where given), from memory where possible. A `Possible` answer
    /// may come from an evaluation under a looser bound: its [`AloneEvaluation::in_context`]
    /// applies the bound.
    ///
    /// [`AloneEvaluation::in_context`]: crate::evaluate::AloneEvaluation::in_context
    pub fn alone<'c>(
        &mut self,
        left: &View,
        right: &View,
        hypothesis: Hypothesis,
        params: EvaluatorParams,
        local_bound: f64,
        expansion: impl FnOnce() -> Option<Expansion<'c>>,
    ) -> Alone {
        let key = Memo::key_of(hypothesis);
        let found = self.peek(key, local_bound);
        match found {
            Some((known, older)) => {
                self.hits += 1;
                if older {
                    self.learn(key, known.clone());
                }
                known
            }
            // Asked for only when the hypothesis must be evaluated afresh.
            None => {
                let alone = evaluate_alone_expanding(
                    left,
                    right,
                    hypothesis,
                    params,
                    local_bound,
                    expansion(),
                );
                self.learn(key, alone.clone());
                alone
            }
        }
    }

    /// What [`Memo::alone`] would answer from memory for the hypothesis of `key` (see
    /// [`Memo::key_of`]) under `local_bound`, without changing the memo (so that threads may
    /// ask at once); `None` when it must be evaluated afresh. An answer found in the older
    /// generation comes with `true`: [`Memo::learn`] it again to bring it back, as `alone` does.
    pub fn peek(&self, key: Key, local_bound: f64) -> Option<(Alone, bool)> {
        match self.entries.get(&key) {
            Some(Alone::Exceeds(x)) if local_bound >= *x => return None,
            Some(known) => return Some((known.clone(), false)),
            None => {}
        }
        match self.older.get(&key) {
            Some(Alone::Exceeds(x)) if local_bound >= *x => None,
            Some(known) => Some((known.clone(), true)),
            None => None,
        }
    }

    /// Puts `alone` under `key` in the newer generation (a fresh answer, or one of the older
    /// generation brought back), as `alone` does after a miss.
    ///
    /// A copy left in the older generation is never read (the newer is asked first) and goes
    /// at the next turn, within the bound, so it is not removed: that would be a second lookup
    /// at every learning, on the one thread that learns.
    pub fn learn(&mut self, key: Key, alone: Alone) {
        let size = entry_bytes(&alone);
        if let Some(old) = self.entries.insert(key, alone) {
            self.bytes = self.bytes.saturating_sub(entry_bytes(&old));
        }
        self.bytes += size;
        if self.bytes > self.budget / 2 {
            // The new generation will hold about as many: sized at once, not grown (each
            // growth rehashes the table).
            let capacity = self.entries.len();
            let newer = std::mem::replace(
                &mut self.entries,
                HashMap::with_capacity_and_hasher(capacity, Default::default()),
            );
            let forgotten = std::mem::replace(&mut self.older, newer);
            self.forget(forgotten);
            self.bytes = 0;
            self.resets += 1;
        }
    }

    /// The memo's key of `hypothesis`: the sum of its parts' words ([`part_word`]), in time of
    /// its parts. The key of a match expanded by one region is the match's key plus that
    /// region's word.
    pub fn key_of(hypothesis: Hypothesis) -> Key {
        let sum = |side: Side, parts: &[u32]| {
            parts
                .iter()
                .fold(0, |k: Key, &r| k.wrapping_add(part_word(side, r)))
        };
        sum(Side::Left, hypothesis.left).wrapping_add(sum(Side::Right, hypothesis.right))
    }
}

/// An estimate of the heap an entry holds: the table slot (with its key) and the evaluation's
/// lists.
fn entry_bytes(alone: &Alone) -> usize {
    let fixed = 64;
    match alone {
        Alone::Impossible | Alone::Exceeds(_) => fixed,
        Alone::Possible(a) => fixed + evaluation_bytes(a),
    }
}

/// An estimate of the heap a possible evaluation holds: itself and its lists.
pub(crate) fn evaluation_bytes(a: &AloneEvaluation) -> usize {
    let e = a.evaluation();
    std::mem::size_of_val(a)
        + std::mem::size_of_val(e.points.as_slice())
        + std::mem::size_of_val(e.neighbor_pairs.as_slice())
        + std::mem::size_of_val(e.facings.as_slice())
        + std::mem::size_of_val(e.occlusion_shares.as_slice())
        + a.deferred_bytes()
        + e.occlusion_excuses
            .iter()
            .map(|x: &OcclusionExcuse| {
                std::mem::size_of::<OcclusionExcuse>() + 4 * x.occluders.len()
            })
            .sum::<usize>()
}

/// The multiply-rotate hash of the Rust compiler (FxHash): fast on short integer keys; the
/// memo is only looked up, never iterated, so the hash cannot reach the output.
#[derive(Default)]
pub struct FxHasher(u64);

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        // Whole words straight from the key (a copy of a variable length is a call to memcpy).
        let mut words = bytes.chunks_exact(8);
        for word in &mut words {
            self.write_u64(u64::from_le_bytes(word.try_into().expect("eight bytes")));
        }
        let rest = words.remainder();
        if !rest.is_empty() {
            let mut word = [0u8; 8];
            word[..rest.len()].copy_from_slice(rest);
            self.write_u64(u64::from_le_bytes(word));
        }
    }
    fn write_u32(&mut self, n: u32) {
        self.write_u64(n as u64);
    }
    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0.rotate_left(5) ^ n).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, n: usize) {
        self.write_u64(n as u64);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}
