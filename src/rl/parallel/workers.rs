//! Persistent threads for rounds that follow each other closely: in each
//! round, the caller and the threads run a job on every item (e.g. the
//! sub-environments of `mgail.make_vec`), each taking the next item not yet
//! taken, so that a thread whose items were quick takes more of them (a
//! Hopper step costs twice as much when the hopper lies on the ground).
//! Which thread ran an item changes no result: the job sees the item and
//! its index only, and the results come back in item order. Work is
//! handed over by an atomic round counter that the idle threads watch,
//! spinning for a short while before they sleep.
//!
//! Why not rayon, as [`super::par_map`]: a vector env is driven
//! from Python round after round, with some tens of µs of Python between
//! rounds. Rayon's idle workers fall asleep within a few µs, and a caller
//! outside the pool blocks on a latch, so each round pays for waking a
//! sleeping thread, and on the 2-core VM this project runs on that costs
//! about 45 µs, more than a HalfCheetah step (40 µs). Spinning for up to
//! [`SPIN`] before sleeping brings it to about 3 µs (both measured with a
//! 20 µs gap between rounds; docs/performance.md). Rayon has no setting
//! for how long its workers spin.

use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long an idle thread (a worker waiting for a round, or the caller
/// waiting for the workers) spins before it sleeps. A thread that spins
/// in vain costs at most this much CPU per round.
pub const SPIN: Duration = Duration::from_micros(100);

/// The work of one round, called with each item's index and the item.
pub type Job<T, R> = Arc<dyn Fn(usize, &mut T) -> R + Send + Sync>;

type Panic = Box<dyn std::any::Any + Send>;

/// What one thread ran in a round: each item's index and result, or the
/// panic that stopped it.
type Taken<R> = Result<Vec<(usize, R)>, Panic>;

struct Shared<T, R> {
    items: Vec<Mutex<T>>,
    /// The next item to take in the current round.
    next: AtomicUsize,
    /// The round being run, with the thread to wake when a worker is done.
    job: Mutex<Option<(Job<T, R>, Thread)>>,
    /// Each worker's results of the last round, with their items' indices
    /// (index 0, the caller's, unused).
    results: Vec<Mutex<Option<Taken<R>>>>,
    /// Rounds started so far: a worker runs a round when this moves.
    round: AtomicU64,
    /// Workers done with the current round.
    finished: AtomicUsize,
    stop: AtomicBool,
}

/// Items and the threads that run rounds over them; see the module's doc.
pub struct Workers<T: Send + 'static, R: Send + 'static> {
    shared: Arc<Shared<T, R>>,
    threads: Vec<JoinHandle<()>>,
}

fn lock<U>(m: &Mutex<U>) -> MutexGuard<'_, U> {
    // A panic inside a job is caught and re-raised in the caller, so a
    // poisoned lock holds consistent data: the panicking item's state is
    // whatever its step left, as with a panic on a single thread.
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Spins on `ready` for up to [`SPIN`], then sleeps until woken (by
/// [`Thread::unpark`]) and checks again.
fn wait_until<U>(mut ready: impl FnMut() -> Option<U>) -> U {
    let start = Instant::now();
    let mut spins = 0u32;
    loop {
        if let Some(u) = ready() {
            return u;
        }
        spins = spins.wrapping_add(1);
        // Reading the clock costs more than a spin: look at it now and then.
        if spins.is_multiple_of(64) && start.elapsed() >= SPIN {
            thread::park();
        } else {
            std::hint::spin_loop();
        }
    }
}

/// Takes items until none are left and runs `job` on them.
fn take_items<T, R>(shared: &Shared<T, R>, job: &Job<T, R>) -> Vec<(usize, R)> {
    let mut out = Vec::new();
    loop {
        let i = shared.next.fetch_add(1, Ordering::Relaxed);
        let Some(item) = shared.items.get(i) else { return out };
        out.push((i, job(i, &mut lock(item))));
    }
}

impl<T: Send + 'static, R: Send + 'static> Workers<T, R> {
    /// `items` and `threads` threads to run rounds over them (at least 1,
    /// at most one per item): the caller and `threads − 1` workers.
    pub fn new(items: Vec<T>, threads: usize) -> std::io::Result<Self> {
        let threads = threads.clamp(1, items.len().max(1));
        let shared = Arc::new(Shared {
            items: items.into_iter().map(Mutex::new).collect(),
            next: AtomicUsize::new(0),
            job: Mutex::new(None),
            results: (0..threads).map(|_| Mutex::new(None)).collect(),
            round: AtomicU64::new(0),
            finished: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
        });
        let mut workers = Self { shared: shared.clone(), threads: Vec::new() };
        for w in 1..threads {
            let shared = shared.clone();
            // On an error the threads made so far are stopped by Drop.
            workers.threads.push(thread::Builder::new().name(format!("mgail-vec-{w}")).spawn(move || worker(&shared, w))?);
        }
        Ok(workers)
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.shared.items.len()
    }

    /// Whether there are no items.
    pub fn is_empty(&self) -> bool {
        self.shared.items.is_empty()
    }

    /// Threads, the caller's included.
    pub fn threads(&self) -> usize {
        self.shared.results.len()
    }

    /// Runs `job` on every item, on this thread and the workers, and
    /// returns the results in item order. A panic in the job is re-raised here, after
    /// every thread is done with the round.
    pub fn run(&self, job: Job<T, R>) -> Vec<R> {
        let shared = &*self.shared;
        let workers = self.threads.len();
        if workers > 0 {
            // The previous round is over (every call waits for all
            // workers), so no worker reads these while they change.
            shared.finished.store(0, Ordering::Relaxed);
            shared.next.store(0, Ordering::Relaxed);
            *lock(&shared.job) = Some((job.clone(), thread::current()));
            shared.round.fetch_add(1, Ordering::Release);
            for t in &self.threads {
                t.thread().unpark();
            }
        }
        if workers == 0 {
            shared.next.store(0, Ordering::Relaxed);
        }
        let mine = catch_unwind(AssertUnwindSafe(|| take_items(shared, &job)));
        if workers > 0 {
            wait_until(|| (shared.finished.load(Ordering::Acquire) == workers).then_some(()));
        }
        let mut parts = vec![mine];
        for w in 1..=workers {
            parts.push(lock(&shared.results[w]).take().unwrap_or_else(|| unreachable!("worker {w} finished a round without results")));
        }
        let mut out: Vec<Option<R>> = std::iter::repeat_with(|| None).take(self.len()).collect();
        for part in parts {
            match part {
                Ok(part) => part.into_iter().for_each(|(i, r)| out[i] = Some(r)),
                Err(panic) => resume_unwind(panic),
            }
        }
        out.into_iter().map(|r| r.expect("every item ran")).collect()
    }

    /// Runs `f` on every item in order, on the calling thread, between
    /// rounds.
    pub fn for_each(&self, mut f: impl FnMut(usize, &mut T)) {
        for (i, item) in self.shared.items.iter().enumerate() {
            f(i, &mut lock(item));
        }
    }

    /// Runs `f` on item `index`, if there is one.
    pub fn with<U>(&self, index: usize, f: impl FnOnce(&mut T) -> U) -> Option<U> {
        self.shared.items.get(index).map(|item| f(&mut lock(item)))
    }
}

fn worker<T, R>(shared: &Shared<T, R>, w: usize) {
    let mut seen = 0;
    loop {
        seen = wait_until(|| {
            let round = shared.round.load(Ordering::Acquire);
            (round != seen).then_some(round)
        });
        if shared.stop.load(Ordering::Acquire) {
            return;
        }
        let Some((job, caller)) = lock(&shared.job).clone() else { continue };
        let out = catch_unwind(AssertUnwindSafe(|| take_items(shared, &job)));
        *lock(&shared.results[w]) = Some(out);
        drop(job);
        shared.finished.fetch_add(1, Ordering::AcqRel);
        caller.unpark();
    }
}

impl<T: Send + 'static, R: Send + 'static> Drop for Workers<T, R> {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        self.shared.round.fetch_add(1, Ordering::Release);
        for t in self.threads.drain(..) {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_give_every_item_in_order_for_any_thread_count() {
        for threads in 1..=5 {
            let pool = Workers::new((0..7u64).collect(), threads).unwrap();
            assert_eq!(pool.threads(), threads.min(7));
            for round in 0..200u64 {
                let out = pool.run(Arc::new(move |i, x: &mut u64| {
                    *x += 1;
                    (i, *x + round)
                }));
                let want: Vec<(usize, u64)> = (0..7).map(|i| (i, i as u64 + round + 1 + round)).collect();
                assert_eq!(out, want, "threads {threads}, round {round}");
            }
            let mut seen = Vec::new();
            pool.for_each(|i, x| seen.push((i, *x)));
            assert_eq!(seen, (0..7).map(|i| (i as usize, i + 200)).collect::<Vec<_>>());
            assert_eq!(pool.with(6, |x| *x), Some(206));
            assert_eq!(pool.with(7, |x| *x), None);
        }
    }

    #[test]
    fn a_panic_in_a_worker_reaches_the_caller_and_the_pool_goes_on() {
        let pool = Workers::new(vec![0u32; 4], 2).unwrap();
        let hit = catch_unwind(AssertUnwindSafe(|| {
            pool.run(Arc::new(|i, _: &mut u32| {
                assert!(i != 3, "item 3");
                i
            }))
        }));
        assert!(hit.is_err());
        let out = pool.run(Arc::new(|i, x: &mut u32| {
            *x += 1;
            i
        }));
        assert_eq!(out, vec![0, 1, 2, 3]);
    }

    #[test]
    fn rounds_after_a_long_pause_wake_the_sleeping_workers() {
        let pool = Workers::new(vec![0u32; 3], 3).unwrap();
        for _ in 0..3 {
            thread::sleep(SPIN * 20);
            assert_eq!(pool.run(Arc::new(|i, _: &mut u32| i)), vec![0, 1, 2]);
        }
    }
}
