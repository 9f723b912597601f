//! Per-drone work on several threads, with results independent of the thread count.

use bevy_ecs::prelude::Resource;
use rayon::prelude::*;
use rayon::{ThreadPool, ThreadPoolBuilder};
use std::sync::{Arc, Mutex};

/// How many threads the per-drone systems (the safety filters, the replanning) may use
/// (default 1).
///
/// Each drone's work depends only on that drone's own state, so the drones are solved in
/// parallel ([`map_in_groups`]) and every result is applied
/// afterwards in drone order: a run is bit-identical whatever the thread count.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct DroneThreads(pub usize);

impl Default for DroneThreads {
    fn default() -> Self {
        Self(1)
    }
}

/// `f` applied to every item, in order, on at most `threads` threads (on the calling thread
/// when there is one thread or one item). The results come back in item order.
///
/// The threads are a rayon pool of that size, built on first use and kept for the process: a
/// step of a many-drone run calls this several times (once per priority level of the safety
/// filters), and spawning threads on every call cost more than the work of a small level. Work
/// stealing balances drones of unequal cost; which thread solves an item never changes its
/// result.
///
/// Panics if `f` panics (on any thread).
pub fn map_in_groups<T, R, F>(items: &mut [T], threads: usize, f: F) -> Vec<R>
where
    T: Send,
    R: Send,
    F: Fn(&mut T) -> R + Sync,
{
    let n_threads = threads.clamp(1, items.len().max(1));
    if n_threads == 1 {
        return items.iter_mut().map(&f).collect();
    }
    pool(threads).install(|| items.par_iter_mut().map(&f).collect())
}

/// The process's pool of `threads` threads.
fn pool(threads: usize) -> Arc<ThreadPool> {
    static POOLS: Mutex<Vec<(usize, Arc<ThreadPool>)>> = Mutex::new(Vec::new());
    let mut pools = POOLS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((_, pool)) = pools.iter().find(|(n, _)| *n == threads) {
        return pool.clone();
    }
    let pool = Arc::new(
        ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("safeflight-drones-{i}"))
            .build()
            .expect("the OS refused to start the per-drone worker threads"),
    );
    pools.push((threads, pool.clone()));
    pool
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn results_come_back_in_item_order_for_any_thread_count() {
        for threads in [0, 1, 2, 3, 7, 20] {
            let mut items: Vec<u64> = (0..11).collect();
            let out = map_in_groups(&mut items, threads, |x| {
                *x += 1;
                *x * 10
            });
            assert_eq!(out, (1..=11).map(|x| x * 10).collect::<Vec<_>>(), "{threads} threads");
            assert_eq!(items, (1..=11).collect::<Vec<_>>());
        }
        assert!(map_in_groups(&mut Vec::<u8>::new(), 2, |_| 0).is_empty());
    }
}
