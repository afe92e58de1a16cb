//! Integration tests that measure the test process itself: the soak's resident memory
//! (`/proc/self/status`, hour 1 against hour 24) and the daemon cycle's allocations (a
//! counting global allocator, `allocation-counter`, installed for this whole binary).
//!
//! Both measure process-wide state, so they are a binary of their own (no other test's
//! threads allocate or free beside them; the counting allocator slows no other test) and
//! they take [`ALONE`] so that they do not run beside each other either
//! (docs/architecture.md, "Tests").

use std::sync::{Mutex, MutexGuard};

mod cycle_allocations;
mod soak;

/// Held for the whole of each test of this binary: one at a time.
static ALONE: Mutex<()> = Mutex::new(());

/// Waits until no other test of this binary runs. A test that failed while holding the
/// lock does not stop the others (the poison is ignored: the guarded value is `()`).
fn alone() -> MutexGuard<'static, ()> {
    ALONE.lock().unwrap_or_else(|e| e.into_inner())
}
