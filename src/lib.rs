//! boresim: boring-bar dynamics — exact modal model of a bar in a bushing, impact-damper response, stability
//! lobes, recordings and reconciliation — as a library, a CLI and an HTTP service.
//!
//! Layers (see ARCHITECTURE.md), lowest first: [`physics`] is the pure numerical core; [`formats`] reads and writes
//! recording files; [`jobs`] names every job kind and runs it; [`documents`] is the wire format (job, result,
//! manifest and API documents) shared by the CLI and the service; [`service`] is the HTTP server, queue and store;
//! `main.rs` is the CLI.

pub mod documents;
pub mod formats;
pub mod jobs;
pub mod physics;
pub mod render;
pub mod service;

#[cfg(test)]
mod tidy_tests;
