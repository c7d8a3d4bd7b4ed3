//! The documented problem responses of the handlers: [`problems!`] declares a route's set for `responses(...)`,
//! [`problem_response`] describes one status. Kept apart from [`super::openapi`] (which assembles the document from
//! the routes) so that the routes can name their responses without depending on the document that lists them.

use utoipa::openapi::header::HeaderBuilder;
use utoipa::openapi::response::{Response, ResponseBuilder};
use utoipa::openapi::{ContentBuilder, Ref, RefOr};

use super::problem::PROBLEM_JSON;

/// Declare a named set of problem responses (`problems!(Name: 400, 404)`) for `responses(...)` of a handler.
macro_rules! problems {
    ($name:ident: $($status:literal),+ $(,)?) => {
        #[doc = concat!("Problem responses of a route (", $(stringify!($status), " ",)+ ").")]
        pub struct $name;
        impl utoipa::IntoResponses for $name {
            fn responses() -> std::collections::BTreeMap<
                String,
                utoipa::openapi::RefOr<utoipa::openapi::response::Response>,
            > {
                [$($status),+]
                    .into_iter()
                    .map(|s: u16| (s.to_string(), crate::service::responses::problem_response(s).into()))
                    .collect()
            }
        }
    };
}
pub(crate) use problems;

/// The documented problem response for a status.
pub fn problem_response(status: u16) -> Response {
    let description = match status {
        400 => "Malformed JSON, or a bad query/path parameter (`errors[].parameter` names it)",
        401 => "API keys are configured and the request has no valid `Authorization: Bearer <key>`",
        404 => "No such job",
        409 => "The job is not in a state that allows this (finished, or not finished)",
        413 => "The body exceeds the configured limit",
        415 => "The body is not `application/json`",
        422 => "Invalid job document (`errors[].pointer` names the field), or beyond the compute budget",
        429 => "The queue is full; retry after `Retry-After` seconds",
        500 => "Internal error (logged on the server; the response carries no details)",
        503 => "Temporarily unavailable (database, or too many synchronous computations); see `Retry-After`",
        504 => "The synchronous computation exceeded its time limit",
        _ => "Problem",
    };
    let content = ContentBuilder::new()
        .schema(Some(RefOr::<utoipa::openapi::schema::Schema>::Ref(Ref::from_schema_name("ProblemDoc"))));
    let mut b = ResponseBuilder::new().description(description).content(PROBLEM_JSON, content.build());
    let integer = || utoipa::openapi::schema::ObjectBuilder::new().schema_type(utoipa::openapi::schema::Type::Integer);
    if matches!(status, 429 | 503) {
        b = b.header(
            "Retry-After",
            HeaderBuilder::new().schema(Some(integer())).description(Some("Seconds to wait before retrying")).build(),
        );
    }
    if status == 401 {
        let string = utoipa::openapi::schema::ObjectBuilder::new().schema_type(utoipa::openapi::schema::Type::String);
        b = b.header(
            "WWW-Authenticate",
            HeaderBuilder::new().schema(Some(string)).description(Some("`Bearer`")).build(),
        );
    }
    b.build()
}
