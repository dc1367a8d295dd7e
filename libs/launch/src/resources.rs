//! What a running process costs: its peak resident memory and the CPU time
//! it has used, from `/proc/<pid>/status` (`VmHWM`) and `/proc/<pid>/stat`
//! (`utime`, `stime`). Two fields of two files, read by hand: the `procfs`
//! crate would bring a tree of crates for them.

use serde::Serialize;

/// One process's resource use, read while it still runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Usage {
    /// Peak resident set size, MB (10^6 bytes).
    pub peak_rss_mb: f64,
    /// User plus system CPU time used so far, s.
    pub cpu_s: f64,
}

/// The usage of process `pid`; `None` if it is gone or `/proc` is unreadable.
pub fn usage(pid: u32) -> Option<Usage> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // SAFETY: sysconf only reads a configuration value.
    let ticks_per_s = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    parse(&status, &stat, ticks_per_s as f64)
}

/// [`Usage`] from the text of `status` and `stat`, with `ticks_per_s` clock ticks per second.
fn parse(status: &str, stat: &str, ticks_per_s: f64) -> Option<Usage> {
    let peak_kb: f64 =
        status.lines().find_map(|l| l.strip_prefix("VmHWM:"))?.trim().strip_suffix("kB")?.trim().parse().ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count from after it.
    let fields: Vec<&str> = stat.get(stat.rfind(')')? + 1..)?.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of stat, 12 and 13 after the name.
    let ticks = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    (ticks_per_s > 0.0).then(|| Usage { peak_rss_mb: peak_kb * 1024.0 / 1e6, cpu_s: ticks / ticks_per_s })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_peak_rss_and_the_cpu_time() {
        let status = "Name:\tcontroller\nVmPeak:\t  90000 kB\nVmHWM:\t    9766 kB\nVmRSS:\t    9000 kB\n";
        let stat = "4242 (cf1 (ctl)) S 1 4242 4242 0 -1 4194560 900 0 0 0 250 50 0 0 20 0 3 0 100 0 0";
        let usage = parse(status, stat, 100.0).unwrap();
        assert!((usage.peak_rss_mb - 10.000384).abs() < 1e-6, "{usage:?}");
        assert!((usage.cpu_s - 3.0).abs() < 1e-12, "{usage:?}");
        assert_eq!(parse("Name:\tx\n", stat, 100.0), None, "no VmHWM");
    }

    #[test]
    fn this_process_has_a_usage() {
        let usage = usage(std::process::id()).expect("/proc/self");
        assert!(usage.peak_rss_mb > 0.0 && usage.cpu_s >= 0.0, "{usage:?}");
    }
}
