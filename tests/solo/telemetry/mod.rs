//! The monitoring endpoints against a crowd of sockets, with the cycle's overruns counted.

mod connection_crowd;
