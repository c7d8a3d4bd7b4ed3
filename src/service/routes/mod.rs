//! HTTP handlers, one module per resource. Each handler documents itself for OpenAPI (`#[utoipa::path]`),
//! including every problem status it can return.

pub mod jobs;
pub mod modal;
pub mod ops;
pub mod overhang;
pub mod page;
pub mod safe_depth;
pub mod uploads;
pub mod views;
