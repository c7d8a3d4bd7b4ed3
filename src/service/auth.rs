//! Optional API keys: write keys for the endpoints that change or consume something (every method but
//! GET/HEAD/OPTIONS), read keys for reading stored data (GET/HEAD under `/v1/`: jobs, results, plots, exports,
//! uploads' metadata).
//!
//! Both are off unless configured (`BORESIM_API_KEYS`, `BORESIM_READ_KEYS`). With read keys set, a read needs a read
//! key or a write key (whoever may submit may read); `/healthz`, `/metrics`, `/openapi.json`, `/docs` and the web
//! page stay open, and so do CORS preflights. Clients send `Authorization: Bearer <key>`. Keys are kept
//! as SHA-256 digests and compared in constant time (every byte of every key is looked at, whatever matches), so
//! response timing tells nothing about a key's prefix. The `Authorization` header is marked sensitive in the
//! tracing layer, so keys never reach the logs.

use axum::extract::{Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};

use super::problem::ApiError;

/// The configured keys, as digests.
#[derive(Clone, Default)]
pub struct ApiKeys(Vec<[u8; 32]>);

impl ApiKeys {
    pub fn new(keys: &[String]) -> Self {
        ApiKeys(keys.iter().map(|k| digest(k)).collect())
    }

    pub fn enabled(&self) -> bool {
        !self.0.is_empty()
    }

    /// Whether `presented` is one of the keys, in time independent of which one (or how much of it) matches.
    pub fn accepts(&self, presented: &str) -> bool {
        let d = digest(presented);
        let mut any = 0u8;
        for k in &self.0 {
            let diff = k.iter().zip(d.iter()).fold(0u8, |acc, (a, b)| acc | (a ^ b));
            any |= u8::from(diff == 0);
        }
        any == 1
    }
}

fn digest(s: &str) -> [u8; 32] {
    Sha256::digest(s.as_bytes()).into()
}

/// The write keys and the read keys of a server.
#[derive(Clone, Default)]
pub struct AccessKeys {
    pub write: ApiKeys,
    pub read: ApiKeys,
}

/// What a request needs.
#[derive(Debug, PartialEq, Eq)]
enum Needs {
    Nothing,
    Write,
    Read,
}

fn needs(keys: &AccessKeys, method: &Method, path: &str) -> Needs {
    match *method {
        Method::OPTIONS => Needs::Nothing,
        Method::GET | Method::HEAD if keys.read.enabled() && (path == "/v1" || path.starts_with("/v1/")) => Needs::Read,
        Method::GET | Method::HEAD => Needs::Nothing,
        _ if keys.write.enabled() => Needs::Write,
        _ => Needs::Nothing,
    }
}

/// Middleware: reject mutating requests without a write key and reads of stored data without a read (or write)
/// key, each only when such keys are configured.
pub async fn require_key(State(keys): State<AccessKeys>, req: Request, next: Next) -> Response {
    let need = needs(&keys, req.method(), req.uri().path());
    if need == Needs::Nothing {
        return next.run(req).await;
    }
    let presented = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer ").or_else(|| v.strip_prefix("bearer ")))
        .map(str::trim);
    let ok = presented.is_some_and(|k| match need {
        Needs::Write => keys.write.accepts(k),
        // both sets are always compared, so timing does not tell which kind a key is
        _ => keys.read.accepts(k) | keys.write.accepts(k),
    });
    if ok { next.run(req).await } else { ApiError::Unauthorized.into_response() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_only_configured_keys() {
        let keys = ApiKeys::new(&["alpha".into(), "beta".into()]);
        assert!(keys.enabled() && keys.accepts("alpha") && keys.accepts("beta"));
        assert!(!keys.accepts("alph") && !keys.accepts("") && !keys.accepts("gamma"));
        assert!(!ApiKeys::default().enabled());
    }

    #[test]
    fn reads_need_a_key_only_under_v1_and_only_with_read_keys() {
        let write_only = AccessKeys { write: ApiKeys::new(&["w".into()]), read: ApiKeys::default() };
        assert_eq!(needs(&write_only, &Method::GET, "/v1/jobs"), Needs::Nothing);
        assert_eq!(needs(&write_only, &Method::POST, "/v1/jobs"), Needs::Write);
        let both = AccessKeys { write: ApiKeys::new(&["w".into()]), read: ApiKeys::new(&["r".into()]) };
        assert_eq!(needs(&both, &Method::GET, "/v1/jobs"), Needs::Read);
        assert_eq!(needs(&both, &Method::HEAD, "/v1/uploads/abc"), Needs::Read);
        assert_eq!(needs(&both, &Method::GET, "/v1x"), Needs::Nothing);
        for open in ["/healthz", "/metrics", "/openapi.json", "/docs/", "/"] {
            assert_eq!(needs(&both, &Method::GET, open), Needs::Nothing, "{open}");
        }
        assert_eq!(needs(&both, &Method::OPTIONS, "/v1/jobs"), Needs::Nothing);
        let read_only = AccessKeys { write: ApiKeys::default(), read: ApiKeys::new(&["r".into()]) };
        assert_eq!(needs(&read_only, &Method::POST, "/v1/jobs"), Needs::Nothing);
    }
}
