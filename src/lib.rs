//! boresim: boring-bar dynamics — exact modal model of a bar in a bushing, impact-damper response, stability
//! lobes, recordings and reconciliation — as a library, a CLI and an HTTP service.
//!
//! Layers (see ARCHITECTURE.md): [`physics`] is the pure numerical core; [`jobs`] names every job kind and runs it;
//! [`service`] owns the wire formats and (later) the HTTP server, queue and store; `main.rs` is the CLI.

pub mod formats;
pub mod jobs;
pub mod physics;
pub mod service;

#[cfg(test)]
mod tidy_tests;
