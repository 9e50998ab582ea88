//! Inputs the `artifact` fuzz target (`fuzz/`) found, kept so plain `cargo test` keeps
//! them fixed.

/// The fuzz target's "repair": the first byte is the mode (1 = recompute the header's
/// `payload_len` and `digest` for the payload that follows), the rest is the artifact.
fn repaired(data: &[u8]) -> Vec<u8> {
    assert_eq!(data[0], 1);
    let data = &data[1..];
    let hl = u32::from_le_bytes(data[12..16].try_into().unwrap()) as usize;
    let payload = &data[16 + hl..];
    let mut h: serde_json::Value = serde_json::from_slice(&data[16..16 + hl]).unwrap();
    h["payload_len"] = (payload.len() as u64).into();
    h["digest"] = artifact::digest_bytes(payload).into();
    let h = serde_json::to_vec(&h).unwrap();
    let mut out = data[..12].to_vec();
    out.extend_from_slice(&(h.len() as u32).to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(payload);
    out
}

#[test]
fn payload_with_trailing_bytes_is_rejected() {
    // a real `labels` entry followed by 64 extra bytes, digest recomputed: it used to load,
    // and `to_bytes` then wrote a header whose payload_len no longer matched
    let b = repaired(include_bytes!("fuzz/repaired-noncanonical-payload.bin"));
    let e = artifact::Artifact::from_bytes("t.art", &b)
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.art"), "{e}");
    assert!(e.contains("payload has 64 bytes after its end"), "{e}");
}

#[test]
fn over_long_varint_is_rejected_and_canonical_bytes_round_trip() {
    let labels = artifact::Payload::Labels(artifact::Labels {
        domain: artifact::Domain::Face,
        labels: vec![1, 0, 1],
    });
    let prov = artifact::Provenance {
        stage: "t".into(),
        stage_version: 1,
        params: serde_json::json!({}),
        inputs: vec![],
        meta: serde_json::json!({}),
        key: String::new(),
    };
    let a = artifact::Artifact::new(prov, labels).unwrap();
    let good = a.to_bytes().unwrap();
    let back = artifact::Artifact::from_bytes("g.art", &good).unwrap();
    assert_eq!(back.to_bytes().unwrap(), good);
    // the same payload with its last varint (a small number) written in two bytes
    let hl = u32::from_le_bytes(good[12..16].try_into().unwrap()) as usize;
    let mut payload = good[16 + hl..].to_vec();
    let last = payload.pop().unwrap();
    assert!(last < 0x80);
    payload.extend([last | 0x80, 0x00]);
    let mut data = vec![1];
    data.extend_from_slice(&good[..16 + hl]);
    data.extend_from_slice(&payload);
    let e = artifact::Artifact::from_bytes("o.art", &repaired(&data))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("o.art") && e.contains("not in canonical encoding"),
        "{e}"
    );
}
