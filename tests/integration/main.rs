//! The integration tests, one test binary: every test binary links the whole crate and its dependencies, so one
//! file per topic (as these were) cost the cold CI build a compile of the shared harness and a link per file. Each
//! module below is one topic; `common` is the shared harness (real server on port 0, temporary SQLite, HTTP).
//!
//! Run one topic with a filter on its module path, e.g. `cargo test --test integration http_api::`.
//! The reconcile corpora are a binary of their own (`tests/corpora/`), the PostgreSQL suite too (`tests/pg.rs`,
//! its own harness), and `tests/map_restart.rs` (it counts computed cells on the process-global metrics recorder).

#[path = "../common/mod.rs"]
mod common;

mod bad_recordings;
mod burst;
mod cli;
mod crash;
mod cutting_jobs;
mod format_properties;
mod hammer_control;
mod http_api;
mod http_uploads_safe_depth;
mod impact_thesis;
mod known_answers;
mod modal_fast;
mod modal_property;
mod modal_thesis;
mod parametric_map;
mod plots_exports;
mod reconcile_cli;
mod reconcile_http;
mod reconcile_real;
mod reconcile_skipped;
mod recordings_real;
mod stability_jobs;
mod uff_pyuff;
