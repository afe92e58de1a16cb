//! The PLC link against two hostile PLCs for a minute each.

mod link_storm;
