//! A team of threads that stays awake between the passes of a step.
//!
//! A step is three passes over the particles, each split across the threads with fixed
//! ownership (`super::threads`), so each pass hands every thread its run of blocks and waits
//! for all of them. Through `rayon::broadcast` a hand-over cost 3-8 us in a 600 us dense
//! step of 5000 particles on two threads: the pool's idle workers yield to the kernel and
//! are woken by a syscall, and the caller reaches its own share only after waking them. The
//! team's helpers instead spin on a counter for a while after each pass ([`SPIN`]), so the
//! next pass, a few microseconds later, starts on every thread at once; past that they sleep
//! on a condition variable, and a run that ends leaves no thread spinning for long.
//!
//! One team per calling thread (a thread-local), with one helper fewer than the threads of
//! the rayon pool the caller runs in: the caller takes share 0.
//!
//! Spinning pays only while every thread has a core of its own. When the teams in use (run
//! within the last [`IDLE`]) hold more threads than the process has cores (tests side by
//! side, several runs from one Python process), a spinning thread takes the core that the
//! thread it waits for needs: two 300-particle runs side by side, each on two threads, ran
//! 2x slower than one after the other. Then helpers sleep between passes at once and waiting
//! callers yield their core. A team left idle stops counting, so a pool whose job lands on
//! another of its threads (each its own team) does not count as crowded for long.
//!
//! Other processes can take the cores too (two runs side by side, each on two threads, on a
//! 2-core machine): a helper then waits for a time slice of the kernel's, milliseconds,
//! while the caller waits for it; a 3000-particle case ran 48 s on two threads against
//! 3.6 s on one. A caller whose helpers come late again and again runs every share itself
//! for a while ([`LATE_OF`], [`SOLO_JOBS`]): the shares are the same, and so are the bits.
//!
//! A team made before a `fork` is abandoned in the child and made again (`crate::fork`).

use std::cell::{Cell, RefCell, UnsafeCell};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// How long a helper waits for the next pass awake before it sleeps: longer than the gaps
/// between the passes of a step and between steps (a few to tens of microseconds), shorter
/// than what a spinning core costs a machine whose run has ended.
const SPIN: Duration = Duration::from_micros(500);

/// How long the caller spins for the helpers to finish before it yields its core between
/// checks (for machines with fewer free cores than threads).
const CALLER_SPIN: Duration = Duration::from_micros(100);

/// A team not run for this long stops counting among the teams in use (its helpers asleep).
const IDLE: Duration = Duration::from_millis(20);

/// A job is late when the caller, its own share done, waits for the helpers longer than
/// this many times its share plus [`LATE_SLACK`]: the shares are cut to equal work, so a
/// helper that far behind did not have a core (another process took it). The slack is a
/// fraction of the kernel's time slice, which a thread without a core waits for; with 50 us
/// instead, a healthy two-thread run went alone now and then.
const LATE_FACTOR: u32 = 4;
const LATE_SLACK: Duration = Duration::from_micros(500);

/// When [`LATE_OF`] of the last 16 jobs were late, the caller runs every share itself (the
/// helpers asleep) for a period of jobs, then tries the team again: the first period is
/// [`SOLO_JOBS`], each one that follows within [`SETTLED`] team jobs twice the last (up to
/// [`SOLO_MAX`]).
const LATE_OF: u32 = 4;
const SOLO_JOBS: u32 = 4096;
const SOLO_MAX: u32 = 1 << 20;
const SETTLED: u32 = 1024;

/// Threads of the teams in use, their callers included.
static ACTIVE_THREADS: AtomicUsize = AtomicUsize::new(0);

/// In a new child of `fork`, on its only thread: the teams of the parent are gone, and
/// none counts among those in use (an atomic store, as is allowed between fork and exec).
pub(crate) fn after_fork() {
    ACTIVE_THREADS.store(0, Ordering::SeqCst);
}

/// Whether the teams in use hold more threads than the process has cores (see the module
/// documentation).
fn crowded() -> bool {
    static CORES: OnceLock<usize> = OnceLock::new();
    let cores = *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    ACTIVE_THREADS.load(Ordering::Relaxed) > cores
}

/// A share of work: called once per thread with the thread's index (0 = the caller).
type Job<'a> = &'a (dyn Fn(usize) + Sync);

struct Shared {
    /// Bumped once per job; a helper runs the job when it sees a new value.
    generation: AtomicU64,
    /// The current job, written by the caller before it bumps `generation` and cleared
    /// after every helper has finished it (its lifetime is the caller's `run` call).
    job: UnsafeCell<Option<Job<'static>>>,
    /// Helpers that have not finished the current job.
    remaining: AtomicUsize,
    panicked: AtomicBool,
    exit: AtomicBool,
    /// Helpers asleep or about to sleep on `wake` (counted under `lock`).
    sleepers: AtomicUsize,
    /// Whether this team counts in [`ACTIVE_THREADS`], with its `size` threads.
    active: AtomicBool,
    size: usize,
    lock: Mutex<()>,
    wake: Condvar,
}

// SAFETY: `job` is written only by the caller while no helper reads it (before the
// generation is bumped, after `remaining` reached zero), and read by helpers in between.
unsafe impl Sync for Shared {}

impl Shared {
    /// Counts this team among those in use, or stops counting it (once each way).
    fn set_in_use(&self, in_use: bool) {
        if self.active.swap(in_use, Ordering::Relaxed) != in_use {
            if in_use {
                ACTIVE_THREADS.fetch_add(self.size, Ordering::Relaxed);
            } else {
                ACTIVE_THREADS.fetch_sub(self.size, Ordering::Relaxed);
            }
        }
    }
}

/// The helpers of one calling thread.
pub(crate) struct Team {
    shared: Arc<Shared>,
    helpers: Vec<std::thread::JoinHandle<()>>,
    /// Which of the last 32 team jobs were late (bit 0 the last), the team jobs since the
    /// last period alone, the jobs left to run on the caller alone and the next period.
    late: Cell<u32>,
    since_solo: Cell<u32>,
    solo: Cell<u32>,
    next_solo: Cell<u32>,
    /// The fork generation it was made in (`crate::fork`): after a fork its helpers are gone.
    generation: u64,
}

thread_local! {
    static TEAM: RefCell<Option<Team>> = const { RefCell::new(None) };
}

/// Runs `job(k)` for k in `0..threads` at once, k = 0 on the calling thread, the others on
/// its team (made, or remade for another count, on first use). Returns false without
/// running anything if the team is busy (a job that itself asked for the team).
pub(crate) fn run(threads: usize, job: Job<'_>) -> bool {
    TEAM.with(|cell| {
        let Ok(mut slot) = cell.try_borrow_mut() else {
            return false;
        };
        if slot.as_ref().is_some_and(|t| t.generation != crate::fork::generation()) {
            // Made before a fork: its helpers do not exist here, so it is never joined.
            std::mem::forget(slot.take());
        }
        if slot.as_ref().is_none_or(|t| t.helpers.len() + 1 != threads) {
            *slot = None; // the old team's helpers leave first
            *slot = Some(Team::new(threads - 1));
        }
        slot.as_ref().expect("a team").run(job);
        true
    })
}

impl Team {
    fn new(helpers: usize) -> Team {
        let generation = crate::fork::generation();
        let shared = Arc::new(Shared {
            generation: AtomicU64::new(0),
            job: UnsafeCell::new(None),
            remaining: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            exit: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            active: AtomicBool::new(false),
            size: helpers + 1,
            lock: Mutex::new(()),
            wake: Condvar::new(),
        });
        let helpers = (1..=helpers)
            .map(|index| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("dem-team-{index}"))
                    .spawn(move || helper(&shared, index))
                    .expect("spawn a team thread")
            })
            .collect();
        let c = Cell::new;
        Team { shared, helpers, late: c(0), since_solo: c(0), solo: c(0), next_solo: c(SOLO_JOBS), generation }
    }

    fn run(&self, job: Job<'_>) {
        if self.solo.get() > 0 {
            self.solo.set(self.solo.get() - 1);
            for k in 0..=self.helpers.len() {
                job(k);
            }
            return;
        }
        let s = &*self.shared;
        s.set_in_use(true);
        // SAFETY: no helper reads `job` now (all finished the previous one), and this call
        // does not return before every helper has finished this one, so the borrow the
        // 'static reference stands for outlives every use of it.
        unsafe { *s.job.get() = Some(std::mem::transmute::<Job<'_>, Job<'static>>(job)) };
        s.remaining.store(self.helpers.len(), Ordering::Relaxed);
        s.generation.fetch_add(1, Ordering::SeqCst);
        // A helper counts itself a sleeper before it checks the generation a last time, so
        // either it sees the new generation or this sees it counted and wakes it.
        if s.sleepers.load(Ordering::SeqCst) > 0 {
            let _guard = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        let own = Instant::now();
        let mine = catch_unwind(AssertUnwindSafe(|| job(0)));
        let (start, spin) = (Instant::now(), if crowded() { Duration::ZERO } else { CALLER_SPIN });
        let own = start - own;
        while s.remaining.load(Ordering::Acquire) != 0 {
            if start.elapsed() < spin {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        self.note_lateness(start.elapsed() > own * LATE_FACTOR + LATE_SLACK);
        // SAFETY: every helper has finished the job.
        unsafe { *s.job.get() = None };
        if let Err(p) = mine {
            s.panicked.store(false, Ordering::Relaxed);
            resume_unwind(p);
        }
        if s.panicked.swap(false, Ordering::Relaxed) {
            panic!("a thread of the step's team panicked");
        }
    }
}

impl Team {
    /// Counts a team job late or not, and starts a period alone when enough were.
    fn note_lateness(&self, late: bool) {
        let bits = self.late.get() << 1 | late as u32;
        self.late.set(bits);
        self.since_solo.set(self.since_solo.get().saturating_add(1));
        if self.since_solo.get() >= SETTLED {
            self.next_solo.set(SOLO_JOBS);
        }
        if (bits & 0xffff).count_ones() >= LATE_OF {
            self.solo.set(self.next_solo.get());
            self.next_solo.set((2 * self.next_solo.get()).min(SOLO_MAX));
            self.late.set(0);
            self.since_solo.set(0);
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        let s = &*self.shared;
        s.exit.store(true, Ordering::SeqCst);
        {
            let _guard = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
        s.set_in_use(false);
    }
}

/// A helper's life: wait for a new generation (spinning, then asleep), run its share.
fn helper(s: &Shared, index: usize) {
    let mut seen = 0;
    loop {
        let mut since = Instant::now();
        let spin = if crowded() { Duration::ZERO } else { SPIN };
        let mut polls = 0u32;
        loop {
            if s.generation.load(Ordering::Acquire) != seen {
                break;
            }
            if s.exit.load(Ordering::Acquire) {
                return;
            }
            polls = polls.wrapping_add(1);
            if polls.is_multiple_of(256) && since.elapsed() >= spin {
                let guard = s.lock.lock().unwrap_or_else(|e| e.into_inner());
                s.sleepers.fetch_add(1, Ordering::SeqCst);
                let waiting =
                    |s: &Shared| s.generation.load(Ordering::SeqCst) == seen && !s.exit.load(Ordering::SeqCst);
                if waiting(s) {
                    let (guard, slept) = s.wake.wait_timeout(guard, IDLE).unwrap_or_else(|e| e.into_inner());
                    if slept.timed_out() && waiting(s) {
                        // No pass for IDLE: the team stops counting among those in use.
                        s.set_in_use(false);
                        // Still under the lock, so a caller's wake-up cannot slip in between.
                        if waiting(s) {
                            drop(s.wake.wait(guard).unwrap_or_else(|e| e.into_inner()));
                        }
                    }
                }
                s.sleepers.fetch_sub(1, Ordering::SeqCst);
                since = Instant::now();
            }
            std::hint::spin_loop();
        }
        seen = s.generation.load(Ordering::Acquire);
        // SAFETY: the caller wrote the job before bumping the generation and clears it only
        // after this helper has counted itself done below.
        let job = unsafe { (*s.job.get()).expect("a job for the new generation") };
        if catch_unwind(AssertUnwindSafe(|| job(index))).is_err() {
            s.panicked.store(true, Ordering::Relaxed);
        }
        s.remaining.fetch_sub(1, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_share_runs_once_per_job_and_the_team_follows_the_thread_count() {
        for threads in [2, 3, 2] {
            for _ in 0..1000 {
                let hits: Vec<AtomicUsize> = (0..threads).map(|_| AtomicUsize::new(0)).collect();
                assert!(run(threads, &|k| {
                    hits[k].fetch_add(1, Ordering::Relaxed);
                }));
                assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1));
            }
        }
    }

    #[test]
    fn a_helper_that_sleeps_is_woken_and_a_panic_reaches_the_caller() {
        let hits = AtomicUsize::new(0);
        assert!(run(2, &|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        }));
        // The helper sleeps after spinning for SPIN (waited for up to 2 s: on a busy machine
        // it may not get a core at once).
        let asleep = || TEAM.with(|t| t.borrow().as_ref().map(|t| t.shared.sleepers.load(Ordering::SeqCst)));
        let t0 = Instant::now();
        while asleep() != Some(1) && t0.elapsed() < Duration::from_secs(2) {
            std::thread::sleep(SPIN);
        }
        assert_eq!(asleep(), Some(1), "the helper sleeps after spinning for SPIN");
        assert!(run(2, &|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        }));
        assert_eq!(hits.load(Ordering::Relaxed), 4);
        let caught = catch_unwind(AssertUnwindSafe(|| {
            run(2, &|k| assert!(k == 0, "share {k} fails"));
        }));
        assert!(caught.is_err());
        // The team still works after a panic.
        assert!(run(2, &|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        }));
        assert_eq!(hits.load(Ordering::Relaxed), 6);
    }

    #[test]
    fn a_team_with_more_threads_than_cores_sleeps_between_jobs_runs_every_share_and_idle_stops_counting() {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) + 1;
        // On a thread of its own, so its team is dropped (and uncounted) when it ends.
        std::thread::spawn(move || {
            for i in 0..200 {
                let hits: Vec<AtomicUsize> = (0..threads).map(|_| AtomicUsize::new(0)).collect();
                assert!(run(threads, &|k| {
                    hits[k].fetch_add(1, Ordering::Relaxed);
                }));
                assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1));
                // (Its helpers, woken for every job, may come late enough that the caller
                // then runs the shares alone, the team no longer in use.)
                assert!(i > 0 || crowded(), "a team of {threads} threads is more than the cores");
            }
            // Left idle, it stops counting among the teams in use.
            let active = || TEAM.with(|t| t.borrow().as_ref().map(|t| t.shared.active.load(Ordering::Relaxed)));
            let t0 = Instant::now();
            while active() == Some(true) && t0.elapsed() < Duration::from_secs(2) {
                std::thread::sleep(IDLE);
            }
            assert_eq!(active(), Some(false), "an idle team stops counting");
        })
        .join()
        .unwrap();
    }

    /// A team used before a fork works in the child (made again there), and so does the
    /// fork-aware pool; the child reports by its exit status, and is killed if it hangs.
    #[cfg(unix)]
    #[test]
    fn a_child_of_fork_runs_the_team_and_the_pool_its_parent_used() {
        let job = |hits: &[AtomicUsize]| {
            assert!(run(2, &|k| {
                hits[k].fetch_add(1, Ordering::Relaxed);
            }));
        };
        let hits: Vec<AtomicUsize> = (0..2).map(|_| AtomicUsize::new(0)).collect();
        job(&hits);
        let sum = || {
            crate::fork::install(|| {
                rayon::iter::ParallelIterator::sum::<u64>(rayon::prelude::IntoParallelIterator::into_par_iter(
                    0..1000u64,
                ))
            })
        };
        assert_eq!(sum(), 499_500);
        // SAFETY: the child only runs this crate's code and leaves through _exit.
        let pid = unsafe { libc::fork() };
        assert!(pid >= 0, "fork failed");
        if pid == 0 {
            let ok = std::panic::catch_unwind(|| {
                let hits: Vec<AtomicUsize> = (0..2).map(|_| AtomicUsize::new(0)).collect();
                job(&hits);
                hits.iter().all(|h| h.load(Ordering::Relaxed) == 1) && sum() == 499_500
            });
            // SAFETY: ends the child without running the parent's exit handlers.
            unsafe { libc::_exit(if matches!(ok, Ok(true)) { 0 } else { 1 }) };
        }
        let t0 = Instant::now();
        let mut status = 0;
        loop {
            // SAFETY: waits for our own child.
            let done = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
            if done == pid {
                break;
            }
            if t0.elapsed() > Duration::from_secs(30) {
                // SAFETY: our own child.
                unsafe { libc::kill(pid, libc::SIGKILL) };
                panic!("the forked child still waits for its parent's threads after 30 s");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "the child failed: status {status}");
    }

    #[test]
    fn a_caller_whose_helper_comes_late_job_after_job_runs_every_share_itself() {
        // On a thread of its own: a team of its own, dropped at the end.
        std::thread::spawn(|| {
            let caller = std::thread::current().id();
            let on_caller = |k: usize| {
                let ran = std::sync::Mutex::new(None);
                assert!(run(2, &|s| {
                    if s == k {
                        *ran.lock().unwrap() = Some(std::thread::current().id());
                    }
                    // Share 1 takes 2 ms, share 0 nothing: as a helper without a core.
                    if s == 1 {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                }));
                ran.into_inner().unwrap() == Some(caller)
            };
            assert!(!on_caller(1), "share 1 on the helper at first");
            for _ in 0..LATE_OF {
                on_caller(1);
            }
            for _ in 0..10 {
                assert!(on_caller(1), "late job after job, the caller runs share 1 itself");
            }
            // In balance again (once the caller's period alone is over), the helper takes
            // its share.
            TEAM.with(|t| t.borrow().as_ref().unwrap().solo.set(0));
            assert!(run(2, &|_| ()));
            let ran = std::sync::Mutex::new(None);
            assert!(run(2, &|s| {
                if s == 1 {
                    *ran.lock().unwrap() = Some(std::thread::current().id());
                }
            }));
            assert_ne!(ran.into_inner().unwrap(), Some(caller));
        })
        .join()
        .unwrap();
    }

    #[test]
    fn a_job_that_asks_for_the_team_again_is_refused() {
        let inner = AtomicBool::new(true);
        assert!(run(2, &|k| {
            if k == 0 {
                inner.store(run(2, &|_| ()), Ordering::Relaxed);
            }
        }));
        assert!(!inner.load(Ordering::Relaxed));
    }
}
