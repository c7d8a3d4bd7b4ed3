//! The reconcile corpora (issue 11, Done when 2), one test binary: the development corpus the method was tuned on
//! (`reconcile_corpus`, sets from `support/truth/`) and the blind corpus it was never tuned on (`reconcile_blind`,
//! sets from `blind/`, a generator written from a physics brief by a helper who never read the fitting code).
//!
//! They are a binary of their own, apart from `tests/integration/`, so that their long, core-saturating runs never
//! share the machine with the timing-sensitive server tests; and one binary rather than two because every test binary
//! links the whole crate and its dependencies (the cold CI build paid that once per file).
//!
//! `cargo test --test corpora blind_corpus -- --nocapture`, `cargo test --test corpora development_corpus`;
//! `BORESIM_CORPUS=full` runs the whole corpora instead of their CI parts.

// The blind generator is kept as its author wrote it (lints are theirs, not this harness's).
#[allow(warnings, clippy::all, clippy::pedantic)]
mod blind;
mod support;

mod reconcile_blind;
mod reconcile_corpus;
mod seen_records;
