//! Sweeps on every core: independent runs (scenarios, robustness cases) spread over threads,
//! their results in the input's order, so that a sweep's output does not depend on how many
//! threads ran it (each run builds its own simulator and controller, and is deterministic).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `requested` threads, or one per core for 0.
pub fn thread_count(requested: usize) -> usize {
    match requested {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
}

/// `f(k, &items[k])` for every item on `threads` threads (at least one), each thread taking the
/// next item as it frees up; the results in the items' order. `done` hears the number finished
/// after each.
pub fn map_in_order<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    done: &(dyn Fn(usize) + Sync),
    f: impl Fn(usize, &T) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.max(1).min(items.len().max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(item) = items.get(k) else { break };
                let r = f(k, item);
                if let Ok(mut all) = results.lock() {
                    all[k] = Some(r);
                }
                done(finished.fetch_add(1, Ordering::SeqCst) + 1);
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.expect("every item ran"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_order_whatever_the_thread_count() {
        let items: Vec<u64> = (0..50).collect();
        // Uneven work, so that threads finish out of order.
        let work = |k: usize, x: &u64| {
            std::thread::sleep(std::time::Duration::from_micros(((k * 7) % 5) as u64 * 200));
            x * x + k as u64
        };
        let one = map_in_order(&items, 1, &|_| {}, work);
        for threads in [2, 3, 8, 100] {
            let done = AtomicUsize::new(0);
            let many = map_in_order(
                &items,
                threads,
                &|n| {
                    done.fetch_max(n, Ordering::SeqCst);
                },
                work,
            );
            assert_eq!(many, one, "{threads} threads");
            assert_eq!(done.load(Ordering::SeqCst), items.len());
        }
        assert!(map_in_order(&[] as &[u64], 4, &|_| {}, work).is_empty());
        assert!(thread_count(0) >= 1);
        assert_eq!(thread_count(3), 3);
    }
}
