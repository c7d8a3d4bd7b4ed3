//! The pure numerical core of boresim: no I/O, no async, no HTTP, no serialisation.
//!
//! Everything here takes plain validated domain values and returns plain results or typed errors; progress and
//! cancellation enter as small traits ([`Progress`], [`Cancel`]) so the service can drive them.

pub mod beam;
pub mod contact;
pub mod cutting;
pub mod impact;
pub mod progress;
pub mod reconcile;
pub mod response;
pub mod signal;
pub mod stability;

pub use progress::{Cancel, NeverCancel, NoProgress, Progress};
