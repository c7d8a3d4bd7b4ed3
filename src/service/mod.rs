//! The service shell: wire documents (DTOs), the HTTP server, the durable job queue and its workers.
//!
//! * [`dto`] — every JSON shape (job, result and problem documents, API envelopes).
//! * [`server`] — start-up, middleware, graceful shutdown; [`routes`] — the handlers; [`openapi`] — the document.
//! * [`store`] — the queue and results (`Store` trait; SQLite and PostgreSQL); [`worker`] — claims and computes.
//! * [`problem`] — the one HTTP error type (RFC 9457); [`responses`] — the problem responses routes document;
//!   [`extract`] — extractors that reject with problems; [`uploaded`] — the uploaded files a job reads.
//! * [`config`], [`auth`], [`metrics`], [`canonical`] (de-duplication hash), [`finite`] (NaN guard), [`state`].
//!
//! Only this module knows HTTP, JSON and SQL; it calls the job layer through `jobs::{run, parts, run_part, merge}`
//! and stays generic over `JobDocument`/`JobSpec`, so a new job kind needs no change here.

pub mod auth;
pub mod canonical;
pub mod config;
pub mod extract;
pub mod finite;
pub mod locate;
pub mod metrics;
pub mod openapi;
pub mod problem;
pub mod responses;
pub mod routes;
pub mod server;
pub mod state;
pub mod store;
pub mod uploaded;
pub mod worker;
