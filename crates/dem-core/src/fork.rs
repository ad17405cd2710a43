//! Threads across `fork`. A child made by `fork` (Python's `multiprocessing` default on
//! Linux) has only the thread that forked: every other thread of the parent — rayon's global
//! pool, the step's teams — is gone, while the structures that wait for them are copied. A
//! child that used them would wait forever. So every thread set of this crate notes the
//! fork generation it was made in ([`generation`], counted by a `pthread_atfork` handler)
//! and one made before a fork is abandoned (never joined: its threads do not exist) and made
//! again; work a caller's own thread would hand to rayon's global pool goes to [`install`]'s
//! pool, which follows the same rule.

use rayon::ThreadPool;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Once};

/// Forks seen by this process (0 in the first process).
static FORKS: AtomicU64 = AtomicU64::new(0);

/// Called in a new child, on its only thread.
extern "C" fn in_child() {
    FORKS.fetch_add(1, Ordering::SeqCst);
    crate::step::after_fork();
}

/// The fork generation of this process: how many forks lie between it and the first
/// process. Registers the handler on first call; thread sets take it when they are made.
pub fn generation() -> u64 {
    static REGISTER: Once = Once::new();
    REGISTER.call_once(|| {
        // SAFETY: `in_child` only does atomic stores, which is allowed between fork and exec.
        let rc = unsafe { libc::pthread_atfork(None, None, Some(in_child)) };
        assert_eq!(rc, 0, "pthread_atfork failed");
    });
    FORKS.load(Ordering::Relaxed)
}

/// A pool of the default size (`RAYON_NUM_THREADS` or the cores), made anew in a forked
/// child.
fn pool() -> Arc<ThreadPool> {
    static POOL: Mutex<Option<(u64, Arc<ThreadPool>)>> = Mutex::new(None);
    let now = generation();
    let mut slot = POOL.lock().unwrap_or_else(|e| e.into_inner());
    match slot.as_ref() {
        Some((g, p)) if *g == now => Arc::clone(p),
        _ => {
            // A pool of the parent: its threads are gone, and dropping it would signal them.
            if let Some(old) = slot.take() {
                std::mem::forget(old);
            }
            let p = Arc::new(rayon::ThreadPoolBuilder::new().build().expect("start the analysis threads"));
            *slot = Some((now, Arc::clone(&p)));
            p
        }
    }
}

/// Runs `op` in a pool that survives forks (for callers outside any pool of their own,
/// such as the Python module's analysis; inside a pool, `op` runs there as it is).
pub fn install<R: Send>(op: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        return op();
    }
    pool().install(op)
}
