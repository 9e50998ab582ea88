//! The benchmark's `.seg` format: one integer label per input face, one per line.

use crate::error::{Location, MeshError};
use std::path::Path;

/// Formats labels as `.seg` text (one per line, trailing newline).
pub fn to_string(labels: &[u32]) -> String {
    let mut s = String::with_capacity(labels.len() * 3);
    for l in labels {
        s.push_str(&l.to_string());
        s.push('\n');
    }
    s
}

/// Writes labels as `.seg`, atomically.
///
/// # Errors
/// [`MeshError::Io`] naming the file.
pub fn write(path: &Path, labels: &[u32]) -> Result<(), MeshError> {
    crate::write_atomic(path, to_string(labels).as_bytes())
}

/// Parses `.seg` text: non-negative integers, one per non-blank line.
///
/// # Errors
/// [`MeshError::Parse`] naming the line of a non-integer; [`MeshError::Invalid`] if empty.
pub fn parse(file: &str, text: &[u8]) -> Result<Vec<u32>, MeshError> {
    let mut out = Vec::with_capacity(text.len() / 2);
    for (i, line) in text.split(|&b| b == b'\n').enumerate() {
        // fast path, the same value as below: ASCII blanks around 1-9 ASCII digits
        let t = line.trim_ascii();
        if t.is_empty() && line.is_ascii() {
            continue;
        }
        if (1..=9).contains(&t.len()) && t.iter().all(u8::is_ascii_digit) {
            out.push(t.iter().fold(0u32, |v, &d| v * 10 + u32::from(d - b'0')));
            continue;
        }
        let s = std::str::from_utf8(line)
            .map_err(|_| MeshError::parse(file, Location::Line(i + 1), "not valid text"))?;
        let s = s.trim();
        if s.is_empty() {
            continue;
        }
        let v: u32 = s.parse().map_err(|_| {
            MeshError::parse(
                file,
                Location::Line(i + 1),
                format!(
                    "'{}' is not a non-negative integer label",
                    crate::off::truncate(s)
                ),
            )
        })?;
        out.push(v);
    }
    if out.is_empty() {
        return Err(MeshError::invalid(file, "segmentation file has no labels"));
    }
    Ok(out)
}

/// Reads a `.seg` file.
///
/// # Errors
/// As [`parse`], plus [`MeshError::Io`].
pub fn read(path: &Path) -> Result<Vec<u32>, MeshError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| MeshError::io(&name, e))?;
    parse(&name, &bytes)
}

#[cfg(test)]
mod tests {
    #[test]
    fn round_trip_and_errors() {
        let l = vec![0, 3, 1, 1];
        assert_eq!(
            super::parse("a.seg", super::to_string(&l).as_bytes()).unwrap(),
            l
        );
        let e = super::parse("a.seg", b"0\n1\nx\n").unwrap_err().to_string();
        assert_eq!(e, "a.seg: line 3: 'x' is not a non-negative integer label");
        assert!(super::parse("a.seg", b"\n\n").is_err());
        assert!(super::parse("a.seg", b"-1\n").is_err());
        // the fast path (blanks around up to 9 digits) and the general one agree
        assert_eq!(
            super::parse("a.seg", b" 007\r\n\t12 \n\n+5\n4294967295\n123456789\n").unwrap(),
            vec![7, 12, 5, u32::MAX, 123_456_789]
        );
        assert!(super::parse("a.seg", b"4294967296\n").is_err());
        assert!(super::parse("a.seg", b"1 2\n").is_err());
        assert!(super::parse("a.seg", b"\xff\n").is_err());
    }
}
