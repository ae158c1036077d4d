//! Ctrl-C for runs: SIGINT (and SIGTERM) set a process-wide flag that the
//! plant adapters check every frame, so a run stops at a frame boundary,
//! finishes its log with reason `interrupted` and the command exits with
//! its own code (see [`crate::run`]).
//!
//! The handler only stores to an atomic, the one thing a signal handler may
//! safely do. The JSBSim host is in our process group and gets the same
//! SIGINT; a link failure seen while the flag is set is therefore reported
//! as the interruption, not as a host failure.

use std::sync::atomic::{AtomicBool, Ordering};
use thiserror::Error;

/// A run stopped by Ctrl-C.
#[derive(Debug, Error)]
#[error("interrupted (Ctrl-C)")]
pub struct Interrupted;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Installs the handler for SIGINT and SIGTERM (idempotent).
pub fn install() {
    // SAFETY: `on_signal` is async-signal-safe (one atomic store); the
    // sigaction struct is fully initialized before use.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
        action.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut action.sa_mask);
        for signal in [libc::SIGINT, libc::SIGTERM] {
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
}

/// Whether Ctrl-C (or SIGTERM) arrived since start-up.
pub fn requested() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}
