//! Per-drone work on several threads, with results independent of the thread count.

use bevy_ecs::prelude::Resource;

/// How many threads the per-drone systems (the safety filters, the replanning) may use
/// (default 1).
///
/// Each drone's work depends only on that drone's own state, so the drones are split into
/// contiguous groups solved in parallel ([`map_in_groups`]) and every result is applied
/// afterwards in drone order: a run is bit-identical whatever the thread count.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct DroneThreads(pub usize);

impl Default for DroneThreads {
    fn default() -> Self {
        Self(1)
    }
}

/// `f` applied to every item, in order, the items split into at most `threads` contiguous
/// groups that run on scoped threads (on the calling thread when there is one group). The
/// results come back in item order.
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
    let group = items.len().div_ceil(n_threads);
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks_mut(group)
            .map(|chunk| scope.spawn(move || chunk.iter_mut().map(f).collect::<Vec<R>>()))
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("a per-drone worker thread panicked")).collect()
    })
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
