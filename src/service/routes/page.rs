//! The web page for the people at the machine: `GET /` and its assets under `/assets/`, embedded in the binary
//! (no CDN, works offline). Plain HTML, CSS and JavaScript that call the same `/v1/` API as any other client;
//! nothing here computes.
//!
//! With `BORESIM_PAGE_DIR` set (development only), the files are read from that directory on every request, so the
//! page can be edited and reloaded without rebuilding the server.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

const INDEX_HTML: &str = include_str!("../page/index.html");
/// The assets under `/assets/`: name, text, content type. The scripts are classic scripts sharing one global
/// scope, loaded by `index.html` in this order.
const ASSETS: [(&str, &str, &str); 6] = [
    ("style.css", include_str!("../page/style.css"), "text/css; charset=utf-8"),
    ("common.js", include_str!("../page/common.js"), JS),
    ("safe-depth.js", include_str!("../page/safe-depth.js"), JS),
    ("jobs.js", include_str!("../page/jobs.js"), JS),
    ("recordings.js", include_str!("../page/recordings.js"), JS),
    ("main.js", include_str!("../page/main.js"), JS),
];
const JS: &str = "text/javascript; charset=utf-8";

fn asset(name: &str, embedded: &'static str, content_type: &'static str) -> Response {
    let body = match std::env::var_os("BORESIM_PAGE_DIR") {
        Some(dir) => match std::fs::read_to_string(std::path::Path::new(&dir).join(name)) {
            Ok(text) => text,
            Err(e) => {
                return (StatusCode::INTERNAL_SERVER_ERROR, format!("BORESIM_PAGE_DIR/{name}: {e}")).into_response();
            }
        },
        None => embedded.to_owned(),
    };
    let mut resp = body.into_response();
    let h = resp.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    // the page is small and versioned with the binary; revalidate so an upgraded server is seen at once
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'; object-src 'none'; \
             frame-ancestors 'none'; base-uri 'none'",
        ),
    );
    h.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    resp
}

/// The page.
pub async fn index() -> Response {
    asset("index.html", INDEX_HTML, "text/html; charset=utf-8")
}

/// One of its assets (404 for a name not in [`ASSETS`], so no path from the request reaches the file system).
pub async fn asset_named(axum::extract::Path(name): axum::extract::Path<String>) -> Response {
    match ASSETS.iter().find(|(n, _, _)| *n == name) {
        Some((n, text, content_type)) => asset(n, text, content_type),
        None => crate::service::problem::ApiError::NotFound(format!("page asset `{name}`")).into_response(),
    }
}
