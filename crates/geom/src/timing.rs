//! The median-of-N wall-clock timer every crate's benchmarks share.

use std::time::Instant;

/// Runs `f` once to warm up (caches, lazy initialisation, thread pools), then `iters` more times
/// (at least once), and returns the median wall time of those runs in seconds.
///
/// The median, unlike the mean, ignores the odd run disturbed by another process on a shared machine.
pub fn median_secs(iters: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut times: Vec<f64> = (0..iters.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let n = times.len();
    if n % 2 == 1 { times[n / 2] } else { 0.5 * (times[n / 2 - 1] + times[n / 2]) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_warmup_plus_iters() {
        let mut calls = 0;
        let t = median_secs(4, || calls += 1);
        assert_eq!(calls, 5);
        assert!(t >= 0.0 && t.is_finite());
        let mut calls = 0;
        median_secs(0, || calls += 1);
        assert_eq!(calls, 2);
    }

    #[test]
    fn median_ignores_outlier() {
        // Sleeps of 1, 1, 1, 1, 500 ms after the warm-up: the median is ~1 ms, the mean ~100 ms,
        // the max 500 ms; the bound separates them with a wide margin for a loaded machine.
        let plan = [0u64, 1, 1, 1, 1, 500];
        let mut k = 0;
        let t = median_secs(5, || {
            std::thread::sleep(std::time::Duration::from_millis(plan[k]));
            k += 1;
        });
        assert!(t >= 0.001 && t < 0.09, "{t}");
    }
}
