//! The memory a run takes at its peak, estimated from the case before anything is allocated,
//! and the memory the machine has for it: a case that would not fit is refused with both
//! figures instead of being killed hours in.
//!
//! The estimate is an upper one for a dense bed (the end of every packing run): per particle
//! the state (~0.8 kB with its listed pairs and contact history, measured at 1e6 particles by
//! `examples/checkpoint_million.rs`), the last good state the runner keeps through each chunk
//! (~0.5 kB), a checkpoint being written (a copy of the state and its encoding, ~0.9 kB) and
//! a snapshot being written (~0.1 kB), rounded up; per time-series sample its eight values
//! held by the recorder, a checkpoint and its encoding. 5000 particles of the anchors' dense
//! bed, checkpointed every 10 steps, peaked at 25.5 MB against the 31.8 MB estimated; the
//! dense bed tiled to 2e5 and 1e6 particles peaked at 2983 and 2846 B per particle with a
//! checkpoint (`benches/memory/peak_rss.sh`), under the 3.1 kB taken here.

use crate::error::{DemError, Result};

/// The process before the run: code, HDF5, thread stacks, bytes.
pub const BASE_BYTES: f64 = 16.0 * 1024.0 * 1024.0;
/// Per particle, dense bed, checkpoint and snapshot being written, bytes.
pub const BYTES_PER_PARTICLE: f64 = 3100.0;
/// Per time-series sample, bytes.
pub const BYTES_PER_SAMPLE: f64 = 256.0;

/// Peak memory of a run of `n` particles taking `samples` time-series samples, bytes.
pub fn peak_bytes(n: usize, samples: f64) -> f64 {
    BASE_BYTES + n as f64 * BYTES_PER_PARTICLE + samples * BYTES_PER_SAMPLE
}

/// Memory available to this process, bytes: the kernel's `MemAvailable`, and no more than the
/// control group's limit less its use (a container's share). None where neither is readable.
pub fn available_bytes() -> Option<f64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
        line.split_whitespace().nth(1)?.parse::<f64>().ok().map(|kib| kib * 1024.0)
    });
    let read = |f: &str| std::fs::read_to_string(format!("/sys/fs/cgroup/{f}")).ok()?.trim().parse::<f64>().ok();
    // cgroup v2: "max" (no limit) does not parse and leaves the kernel's figure.
    let cgroup = read("memory.max").map(|max| (max - read("memory.current").unwrap_or(0.0)).max(0.0));
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Refuses a run of `n` particles and `samples` samples that would not fit in `available`
/// bytes (None: unknown, nothing refused); `field` is the setting that sets `n`.
pub fn refuse_beyond_memory(field: &str, n: usize, samples: f64, available: Option<f64>) -> Result<()> {
    let need = peak_bytes(n, samples);
    let Some(have) = available else { return Ok(()) };
    if need > have {
        let gib = |b: f64| b / (1u64 << 30) as f64;
        return Err(DemError::invalid(
            field,
            format!(
                "{n} particles and {samples:.0} time-series samples need about {:.1} GiB at the run's peak \
                 ({:.1} kB per particle in a dense bed, checkpoints included), and {:.1} GiB are available: \
                 take fewer particles (or a longer output.sample_interval), or a machine with more memory",
                gib(need),
                BYTES_PER_PARTICLE / 1000.0,
                gib(have)
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_beyond_the_memory_is_refused_with_both_figures() {
        let gib = (1u64 << 30) as f64;
        assert!(refuse_beyond_memory("particles.count", 5000, 1e4, Some(gib)).is_ok());
        let e = refuse_beyond_memory("particles.count", 1_000_000, 0.0, Some(gib)).unwrap_err().to_string();
        assert!(e.contains("particles.count") && e.contains("2.9 GiB") && e.contains("1.0 GiB are available"), "{e}");
        // Samples count too: 1e8 of them are ~24 GiB.
        let e = refuse_beyond_memory("output.sample_interval", 10, 1e8, Some(gib)).unwrap_err().to_string();
        assert!(e.contains("output.sample_interval"), "{e}");
        assert!(refuse_beyond_memory("particles.count", usize::MAX / 4096, 0.0, None).is_ok(), "unknown: not refused");
    }

    #[test]
    fn this_machine_reports_some_memory() {
        if std::path::Path::new("/proc/meminfo").exists() {
            let have = available_bytes().expect("MemAvailable");
            assert!(have > 0.0 && have < 1e15, "{have}");
        }
    }
}
