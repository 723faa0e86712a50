//! The threads an optimization's flights run on.
//!
//! A rayon worker with nothing to do goes to sleep within microseconds, and waking it takes
//! 50 to 130 us on a virtual machine (measured on the 2-core KVM machine of
//! `results/BENCHMARKS.md`): as long as a Delta III flight. So a flight handed to a sleeping
//! thread beside another often starts only when the other is done. An optimization run alone
//! therefore gets a pool of its own whose other threads keep looking for work for as long as it
//! runs ("active waiting", as OpenMP's `OMP_WAIT_POLICY=active`), yielding their core to any
//! other thread that wants it.

use std::sync::atomic::{AtomicBool, Ordering};

/// Runs `f` on a pool of its own with as many threads as the current one, whose other threads
/// look for its parallel work without sleeping until `f` returns, when called from outside any
/// pool with more than one thread; else on the current pool as it is (inside a pool other work
/// may be waiting for its threads: a batch's other problems). What `f` computes must not depend
/// on which thread runs what.
pub fn run_alone<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let threads = rayon::current_num_threads();
    if threads > 1 && rayon::current_thread_index().is_none() {
        return on_own_pool(threads, f);
    }
    // On a thread of the pool, whose parallel work then needs no hand-over from outside it.
    rayon::scope(|_| f())
}

/// `f` on a new pool of `threads` threads whose other threads look for its work until it
/// returns (or, if the pool cannot be built, on the current pool as it is).
fn on_own_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    match rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("ascent-{i}"))
        .build()
    {
        Ok(pool) => pool.install(|| with_busy_helpers(f)),
        Err(_) => rayon::scope(|_| f()),
    }
}

/// `f` on this worker while every other worker of its pool runs the pool's pending work until
/// `f` returns, yielding its core between looks.
fn with_busy_helpers<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let done = AtomicBool::new(false);
    let home = rayon::current_thread_index();
    rayon::scope(|s| {
        s.spawn_broadcast(|_, ctx| {
            if Some(ctx.index()) == home {
                return;
            }
            while !done.load(Ordering::Acquire) {
                if rayon::yield_now() != Some(rayon::Yield::Executed) {
                    std::thread::yield_now();
                }
            }
        });
        // Set when `f` returns or unwinds: a panic in `f` must not leave the helpers looking
        // for work for ever, which would keep the scope, and the process, from ending.
        let _finished = SetOnDrop(&done);
        f()
    })
}

struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_on_a_pool_of_its_own_from_outside_and_on_the_current_pool_inside() {
        let name = || std::thread::current().name().map(str::to_string);
        let outside = std::thread::spawn(move || {
            let threads = rayon::current_num_threads();
            (
                threads,
                run_alone(move || (name(), rayon::current_num_threads())),
            )
        })
        .join()
        .unwrap();
        let (threads, (thread, count)) = outside;
        assert_eq!(count, threads);
        if threads > 1 {
            assert!(
                thread.is_some_and(|n| n.starts_with("ascent-")),
                "on its own pool"
            );
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .thread_name(|i| format!("outer-{i}"))
            .build()
            .unwrap();
        let (thread, count) =
            pool.install(|| run_alone(move || (name(), rayon::current_num_threads())));
        assert_eq!(count, 3);
        assert!(
            thread.is_some_and(|n| n.starts_with("outer-")),
            "on the current pool"
        );
    }

    #[test]
    fn a_panic_inside_reaches_the_caller_instead_of_hanging() {
        // Before the helpers were told on unwinding, they looked for work for ever and the
        // scope never returned.
        let (sent, received) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let outcome = std::panic::catch_unwind(|| {
                on_own_pool(2, || {
                    use rayon::prelude::*;
                    (0..4u32)
                        .into_par_iter()
                        .for_each(|i| assert_ne!(i, 3, "task 3 fails"));
                })
            });
            let _ = sent.send(outcome.is_err());
        });
        let panicked = received
            .recv_timeout(std::time::Duration::from_secs(20))
            .expect("the panic ended the run within 20 s");
        assert!(panicked, "the panic reached the caller");
    }

    #[test]
    fn parallel_work_inside_completes_with_every_result_in_order() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let serial: Vec<u64> = pool.install(|| (0..200u64).map(|i| i * i).collect());
        let parallel: Vec<u64> = std::thread::spawn(|| {
            run_alone(|| {
                use rayon::prelude::*;
                (0..200u64).into_par_iter().map(|i| i * i).collect()
            })
        })
        .join()
        .unwrap();
        assert_eq!(serial, parallel);
    }
}
