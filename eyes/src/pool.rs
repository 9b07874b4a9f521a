//! Issue 15, item 1 (thesis V: "a stereopsis algorithm with much concurrency is needed"): the
//! threads a fusion hands its batches of independent evaluations to.
//!
//! Why not a general pool: a fusion's batches are small and frequent (on Teddy at block 2,
//! some 65 000 batches of about 60 µs of work each, with a few tens of µs of decisions between
//! them), and a pool whose idle threads sleep (rayon's, measured) pays a wake-up of tens of µs
//! per batch on this machine: the batches then took longer on two threads than on one. These
//! threads spin between batches for a while ([`SPIN`]) before they sleep, and the thread that
//! hands out a batch works on it too. The results come back in the order of the batch's items,
//! whatever thread made each, so nothing downstream can depend on the number of threads.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering::SeqCst};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long an idle thread waits for the next batch, spinning, before it sleeps.
pub const SPIN: Duration = Duration::from_micros(200);

/// The number of threads a fusion uses (the caller's and helpers), for the whole process:
/// `set_threads` (the stages' `--threads`), else the machine's cores.
static THREADS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// This thread's own number, within [`with_threads`] (0: none).
    static HERE: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    /// Whether this thread is making an item of a batch: a batch asked for within one is
    /// made on this thread alone (the pool's threads are all taken by the outer batch).
    static IN_BATCH: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Sets the number of threads every later fusion uses (at least 1).
pub fn set_threads(n: usize) {
    THREADS.store(n.max(1), SeqCst);
}

/// Runs `work` with the fusions it makes on this thread using `n` threads (at least 1),
/// whatever [`set_threads`] says.
pub fn with_threads<T>(n: usize, work: impl FnOnce() -> T) -> T {
    let before = HERE.with(|h| h.replace(n.max(1)));
    let out = work();
    HERE.with(|h| h.set(before));
    out
}

/// The number of threads a fusion uses: [`with_threads`]'s, else [`set_threads`]'s, else the
/// machine's cores.
pub fn threads() -> usize {
    match (HERE.with(|h| h.get()), THREADS.load(SeqCst)) {
        (0, 0) => std::thread::available_parallelism().map_or(1, |n| n.get()),
        (0, n) | (n, _) => n,
    }
}

/// One batch: `run(k)` for every `k < n`, claimed one at a time.
struct Job<'f> {
    run: &'f (dyn Fn(usize) + Sync),
    n: usize,
    next: AtomicUsize,
    done: AtomicUsize,
}

impl<'f> Job<'f> {
    fn new(run: &'f (dyn Fn(usize) + Sync), n: usize) -> Self {
        Job {
            run,
            n,
            next: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
        }
    }
}

/// Where a pool's time went, for the share of a fusion's work left serial (issue 15): the
/// batches handed out, the calling thread's time within them (working on items, then waiting
/// for the last ones), and the helpers' time on items. The time outside batches is serial.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Usage {
    pub batches: u64,
    pub items: u64,
    /// The calling thread's time within batches, in seconds.
    pub in_batches: f64,
    /// Of which waiting for items on other threads, in seconds.
    pub waiting: f64,
    /// The helpers' time on items, in seconds, all helpers together.
    pub helping: f64,
}

struct Shared {
    /// The batch being worked on (null: none), a `Job` on the stack of the thread in `map`.
    job: AtomicPtr<Job<'static>>,
    /// Bumped for every batch.
    epoch: AtomicU64,
    /// Helpers that may be using `job`.
    active: AtomicUsize,
    sleeping: AtomicUsize,
    panicked: AtomicBool,
    stop: AtomicBool,
    /// The helpers' time on items, in nanoseconds.
    helping: AtomicU64,
    /// Set while `map_until` waits for items whose results it will drop ([`Pool::cancelled`]).
    cancel: AtomicBool,
}

/// The calling thread and `threads − 1` helpers, for the duration of one fusion.
pub struct Pool {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
    /// The calling thread's [`Usage`] (only it hands out batches).
    usage: std::sync::Mutex<Usage>,
}

impl Pool {
    /// A pool of `threads` threads in all (the caller's among them): no helper for 1.
    pub fn new(threads: usize) -> Pool {
        let shared = Arc::new(Shared {
            job: AtomicPtr::new(std::ptr::null_mut()),
            epoch: AtomicU64::new(0),
            active: AtomicUsize::new(0),
            sleeping: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            helping: AtomicU64::new(0),
            cancel: AtomicBool::new(false),
        });
        let helpers = (1..threads.max(1))
            .filter_map(|k| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("eyes-{k}"))
                    .spawn(move || help(&shared))
                    .ok()
            })
            .collect();
        Pool {
            shared,
            helpers,
            usage: Default::default(),
        }
    }

    /// Whether the item being made belongs to a [`Pool::map_until`] that has stopped: its result
    /// will be dropped unseen, so it may end early with any result.
    pub fn cancelled(&self) -> bool {
        self.shared
            .cancel
            .load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Where the pool's time went so far (none is counted with no helper).
    pub fn usage(&self) -> Usage {
        Usage {
            helping: self.shared.helping.load(SeqCst) as f64 * 1e-9,
            ..*self.usage.lock().unwrap_or_else(|e| e.into_inner())
        }
    }

    /// The threads in all.
    pub fn threads(&self) -> usize {
        self.helpers.len() + 1
    }

    /// The threads a batch asked for here would be made on: all of them, or 1 within a batch.
    pub fn threads_here(&self) -> usize {
        if IN_BATCH.with(|b| b.get()) {
            1
        } else {
            self.threads()
        }
    }

    /// `f(k)` for `k` in `0..n`, in that order, made on every thread of the pool.
    pub fn map<T: Send>(&self, n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
        if self.helpers.is_empty() || n < 2 || IN_BATCH.with(|b| b.get()) {
            return (0..n).map(f).collect();
        }
        let slots: Vec<Slot<T>> = (0..n).map(|_| Slot(UnsafeCell::new(None))).collect();
        let run = |k: usize| {
            let outer = IN_BATCH.with(|b| b.replace(true));
            let value = f(k);
            IN_BATCH.with(|b| b.set(outer));
            // SAFETY: index k is claimed by exactly one thread (`next` hands each out once),
            // and no one reads the slots until every item is done.
            unsafe { *slots[k].0.get() = Some(value) };
        };
        let job = Job::new(&run, n);
        let shared = &*self.shared;
        let start = Instant::now();
        self.hand_out(&job);
        work(&job, shared);
        let waited = self.withdraw(&job, n);
        self.account(start, n, waited);
        slots
            .into_iter()
            .map(|s| s.0.into_inner().expect("every item was made"))
            .collect()
    }
}

impl Pool {
    /// Hands `job` to the helpers (waking those asleep).
    fn hand_out(&self, job: &Job) {
        let shared = &*self.shared;
        // SAFETY: the lifetime is erased for the helpers' sake only: `job` is withdrawn, and
        // every helper that may have seen it has let go of it (`active` back to 0), before
        // the batch's function returns and `job` and its `run` die (`withdraw`).
        let erased = job as *const Job as *mut Job<'static>;
        shared.job.store(erased, SeqCst);
        shared.epoch.fetch_add(1, SeqCst);
        if shared.sleeping.load(SeqCst) > 0 {
            for helper in &self.helpers {
                helper.thread().unpark();
            }
        }
    }

    /// Waits until the first `claimed` items of `job` are done, then takes it back from the
    /// helpers; the time waited.
    fn withdraw(&self, job: &Job, claimed: usize) -> Duration {
        let shared = &*self.shared;
        let waited = wait_until(|| job.done.load(SeqCst) >= claimed);
        shared.job.store(std::ptr::null_mut(), SeqCst);
        while shared.active.load(SeqCst) > 0 {
            std::hint::spin_loop();
        }
        waited
    }

    /// Counts a batch of `items` begun at `start` that waited `waited` in all; then, if one of
    /// its items panicked, panics.
    fn account(&self, start: Instant, items: usize, waited: Duration) {
        {
            let mut usage = self.usage.lock().unwrap_or_else(|e| e.into_inner());
            usage.batches += 1;
            usage.items += items as u64;
            usage.in_batches += start.elapsed().as_secs_f64();
            usage.waiting += waited.as_secs_f64();
        }
        if self.shared.panicked.swap(false, SeqCst) {
            panic!("an evaluation panicked in a batch of the pool's threads");
        }
    }

    /// `f(k)` for `k` in `0..n`, made on every thread of the pool and looked at in order by
    /// `stop` on this thread as they come: the results up to the first that `stop` is true of
    /// (that one included), or all. Items past it are not started, or made and dropped; which
    /// depends on the threads, the results never do. So a batch can be as long as the work
    /// that may follow, with no wait for items it will not use.
    pub fn map_until<T: Send>(
        &self,
        n: usize,
        f: impl Fn(usize) -> T + Sync,
        mut stop: impl FnMut(&T) -> bool,
    ) -> Vec<T> {
        let mut out = Vec::with_capacity(n);
        if self.helpers.is_empty() || n < 2 || IN_BATCH.with(|b| b.get()) {
            for k in 0..n {
                let value = f(k);
                let done = stop(&value);
                out.push(value);
                if done {
                    break;
                }
            }
            return out;
        }
        let slots: Vec<Slot<T>> = (0..n).map(|_| Slot(UnsafeCell::new(None))).collect();
        let ready: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
        let run = |k: usize| {
            let outer = IN_BATCH.with(|b| b.replace(true));
            let value = f(k);
            IN_BATCH.with(|b| b.set(outer));
            // SAFETY: index k is claimed by exactly one thread, and its slot is read only once
            // `ready[k]` says it is written.
            unsafe { *slots[k].0.get() = Some(value) };
            ready[k].store(true, SeqCst);
        };
        let job = Job::new(&run, n);
        let shared = &*self.shared;
        let start = Instant::now();
        let mut waited = Duration::ZERO;
        self.hand_out(&job);
        let mut seen = 0;
        'looking: loop {
            // The results made so far, in order.
            while seen < n && ready[seen].load(SeqCst) {
                // SAFETY: written, and no thread writes it again.
                let value = unsafe { (*slots[seen].0.get()).take() }.expect("a ready result");
                seen += 1;
                // A panic here must not leave the batch with the helpers: it is raised once
                // they have let go of it (`account`).
                let done = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| stop(&value)))
                    .unwrap_or_else(|_| {
                        shared.panicked.store(true, SeqCst);
                        true
                    });
                out.push(value);
                if done {
                    break 'looking;
                }
            }
            if seen == n || shared.panicked.load(SeqCst) {
                break;
            }
            // Then one more item on this thread, or, with none left, a wait for the next.
            let k = job.next.fetch_add(1, SeqCst);
            if k < n {
                if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(k))).is_err() {
                    shared.panicked.store(true, SeqCst);
                }
                job.done.fetch_add(1, SeqCst);
            } else {
                waited += wait_until(|| ready[seen].load(SeqCst) || shared.panicked.load(SeqCst));
            }
        }
        // No item is handed out from now on; those handed out are waited for, told that their
        // results will be dropped.
        shared.cancel.store(true, SeqCst);
        let claimed = job.next.swap(n, SeqCst).min(n);
        waited += self.withdraw(&job, claimed);
        shared.cancel.store(false, SeqCst);
        self.account(start, claimed, waited);
        out
    }
}

/// Spins until `done`, then, past [`SPIN`], yields this thread's core between looks: the items
/// waited for may be on a helper the system has set aside for another process. The time waited.
fn wait_until(done: impl Fn() -> bool) -> Duration {
    let since = Instant::now();
    while !done() {
        if since.elapsed() < SPIN {
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
    since.elapsed()
}

impl Drop for Pool {
    fn drop(&mut self) {
        self.shared.stop.store(true, SeqCst);
        for helper in self.helpers.drain(..) {
            helper.thread().unpark();
            let _ = helper.join();
        }
    }
}

/// A result's place, written by the one thread that made it.
struct Slot<T>(UnsafeCell<Option<T>>);

// SAFETY: see `Pool::map`: each slot is written by one thread, then read by the owner only
// after all writes are done (`done` is read with SeqCst after every item's increment).
unsafe impl<T: Send> Sync for Slot<T> {}

/// Claims and runs items of `job` until none is left.
fn work(job: &Job, shared: &Shared) {
    loop {
        let k = job.next.fetch_add(1, SeqCst);
        if k >= job.n {
            return;
        }
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (job.run)(k))).is_err() {
            shared.panicked.store(true, SeqCst);
        }
        job.done.fetch_add(1, SeqCst);
    }
}

/// A helper's life: wait for a batch (spinning, then asleep), work on it, again.
fn help(shared: &Shared) {
    let mut seen = 0;
    loop {
        let since = Instant::now();
        let mut spins = 0u32;
        loop {
            if shared.stop.load(SeqCst) {
                return;
            }
            let epoch = shared.epoch.load(SeqCst);
            if epoch != seen {
                seen = epoch;
                break;
            }
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(64) || since.elapsed() < SPIN {
                std::hint::spin_loop();
                continue;
            }
            shared.sleeping.fetch_add(1, SeqCst);
            // Checked again once counted as sleeping: a batch handed out since then unparks.
            if shared.epoch.load(SeqCst) == seen && !shared.stop.load(SeqCst) {
                std::thread::park_timeout(Duration::from_millis(10));
            }
            shared.sleeping.fetch_sub(1, SeqCst);
        }
        shared.active.fetch_add(1, SeqCst);
        let job = shared.job.load(SeqCst);
        if !job.is_null() {
            let start = Instant::now();
            // SAFETY: registered as active before reading the pointer, so the batch outlives
            // this use of it (see `Pool::map`).
            work(unsafe { &*job }, shared);
            let nanos = start.elapsed().as_nanos() as u64;
            shared.helping.fetch_add(nanos, SeqCst);
        }
        shared.active.fetch_sub(1, SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::Pool;

    #[test]
    fn results_come_back_in_order_whatever_the_threads() {
        for threads in 1..=4 {
            let pool = Pool::new(threads);
            for n in [0, 1, 2, 7, 100] {
                let got = pool.map(n, |k| k * k);
                assert_eq!(got, (0..n).map(|k| k * k).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn many_small_batches_borrowing_the_callers_data() {
        let pool = Pool::new(2);
        let data: Vec<u64> = (0..64).collect();
        let mut total = 0;
        for round in 0..2000u64 {
            let sums = pool.map(4, |k| {
                data[k * 16..(k + 1) * 16].iter().sum::<u64>() + round
            });
            total += sums.iter().sum::<u64>();
        }
        assert_eq!(total, 2000 * (63 * 64 / 2) + 4 * (1999 * 2000 / 2));
    }

    #[test]
    fn results_until_the_first_stop_whatever_the_threads() {
        for threads in 1..=3 {
            let pool = Pool::new(threads);
            for round in 0..500usize {
                let n = round % 40;
                let at = (round * 7) % 50;
                let mut looked = Vec::new();
                let got = pool.map_until(
                    n,
                    |k| k * 3,
                    |&v| {
                        looked.push(v);
                        v / 3 == at
                    },
                );
                let expected: Vec<usize> = (0..n.min(at + 1)).map(|k| k * 3).collect();
                assert_eq!(got, expected);
                assert_eq!(looked, expected, "looked at in order, once each");
            }
        }
    }

    #[test]
    fn items_past_the_stop_are_told_they_are_dropped() {
        let pool = Pool::new(2);
        let cut = std::sync::atomic::AtomicUsize::new(0);
        for _ in 0..200 {
            assert!(!pool.cancelled());
            let got = pool.map_until(
                64,
                |k| {
                    let since = std::time::Instant::now();
                    if k == 0 {
                        // Long enough for the helper to take the next item.
                        while since.elapsed().as_micros() < 500 {
                            std::hint::spin_loop();
                        }
                    } else {
                        // Long items, cut short once told.
                        while since.elapsed().as_millis() < 50 {
                            if pool.cancelled() {
                                cut.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                                break;
                            }
                            std::hint::spin_loop();
                        }
                    }
                    k
                },
                |&k| k == 0,
            );
            assert_eq!(got, vec![0]);
        }
        assert!(!pool.cancelled());
        assert!(cut.into_inner() > 0, "an item on the helper was told");
    }

    #[test]
    fn a_panic_in_a_batch_comes_back_to_its_caller_once_the_helpers_let_go() {
        let pool = Pool::new(2);
        for at in [0, 5, 63] {
            let item = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                pool.map_until(64, |k| assert_ne!(k, at, "item"), |_| false)
            }));
            assert!(item.is_err());
            let stop = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                pool.map_until(64, |k| k, |&k| k == at || panic!("stop"))
            }));
            assert!(stop.is_err() || at == 0);
        }
        // The pool is whole afterwards.
        assert_eq!(
            pool.map_until(8, |k| k, |_| false),
            (0..8).collect::<Vec<_>>()
        );
        assert!(!pool.cancelled());
    }

    #[test]
    fn a_batch_within_a_batch_is_made_on_its_thread() {
        // (A growth step's check asked for within the match finder's parallel attempts.)
        for threads in 1..=3 {
            let pool = Pool::new(threads);
            let got = pool.map(6, |k| pool.map(k, |j| j + 1).into_iter().sum::<usize>());
            assert_eq!(got, (0..6).map(|k| k * (k + 1) / 2).collect::<Vec<_>>());
            assert_eq!(pool.threads_here(), threads);
            let within = pool.map(4, |_| pool.threads_here());
            assert_eq!(within, vec![1; 4]);
        }
    }
}
