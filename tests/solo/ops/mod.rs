//! The live page across a daemon restart, in a real browser.

mod live_page_restart;
