//! What each supervised process costs: CPU seconds over its incarnations and peak
//! resident memory, sampled from `/proc`.

use serde_json::{Value, json};

/// CPU seconds (user + system) and peak resident memory (kB) of process `pid`, from
/// `/proc` (None when it is gone or `/proc` is not there).
pub fn usage_of(pid: u32) -> Option<(f64, u64)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest = stat.get(stat.rfind(')')? + 2..)?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    // `/proc` counts in USER_HZ, 100 on every Linux ABI.
    let hz = 100.0;
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let hwm = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    Some((ticks / hz, hwm))
}

/// Whether process `pid` is stopped (SIGSTOP, or a tracer's stop), from `/proc`.
pub fn is_stopped(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|stat| {
            let rest = stat.get(stat.rfind(')')? + 2..)?;
            rest.chars().next()
        })
        .is_some_and(|state| matches!(state, 'T' | 't'))
}

/// One process's usage over its incarnations.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Usage {
    /// CPU seconds of incarnations that have exited.
    pub cpu_before_s: f64,
    /// The current incarnation's latest CPU seconds.
    pub cpu_now_s: f64,
    /// Peak resident memory of any incarnation, kB (`VmHWM`).
    pub peak_rss_kb: u64,
}

impl Usage {
    /// Takes a sample of `pid`.
    pub fn sample(&mut self, pid: Option<u32>) {
        if let Some((cpu, hwm)) = pid.and_then(usage_of) {
            self.cpu_now_s = cpu;
            self.peak_rss_kb = self.peak_rss_kb.max(hwm);
        }
    }

    /// The incarnation exited: its CPU time is counted.
    pub fn exited(&mut self) {
        self.cpu_before_s += std::mem::take(&mut self.cpu_now_s);
    }

    /// As `result.json` gives it.
    pub fn json(&self, incarnations: u32) -> Value {
        json!({"cpu_s": self.cpu_before_s + self.cpu_now_s, "peak_rss_kb": self.peak_rss_kb, "incarnations": incarnations})
    }
}
