//! Fuzzes `artifact::Artifact::from_bytes`.
//!
//! The payload digest stops random bytes long before the payload decoder, so half the
//! inputs (first byte odd) are first "repaired": the header is parsed as JSON and its
//! `payload_len` and `digest` are recomputed for the payload that follows, so the postcard
//! decoding and the kind check see fuzzed payloads. A loaded artifact must re-serialise
//! to bytes that load again.
#![no_main]

use libfuzzer_sys::fuzz_target;

fn repaired(data: &[u8]) -> Option<Vec<u8>> {
    if data.len() < 16 {
        return None;
    }
    let hl = u32::from_le_bytes(data[12..16].try_into().ok()?) as usize;
    let header = data.get(16..16usize.checked_add(hl)?)?;
    let payload = &data[16 + hl..];
    let mut h: serde_json::Value = serde_json::from_slice(header).ok()?;
    let obj = h.as_object_mut()?;
    obj.insert("payload_len".into(), (payload.len() as u64).into());
    obj.insert("digest".into(), artifact::digest_bytes(payload).into());
    let h = serde_json::to_vec(&h).ok()?;
    let mut out = data[..12].to_vec();
    out.extend_from_slice(&(h.len() as u32).to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(payload);
    Some(out)
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let bytes = if mode & 1 == 1 {
        match repaired(rest) {
            Some(b) => b,
            None => return,
        }
    } else {
        rest.to_vec()
    };
    if let Ok(a) = artifact::Artifact::from_bytes("fuzz.art", &bytes) {
        let again = a
            .to_bytes()
            .unwrap_or_else(|e| panic!("a loaded artifact does not re-serialise: {e}"));
        if let Err(e) = artifact::Artifact::from_bytes("again.art", &again) {
            panic!("a re-serialised artifact does not load: {e}");
        }
    }
});
