//! Fingerprints: of a job's chunks (what resume compares), and the differences between two
//! canonical jobs (for "the job changed" errors).

use super::*;

/// The fingerprint of chunk `c` covering the tasks `r` of the job of fingerprint `job`.
pub fn chunk_fingerprint(job: &str, c: u64, r: std::ops::Range<u64>) -> String {
    ChunkFingerprints::new(job).of(c, r)
}

/// The fingerprints of a job's chunks ([`chunk_fingerprint`]): the SHA-256 of the job's
/// fingerprint, the chunk's index and its task range, the first 16 bytes in hex. The hash
/// of the job's part is taken once and continued for each chunk (a job's 64-character
/// fingerprint is one block of the hash's two).
#[derive(Clone)]
pub struct ChunkFingerprints {
    job: sha2::Sha256,
}

impl ChunkFingerprints {
    pub fn new(job: &str) -> ChunkFingerprints {
        use sha2::Digest;
        let mut h = sha2::Sha256::new();
        h.update(job.as_bytes());
        ChunkFingerprints { job: h }
    }

    /// The fingerprint of chunk `c` covering the tasks `r`.
    pub fn of(&self, c: u64, r: std::ops::Range<u64>) -> String {
        use sha2::Digest;
        let mut h = self.job.clone();
        h.update(c.to_le_bytes());
        h.update(r.start.to_le_bytes());
        h.update(r.end.to_le_bytes());
        const HEX: &[u8; 16] = b"0123456789abcdef";
        let mut out = String::with_capacity(32);
        for b in &h.finalize()[..16] {
            out.push(HEX[usize::from(b >> 4)] as char);
            out.push(HEX[usize::from(b & 15)] as char);
        }
        out
    }
}

/// Paths where two canonical jobs differ, with both values shortened (for "the job changed"
/// errors).
pub fn differences(old: &serde_json::Value, new: &serde_json::Value) -> Vec<String> {
    pub(super) fn walk(
        path: &str,
        a: &serde_json::Value,
        b: &serde_json::Value,
        out: &mut Vec<String>,
    ) {
        let e = |v: &serde_json::Value| echo(&v.to_string());
        match (a, b) {
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    match (x.get(k), y.get(k)) {
                        (Some(u), Some(v)) => walk(&p, u, v, out),
                        (Some(u), None) => out.push(format!("{p} removed (was {})", e(u))),
                        (None, Some(v)) => out.push(format!("{p} added ({})", e(v))),
                        (None, None) => {}
                    }
                }
            }
            _ if a != b => out.push(format!("{path} changed from {} to {}", e(a), e(b))),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", old, new, &mut out);
    out
}
