//! A team of persistent, spinning worker threads for the fine-grained parallel loops of a DEM
//! step (tens of µs of work, many thousands of times a second). Handing work to a sleeping
//! pool costs a futex wake-up per step — measured here as slower than one thread — so the
//! workers spin on an epoch counter while steps keep coming and back off to sleeping only
//! after a millisecond without work.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

type Job = &'static (dyn Fn(usize) + Sync);

struct Shared {
    epoch: AtomicU64,
    remaining: AtomicUsize,
    panicked: AtomicBool,
    stop: AtomicBool,
    job: UnsafeCell<Option<Job>>,
}

// SAFETY: `job` is written only by `SpinTeam::run` while no worker reads it (all workers have
// finished the previous epoch), and read by workers only after the epoch they observe was
// published with Release ordering after the write.
unsafe impl Sync for Shared {}

/// Worker threads that run `f(worker_index)` for index 1..n while the caller runs index 0.
pub struct SpinTeam {
    size: usize,
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
    running: Mutex<()>,
}

impl std::fmt::Debug for SpinTeam {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SpinTeam({})", self.size)
    }
}

impl SpinTeam {
    /// A team of `size` threads in all (the caller counts as one).
    pub fn new(size: usize) -> Self {
        let size = size.max(1);
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            remaining: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            job: UnsafeCell::new(None),
        });
        let handles = (1..size)
            .map(|idx| {
                let sh = Arc::clone(&shared);
                std::thread::spawn(move || worker(&sh, idx))
            })
            .collect();
        SpinTeam {
            size,
            shared,
            handles,
            running: Mutex::new(()),
        }
    }

    /// Threads in the team, the caller included.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Runs `f(i)` for every i in 0..size, i = 0 on the calling thread; returns when all
    /// are done. A panic in a worker is re-raised here.
    pub fn run(&self, f: &(dyn Fn(usize) + Sync)) {
        if self.size == 1 {
            f(0);
            return;
        }
        let _guard = self.running.lock().unwrap_or_else(|e| e.into_inner());
        // SAFETY: the reference is only used by workers until `remaining` reaches 0, which we
        // wait for below before returning, so it never outlives `f`.
        let job: Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f) };
        unsafe { *self.shared.job.get() = Some(job) };
        self.shared
            .remaining
            .store(self.size - 1, Ordering::Release);
        self.shared.epoch.fetch_add(1, Ordering::Release);
        let own = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(0)));
        let mut spins = 0u32;
        while self.shared.remaining.load(Ordering::Acquire) != 0 {
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(256) {
                // Oversubscribed (more runnable threads than cores): let the worker run.
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
        if let Err(p) = own {
            std::panic::resume_unwind(p);
        }
        if self.shared.panicked.swap(false, Ordering::AcqRel) {
            panic!("a worker thread of the DEM team panicked");
        }
    }
}

impl Drop for SpinTeam {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        self.shared.epoch.fetch_add(1, Ordering::Release);
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

fn worker(sh: &Shared, idx: usize) {
    let mut seen = 0u64;
    loop {
        let mut idle_since: Option<Instant> = None;
        let mut spins = 0u32;
        loop {
            let e = sh.epoch.load(Ordering::Acquire);
            if e != seen {
                seen = e;
                break;
            }
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(256) {
                let since = *idle_since.get_or_insert_with(Instant::now);
                if since.elapsed() > Duration::from_millis(1) {
                    std::thread::sleep(Duration::from_micros(50));
                } else {
                    std::thread::yield_now();
                }
            } else {
                std::hint::spin_loop();
            }
        }
        if sh.stop.load(Ordering::Acquire) {
            return;
        }
        // SAFETY: published before the epoch we observed (see `Shared`).
        let job = unsafe { *sh.job.get() };
        if let Some(f) = job {
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(idx))).is_err() {
                sh.panicked.store(true, Ordering::Release);
            }
        }
        sh.remaining.fetch_sub(1, Ordering::AcqRel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn every_index_runs_once_per_call() {
        let team = SpinTeam::new(3);
        let hits: Vec<AtomicUsize> = (0..3).map(|_| AtomicUsize::new(0)).collect();
        for _ in 0..1000 {
            team.run(&|i| {
                hits[i].fetch_add(1, Ordering::Relaxed);
            });
        }
        assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1000));
    }
}
