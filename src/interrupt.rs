//! Ctrl-C as a flag: the first SIGINT asks long loops to stop at the next step (so that files
//! such as `.rrd` recordings are finalised); a second one terminates as usual.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigint(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
    // Async-signal-safe: restore the default action so that a second Ctrl-C kills.
    // SAFETY: `signal` is async-signal-safe; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
    }
}

/// Installs the handler (Unix; elsewhere Ctrl-C keeps its default action).
pub fn install() {
    #[cfg(unix)]
    // SAFETY: the handler only stores to an atomic and calls `signal`, both async-signal-safe.
    unsafe {
        libc::signal(
            libc::SIGINT,
            on_sigint as extern "C" fn(libc::c_int) as libc::sighandler_t,
        );
    }
}

/// Whether Ctrl-C was pressed since [`install`].
pub fn requested() -> bool {
    STOP.load(Ordering::SeqCst)
}
