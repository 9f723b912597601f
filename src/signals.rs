//! Requests to stop from outside the process: SIGINT (Ctrl-C), SIGTERM (`timeout`, Slurm,
//! Kubernetes, `docker stop`) and SIGHUP (the terminal closed).
//!
//! [`install`] (first thing in `main`, before any file is written) makes the first of these
//! signals a request: it sets [`stop_requested`] and records which signal it was, and the run
//! stops stepping, finishes its log, prints its summary and exits with [`exit_code`]
//! (128 + the signal's number: 130, 143, 129). A second one runs the signal's default action
//! (the process ends at once, killed by that signal; the log is then readable up to its last
//! closed chunk, as after a SIGKILL).
//!
//! Commands that do not poll the request (`bench`, `plan`, ...) call [`stop_at_once`]: every
//! such signal then ends them at once, as if no handler were installed.
//!
//! Left open: a signal that arrives between `exec` and `main` (the dynamic loader, about a
//! millisecond) still finds no handler and kills the process.

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The signals that ask a run to stop.
pub const STOP_SIGNALS: [i32; 3] = [SIGINT, SIGTERM, SIGHUP];

/// Set by the first stop signal (or by [`stop_at_once`]); once set, the next signal runs its
/// default action.
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);
/// Number of the last stop signal received (0: none).
static RECEIVED: AtomicUsize = AtomicUsize::new(0);
/// The outcome of the one installation.
static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();

/// Installs the handlers of [`STOP_SIGNALS`] (once; later calls return the first outcome).
pub fn install() -> Result<(), String> {
    INSTALLED
        .get_or_init(|| {
            for signal in STOP_SIGNALS {
                // The order matters: the default action is checked before the flag is set, so
                // it runs from the second signal on.
                signal_hook::flag::register_conditional_default(signal, &STOP_REQUESTED)
                    .and_then(|_| signal_hook::flag::register_usize(signal, &RECEIVED, signal as usize))
                    .and_then(|_| signal_hook::flag::register(signal, &STOP_REQUESTED))
                    .map_err(|e| format!("cannot install the handler of signal {signal}: {e}"))?;
            }
            Ok(())
        })
        .clone()
}

/// The flag the step loop polls: set once a stop signal has arrived.
pub fn stop_requested() -> &'static AtomicBool {
    &STOP_REQUESTED
}

/// The stop signal received, if any (its number).
pub fn received() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        n => Some(n as i32),
    }
}

/// The exit status after a stop signal: 128 + its number (SIGINT 130, SIGTERM 143, SIGHUP 129).
pub fn exit_code() -> Option<u8> {
    received().map(|n| (128 + n) as u8)
}

/// For commands that cannot stop part-way: from now on a stop signal ends the process at once
/// (its default action). Returns the exit status if one has already arrived (the caller should
/// then return it without doing anything).
pub fn stop_at_once() -> Option<u8> {
    STOP_REQUESTED.store(true, Ordering::SeqCst);
    // A signal that came before the store set `RECEIVED` (and did not end the process).
    exit_code()
}
