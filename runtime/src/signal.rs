//! SIGINT/SIGTERM as a flag, for loops that must shut down cleanly.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

static TERMINATE: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    TERMINATE.store(true, Ordering::SeqCst);
}

/// Installs the handler once per process; later calls do nothing.
pub fn install_termination_handler() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        // SAFETY: the handler only stores an atomic; SIGINT/SIGTERM are valid.
        unsafe {
            libc::signal(libc::SIGINT, handler);
            libc::signal(libc::SIGTERM, handler);
        }
    });
}

/// Whether SIGINT or SIGTERM has arrived since [`install_termination_handler`] ran.
pub fn termination_requested() -> bool {
    TERMINATE.load(Ordering::SeqCst)
}
