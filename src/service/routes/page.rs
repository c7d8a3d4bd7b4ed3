//! The web page for the people at the machine: `GET /` and its two assets, embedded in the binary (no CDN, works
//! offline). Plain HTML, CSS and JavaScript that call the same `/v1/` API as any other client; nothing here computes.
//!
//! With `BORESIM_PAGE_DIR` set (development only), the files are read from that directory on every request, so the
//! page can be edited and reloaded without rebuilding the server.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

const INDEX_HTML: &str = include_str!("../page/index.html");
const APP_JS: &str = include_str!("../page/app.js");
const STYLE_CSS: &str = include_str!("../page/style.css");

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

/// Its script.
pub async fn app_js() -> Response {
    asset("app.js", APP_JS, "text/javascript; charset=utf-8")
}

/// Its style sheet.
pub async fn style_css() -> Response {
    asset("style.css", STYLE_CSS, "text/css; charset=utf-8")
}
