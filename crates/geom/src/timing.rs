//! The median-of-N wall-clock timer every crate's benchmarks share, and the process and machine
//! CPU counters that say what a wall time means on a shared machine.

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

/// Machine-wide CPU time counters from `/proc/stat` (all CPUs, seconds): what a benchmark's
/// wall time means depends on them. On a virtual machine, *steal* is time the hypervisor gave
/// this machine's virtual CPUs to other guests: a run with much steal had fewer real cores than
/// the machine reports. All zero where `/proc/stat` is unavailable.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MachineTimes {
    /// User, nice, system, irq and softirq time, seconds.
    pub busy: f64,
    /// Idle and I/O-wait time, seconds.
    pub idle: f64,
    /// Time stolen by the hypervisor, seconds.
    pub steal: f64,
}

impl MachineTimes {
    /// The counters now.
    pub fn now() -> MachineTimes {
        let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
        MachineTimes::parse(stat.lines().next().unwrap_or(""))
    }

    /// Parses the aggregate `cpu  user nice system idle iowait irq softirq steal ...` line
    /// (clock ticks of 1/100 s); missing fields count as 0.
    pub fn parse(line: &str) -> MachineTimes {
        let f: Vec<f64> = line
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse::<f64>().unwrap_or(0.0) / 100.0)
            .collect();
        let at = |i: usize| f.get(i).copied().unwrap_or(0.0);
        MachineTimes {
            busy: at(0) + at(1) + at(2) + at(5) + at(6),
            idle: at(3) + at(4),
            steal: at(7),
        }
    }

    /// The fraction of all CPU time since `earlier` that was stolen (0 when nothing elapsed).
    pub fn steal_since(&self, earlier: &MachineTimes) -> f64 {
        let d = |a: f64, b: f64| (a - b).max(0.0);
        let (b, i, s) =
            (d(self.busy, earlier.busy), d(self.idle, earlier.idle), d(self.steal, earlier.steal));
        if b + i + s > 0.0 { s / (b + i + s) } else { 0.0 }
    }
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
    fn proc_stat_line_parses_and_steal_is_a_fraction() {
        let a = MachineTimes::parse("cpu  100 0 50 800 50 0 0 0 0 0");
        assert_eq!(a, MachineTimes { busy: 1.5, idle: 8.5, steal: 0.0 });
        let b = MachineTimes::parse("cpu  200 0 100 850 50 0 0 100 0 0");
        // 1.5 s busy, 0.5 s idle, 1 s stolen since `a`.
        assert!((b.steal_since(&a) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(a.steal_since(&a), 0.0);
        assert_eq!(MachineTimes::parse("garbage"), MachineTimes::default());
    }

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
        assert!((0.001..0.09).contains(&t), "{t}");
    }
}
