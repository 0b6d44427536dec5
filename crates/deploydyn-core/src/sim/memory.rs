//! How much memory a run's output table may take, decided before it is allocated.
//!
//! A run keeps its rows in two row-major buffers (the timeseries and, when asked for, the
//! mass properties). A scenario the row limit accepts can still need more memory than the
//! process has: 10⁷ rows come to about 4.5 GB. An allocation that fails aborts a Rust process,
//! and under a memory cgroup the kernel kills it instead, so the run estimates the buffers'
//! size first, compares it with what the process may use, and refuses the scenario in one line
//! naming the key. What the process may use is the smallest of: the system's `MemAvailable`,
//! the room left under the address-space limit (`ulimit -v`), and the room left under the
//! memory cgroup's `memory.max` (Linux; elsewhere only the fallible allocation below guards).
//! The buffers must fit [`HEADROOM`] times: the outputs written from them take more again
//! (`deploydyn run` with its CSV, mass properties and AEM peaked 121 MB above the idle process
//! for 32 MB of tables at 100 001 rows, 3.8 times).

use crate::error::{fmt_val, CoreError};

/// Headroom factor: the buffers must fit this many times into the memory available.
pub(crate) const HEADROOM: u64 = 5;

/// Bytes this process can still allocate, as far as the system tells (None when unknown).
pub(crate) fn available_bytes() -> Option<u64> {
    let mut best: Option<u64> = None;
    let mut take = |v: Option<u64>| {
        if let Some(v) = v {
            best = Some(best.map_or(v, |b| b.min(v)));
        }
    };
    take(meminfo_available());
    take(address_space_room());
    take(cgroup_room());
    best
}

fn read(path: &str) -> Option<String> {
    std::fs::read_to_string(path).ok()
}

/// `MemAvailable` of `/proc/meminfo` [bytes].
fn meminfo_available() -> Option<u64> {
    let text = read("/proc/meminfo")?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb.saturating_mul(1024))
}

/// Soft address-space limit minus the current virtual size (`VmSize`) [bytes].
fn address_space_room() -> Option<u64> {
    let limits = read("/proc/self/limits")?;
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    let soft = line.trim_start_matches("Max address space").split_whitespace().next()?;
    let soft: u64 = soft.parse().ok()?; // "unlimited" → None
    let status = read("/proc/self/status")?;
    let vm = status.lines().find(|l| l.starts_with("VmSize:"))?;
    let kb: u64 = vm.split_whitespace().nth(1)?.parse().ok()?;
    Some(soft.saturating_sub(kb.saturating_mul(1024)))
}

/// `memory.max − memory.current` of this process's cgroup (v2) [bytes].
fn cgroup_room() -> Option<u64> {
    let cg = read("/proc/self/cgroup")?;
    let rel = cg.lines().find_map(|l| l.strip_prefix("0::"))?.trim();
    let dir = format!("/sys/fs/cgroup{}", if rel == "/" { "" } else { rel });
    let max: u64 = read(&format!("{dir}/memory.max"))?.trim().parse().ok()?; // "max" → None
    let cur: u64 = read(&format!("{dir}/memory.current"))?.trim().parse().unwrap_or(0);
    Some(max.saturating_sub(cur))
}

/// Refuse a run whose kept rows (`n_rows × n_values` doubles in all) need more than
/// `available / HEADROOM` bytes; `t_end_s`, `output_step_s` name the scenario's grid.
pub(crate) fn check_fits(
    n_rows: usize,
    n_values: usize,
    available: Option<u64>,
    t_end_s: f64,
    output_step_s: f64,
) -> Result<(), CoreError> {
    let need = (n_rows as u64).saturating_mul(n_values as u64).saturating_mul(8);
    match available {
        Some(avail) if need.saturating_mul(HEADROOM) > avail => Err(CoreError::config(
            "simulation.output_step_s",
            fmt_val(output_step_s),
            format!(
                "gives {n_rows} output rows over t_end_s={} s: {} MB of output tables ({HEADROOM} times that with \
                 the outputs written from them), more than the {} MB this process can still allocate",
                fmt_val(t_end_s),
                need.div_ceil(1 << 20),
                avail >> 20
            ),
            format!(
                "an output grid of at most {} rows here (a larger output_step_s or a shorter t_end_s), or more memory",
                (avail / HEADROOM / 8 / n_values.max(1) as u64)
            ),
        )),
        _ => Ok(()),
    }
}

/// A buffer of `n` doubles reserved without aborting: a failed allocation is a one-line error.
pub(crate) fn reserve(n: usize, what: &str) -> Result<Vec<f64>, CoreError> {
    let mut v: Vec<f64> = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        CoreError::config(
            "simulation.output_step_s",
            format!("{n} values"),
            format!("cannot be allocated for the {what} ({} MB)", (n as u64 * 8).div_ceil(1 << 20)),
            "an output grid with fewer rows, or more memory",
        )
    })?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// B15 of the 0.2 robustness report: 5 000 001 rows × 27 columns under 1.5 GB were accepted
    /// and aborted the process. The estimate refuses them, names the key, and says how many rows
    /// would fit; what fits passes.
    #[test]
    fn the_output_must_fit_the_memory() {
        let avail = Some(1_500u64 << 20);
        let e = check_fits(5_000_001, 27 + 13, avail, 500_000.0, 0.1).unwrap_err().to_string();
        assert!(e.starts_with("simulation.output_step_s: 0.1 gives 5000001 output rows"), "{e}");
        assert!(e.contains("1526 MB of output tables") && e.contains("1500 MB"), "{e}");
        let fit: u64 = e.split("at most ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        assert_eq!(fit, (1_500u64 << 20) / HEADROOM / 8 / 40);
        assert!(check_fits(fit as usize, 40, avail, 1.0, 1.0).is_ok());
        assert!(check_fits(fit as usize + 1, 40, avail, 1.0, 1.0).is_err());
        assert!(check_fits(usize::MAX, 40, None, 1.0, 1.0).is_ok());
        // a reservation the allocator refuses is an error, not an abort
        let e = reserve(usize::MAX / 16, "timeseries").unwrap_err().to_string();
        assert!(e.contains("cannot be allocated for the timeseries"), "{e}");
        assert!(reserve(1000, "timeseries").unwrap().capacity() >= 1000);
    }

    /// On Linux the probes read something (this machine has /proc), and it is below the
    /// physical memory reported by /proc/meminfo's MemTotal.
    #[test]
    fn available_memory_is_read() {
        if let Some(text) = read("/proc/meminfo") {
            let total_kb: u64 = text
                .lines()
                .find(|l| l.starts_with("MemTotal:"))
                .unwrap()
                .split_whitespace()
                .nth(1)
                .unwrap()
                .parse()
                .unwrap();
            let a = available_bytes().expect("available memory on Linux");
            assert!(a > 0 && a <= total_kb * 1024, "{a}");
        }
    }
}
