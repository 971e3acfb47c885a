//! SIGTERM and SIGINT as a flag the loops check (iceoryx2's own handling is
//! disabled everywhere), the same in every process; which signal came, and how
//! many, for the process's exit status and its words.
//!
//! A process that ends because it was asked to by a signal exits with the
//! conventional status 128 + the signal's number ([`exit_status`]: 130 for SIGINT,
//! 143 for SIGTERM), not 0, so a supervisor's restart policy sees it was not the
//! process's own end.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU32, Ordering};

static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
/// The last signal received (0: none).
static LAST: AtomicI32 = AtomicI32::new(0);
/// How many stop signals came.
static COUNT: AtomicU32 = AtomicU32::new(0);

extern "C" fn on_signal(sig: i32) {
    LAST.store(sig, Ordering::Relaxed);
    COUNT.fetch_add(1, Ordering::Relaxed);
    if let Some(f) = FLAG.get() {
        f.store(true, Ordering::Relaxed);
    }
}

/// Sets `flag` on SIGTERM or SIGINT. The first flag installed is the one set.
pub fn install(flag: Arc<AtomicBool>) -> Result<(), String> {
    use nix::sys::signal::{SaFlags, SigAction, SigHandler, SigSet, Signal, sigaction};
    let _ = FLAG.set(flag);
    let action = SigAction::new(
        SigHandler::Handler(on_signal),
        SaFlags::empty(),
        SigSet::empty(),
    );
    for sig in [Signal::SIGTERM, Signal::SIGINT] {
        // SAFETY: the handler only stores to atomics, which is async-signal-safe.
        unsafe { sigaction(sig, &action) }
            .map_err(|e| format!("cannot install a {sig} handler: {e}"))?;
    }
    Ok(())
}

/// The stop signal that came last, if any.
pub fn received() -> Option<nix::sys::signal::Signal> {
    match LAST.load(Ordering::Relaxed) {
        0 => None,
        n => nix::sys::signal::Signal::try_from(n).ok(),
    }
}

/// How many stop signals came (a second one asks for haste).
pub fn count() -> u32 {
    COUNT.load(Ordering::Relaxed)
}

/// The conventional exit status of a process that ends because of `sig`.
pub fn exit_status(sig: nix::sys::signal::Signal) -> u8 {
    128u8.saturating_add(sig as i32 as u8)
}

/// `sig`'s name, `SIGINT`.
pub fn name(sig: nix::sys::signal::Signal) -> &'static str {
    sig.as_str()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nix::sys::signal::Signal;

    #[test]
    fn exit_statuses_are_the_conventional_ones() {
        assert_eq!(exit_status(Signal::SIGINT), 130);
        assert_eq!(exit_status(Signal::SIGTERM), 143);
        assert_eq!(name(Signal::SIGTERM), "SIGTERM");
    }
}
