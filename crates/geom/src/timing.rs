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

/// Process CPU seconds (user + system, all threads) so far; 0 where `/proc` is unavailable.
pub fn cpu_secs() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    // Field 3 (state) is index 0 here, so utime (14) and stime (15) are indices 11 and 12.
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Prints and returns (median wall time, CPU time per run) of `f` in milliseconds: the median
/// as [`median_secs`], then `iters` more runs for the process CPU time.
pub fn measure(what: &str, iters: usize, mut f: impl FnMut()) -> (f64, f64) {
    let wall = median_secs(iters, &mut f) * 1e3;
    let c0 = cpu_secs();
    for _ in 0..iters.max(1) {
        f();
    }
    let cpu = (cpu_secs() - c0) / iters.max(1) as f64 * 1e3;
    println!("  {what:<42} median {wall:8.3} ms   cpu/run {cpu:8.2} ms");
    (wall, cpu)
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
