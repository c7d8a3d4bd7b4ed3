//! Uploaded recording files as a job sees them: the `upload:<sha256>` reference, and the files a job names,
//! fetched from the store before its (synchronous) validation reads them. Below both the upload routes and the
//! worker, which use it.

use std::collections::HashMap;

use super::store::{Store, StoreError};
use crate::documents::recordings::FileResolver;

/// The prefix of a job document's `file` that names an upload.
pub const UPLOAD_PREFIX: &str = "upload:";

/// Whether `s` is an upload id: 64 lower-case hex digits (a SHA-256).
pub fn is_sha256_hex(s: &str) -> bool {
    s.len() == 64 && s.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// Uploaded files a job references, fetched from the store before the (synchronous) validation reads them.
#[derive(Debug, Default)]
pub struct UploadFiles(HashMap<String, Vec<u8>>);

impl FileResolver for UploadFiles {
    fn read(&self, file: &str) -> Result<Vec<u8>, String> {
        if let Some(bytes) = self.0.get(file) {
            return Ok(bytes.clone());
        }
        match file.strip_prefix(UPLOAD_PREFIX) {
            Some(id) if is_sha256_hex(id) => {
                Err(format!("no upload with id {id}; upload the file to POST /v1/uploads"))
            }
            Some(id) => Err(format!("'{id}' is not an upload id (64 lower-case hex digits)")),
            None => Err(format!(
                "the service reads recording files by upload id only: upload '{file}' to POST /v1/uploads and give \
                 `upload:<id>` (paths are for the CLI)"
            )),
        }
    }
}

/// Fetch every `upload:<id>` reference that exists; the others are reported by [`UploadFiles::read`] with the
/// field they occur in.
pub async fn prefetch(store: &dyn Store, refs: &[String]) -> Result<UploadFiles, StoreError> {
    let mut files = HashMap::new();
    for r in refs {
        let Some(id) = r.strip_prefix(UPLOAD_PREFIX) else { continue };
        if !is_sha256_hex(id) || files.contains_key(r) {
            continue;
        }
        if let Some((_, bytes)) = store.upload(id).await? {
            files.insert(r.clone(), bytes);
        }
    }
    Ok(UploadFiles(files))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::canonical::sha256_hex_bytes;

    #[test]
    fn ids_and_resolver_messages() {
        let id = sha256_hex_bytes(b"abc");
        assert_eq!(id, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        assert!(is_sha256_hex(&id));
        assert!(!is_sha256_hex(&id.to_uppercase()));
        let files = UploadFiles(HashMap::from([(format!("upload:{id}"), b"abc".to_vec())]));
        assert_eq!(files.read(&format!("upload:{id}")).unwrap(), b"abc");
        assert!(files.read(&format!("upload:{}", "0".repeat(64))).unwrap_err().contains("no upload with id"));
        assert!(files.read("upload:xyz").unwrap_err().contains("not an upload id"));
        assert!(files.read("hit1.csv").unwrap_err().contains("POST /v1/uploads"));
    }
}
