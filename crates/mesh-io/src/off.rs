//! OFF reader (the Princeton benchmark's format).
//!
//! Accepted: an `OFF` header (also `COFF`, `NOFF`, `CNOFF`: extra per-vertex values are
//! ignored), the counts `nv nf [ne]` on the header line or the next, `#` comments and blank
//! lines anywhere, CRLF line endings, polygons of any size (fan-triangulated), and optional
//! per-face colour values after the indices (ignored).

use crate::error::{Location, MeshError};
use crate::Mesh;

/// Iterator over meaningful lines: (1-based line number, tokens) with comments stripped.
struct Lines<'a> {
    rest: &'a [u8],
    line: usize,
}

impl<'a> Lines<'a> {
    fn next_line(&mut self, file: &str) -> Result<Option<(usize, &'a str)>, MeshError> {
        while !self.rest.is_empty() {
            let end = self
                .rest
                .iter()
                .position(|&b| b == b'\n')
                .unwrap_or(self.rest.len());
            let raw = &self.rest[..end];
            self.rest = if end < self.rest.len() {
                &self.rest[end + 1..]
            } else {
                &[]
            };
            self.line += 1;
            let raw = match raw.iter().position(|&b| b == b'#') {
                Some(p) => &raw[..p],
                None => raw,
            };
            let s = std::str::from_utf8(raw).map_err(|_| {
                MeshError::parse(
                    file,
                    Location::Line(self.line),
                    "not valid text (binary data?)",
                )
            })?;
            let s = s.trim();
            if !s.is_empty() {
                return Ok(Some((self.line, s)));
            }
        }
        Ok(None)
    }
}

fn parse_count(file: &str, line: usize, tok: Option<&str>, what: &str) -> Result<usize, MeshError> {
    let tok = tok.ok_or_else(|| {
        MeshError::parse(file, Location::Line(line), format!("missing {what} count"))
    })?;
    tok.parse::<usize>().map_err(|_| {
        MeshError::parse(
            file,
            Location::Line(line),
            format!("{what} count '{tok}' is not a non-negative integer"),
        )
    })
}

/// Parses OFF `bytes`; `file` names the source in errors.
///
/// # Errors
/// [`MeshError::Parse`] with the line for: a missing or wrong magic, bad counts,
/// non-numeric or non-finite coordinates, faces with fewer than 3 vertices, indices out of
/// range or negative, and a file that ends before the counted vertices and faces.
pub fn parse(file: &str, bytes: &[u8]) -> Result<Mesh, MeshError> {
    if bytes.is_empty() {
        return Err(MeshError::invalid(file, "file is empty"));
    }
    let mut lines = Lines {
        rest: bytes,
        line: 0,
    };
    let (l0, first) = lines.next_line(file)?.ok_or_else(|| {
        MeshError::invalid(file, "file has no content (only comments or blank lines)")
    })?;
    let mut toks = first.split_ascii_whitespace();
    let magic = toks.next().unwrap_or("");
    let extra_ok = matches!(magic, "OFF" | "COFF" | "NOFF" | "CNOFF");
    if !extra_ok {
        return Err(MeshError::parse(
            file,
            Location::Line(l0),
            format!("expected 'OFF' header, found '{}'", truncate(magic)),
        ));
    }
    // counts on the header line or the next meaningful line
    let mut rest: Vec<&str> = toks.collect();
    let mut lc = l0;
    if rest.is_empty() {
        let (l, s) = lines.next_line(file)?.ok_or_else(|| {
            MeshError::parse(
                file,
                Location::Line(lines.line.max(l0)),
                format!(
                    "truncated: file ends after the '{magic}' header, before the vertex/face counts"
                ),
            )
        })?;
        lc = l;
        rest = s.split_ascii_whitespace().collect();
    }
    let mut it = rest.into_iter();
    let nv = parse_count(file, lc, it.next(), "vertex")?;
    let nf = parse_count(file, lc, it.next(), "face")?;
    if nv > u32::MAX as usize / 2 {
        return Err(MeshError::parse(
            file,
            Location::Line(lc),
            format!("vertex count {nv} exceeds what this reader supports"),
        ));
    }
    // Never allocate from the header alone: a vertex line takes at least 6 bytes.
    let cap = bytes.len() / 6;
    let mut vertices = Vec::with_capacity(nv.min(cap));
    for k in 0..nv {
        let (l, s) = lines
            .next_line(file)?
            .ok_or_else(|| truncated(file, &lines, lc, (nv, nf), k, false))?;
        let mut t = s.split_ascii_whitespace();
        let mut p = [0.0f64; 3];
        for (c, slot) in p.iter_mut().enumerate() {
            let tok = t.next().ok_or_else(|| {
                MeshError::parse(
                    file,
                    Location::Line(l),
                    format!("vertex {k} has {c} coordinates, expected 3"),
                )
            })?;
            let x: f64 = tok.parse().map_err(|_| {
                MeshError::parse(
                    file,
                    Location::Line(l),
                    format!("vertex {k}: '{}' is not a number", truncate(tok)),
                )
            })?;
            if !x.is_finite() {
                return Err(MeshError::parse(
                    file,
                    Location::Line(l),
                    format!("vertex {k}: coordinate '{}' is not finite", truncate(tok)),
                ));
            }
            *slot = x;
        }
        vertices.push(p);
    }
    let mut triangles = Vec::with_capacity(nf.min(cap));
    let mut source_face = Vec::with_capacity(nf.min(cap));
    let mut poly: Vec<u32> = Vec::with_capacity(8);
    for k in 0..nf {
        let (l, s) = lines
            .next_line(file)?
            .ok_or_else(|| truncated(file, &lines, lc, (nv, nf), k, true))?;
        let mut t = s.split_ascii_whitespace();
        let ntok = t.next().unwrap_or("");
        let n: usize = ntok.parse().map_err(|_| {
            MeshError::parse(
                file,
                Location::Line(l),
                format!(
                    "face {k}: vertex count '{}' is not a non-negative integer",
                    truncate(ntok)
                ),
            )
        })?;
        if n < 3 {
            return Err(MeshError::parse(
                file,
                Location::Line(l),
                format!("face {k} has {n} vertices, at least 3 needed"),
            ));
        }
        poly.clear();
        for c in 0..n {
            let tok = t.next().ok_or_else(|| {
                MeshError::parse(
                    file,
                    Location::Line(l),
                    format!("face {k} lists {c} of its {n} vertex indices"),
                )
            })?;
            let idx: i64 = tok.parse().map_err(|_| {
                MeshError::parse(
                    file,
                    Location::Line(l),
                    format!("face {k}: index '{}' is not an integer", truncate(tok)),
                )
            })?;
            if idx < 0 || idx as usize >= nv {
                return Err(MeshError::parse(
                    file,
                    Location::Line(l),
                    format!("face {k}: vertex index {idx} out of range 0..{nv}"),
                ));
            }
            poly.push(idx as u32);
        }
        fan(&poly, k as u32, &mut triangles, &mut source_face);
    }
    Ok(Mesh {
        vertices,
        triangles,
        source_face,
        n_input_faces: nf,
    })
}

/// The error for a file that ends after `got` of the `nv` vertices (`faces == false`) or
/// `nf` faces promised by the counts on line `lc`; located at the file's last line.
fn truncated(
    file: &str,
    lines: &Lines<'_>,
    lc: usize,
    (nv, nf): (usize, usize),
    got: usize,
    faces: bool,
) -> MeshError {
    let (expected, one, many) = if faces {
        (nf, "face", "faces")
    } else {
        (nv, "vertex", "vertices")
    };
    let after = if got == 0 {
        format!("before the first {one}")
    } else {
        format!("after {}", count(got, one, many))
    };
    MeshError::parse(
        file,
        Location::Line(lines.line.max(lc)),
        format!(
            "truncated: the counts on line {lc} promise {} and {}, expected {} but the file \
             ends {after}",
            count(nv, "vertex", "vertices"),
            count(nf, "face", "faces"),
            count(expected, one, many),
        ),
    )
}

/// `n` with the singular or plural noun.
fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Fan-triangulates polygon `poly` (input face `face`) into `tris`/`src`.
pub(crate) fn fan(poly: &[u32], face: u32, tris: &mut Vec<[u32; 3]>, src: &mut Vec<u32>) {
    for i in 1..poly.len().saturating_sub(1) {
        tris.push([poly[0], poly[i], poly[i + 1]]);
        src.push(face);
    }
}

pub(crate) fn truncate(s: &str) -> String {
    if s.len() > 24 {
        let mut e = 24;
        while !s.is_char_boundary(e) {
            e -= 1;
        }
        format!("{}...", &s[..e])
    } else {
        s.to_string()
    }
}

/// Serialises a mesh as OFF text (triangles; full round-trip precision).
pub fn to_string(mesh: &Mesh) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(mesh.n_vertices() * 40 + mesh.n_triangles() * 20);
    let _ = writeln!(s, "OFF\n{} {} 0", mesh.n_vertices(), mesh.n_triangles());
    for v in &mesh.vertices {
        let _ = writeln!(s, "{} {} {}", v[0], v[1], v[2]);
    }
    for t in &mesh.triangles {
        let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(s: &str) -> String {
        parse("t.off", s.as_bytes()).unwrap_err().to_string()
    }

    #[test]
    fn parses_comments_crlf_polygons() {
        let s = "# hi\r\nOFF\r\n\r\n4 1 0 # counts\r\n0 0 0\r\n1 0 0\r\n1 1 0\r\n0 1 0\r\n4 0 1 2 3\r\n";
        let m = parse("t.off", s.as_bytes()).unwrap();
        assert_eq!(m.n_vertices(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.source_face, vec![0, 0]);
        assert_eq!(m.n_input_faces, 1);
    }

    #[test]
    fn counts_on_header_line_and_round_trip() {
        let s = "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
        let m = parse("t.off", s.as_bytes()).unwrap();
        let back = parse("t.off", to_string(&m).as_bytes()).unwrap();
        assert_eq!(m, back);
    }

    #[test]
    fn every_malformation_is_a_named_error() {
        assert!(err("").contains("t.off: file is empty"));
        assert!(err("# only\n\n").contains("no content"));
        assert!(err("PLY\n3 1 0\n").contains("line 1: expected 'OFF'"));
        assert!(err("OFF\n3 x 0\n").contains("line 2: face count 'x'"));
        assert!(err("OFF\n3 1 0\n0 0 0\n1 0 0\n")
            .contains("line 4: truncated: the counts on line 2 promise 3 vertices and 1 face, expected 3 vertices but the file ends after 2 vertices"));
        assert!(err("OFF\n3 1 0\n0 0 0\n1 a 0\n0 1 0\n3 0 1 2\n")
            .contains("line 4: vertex 1: 'a' is not a number"));
        assert!(err("OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n").contains("not finite"));
        assert!(err("OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n").contains("not finite"));
        assert!(err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")
            .contains("line 6: face 0: vertex index 3 out of range"));
        assert!(
            err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n").contains("index -1 out of range")
        );
        assert!(err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n").contains("face 0 has 2 vertices"));
        assert!(err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n").contains("lists 2 of its 3"));
        assert!(err("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
            .contains("line 6: truncated: the counts on line 2 promise 3 vertices and 2 faces, expected 2 faces but the file ends after 1 face"));
        assert!(err("OFF\n1\n").contains("missing face count"));
        let bin = parse("t.off", b"OFF\n0 1 0 0\n\x00\x01\x02\x03\xff\n")
            .unwrap_err()
            .to_string();
        assert!(bin.contains("line 3: not valid text"), "{bin}");
    }

    #[test]
    fn one_line_files_say_what_is_missing() {
        // counts on the header line and nothing else: not "after 0 vertices"
        assert_eq!(
            err("OFF 3 1 0"),
            "t.off: line 1: truncated: the counts on line 1 promise 3 vertices and 1 face, \
             expected 3 vertices but the file ends before the first vertex"
        );
        assert_eq!(
            err("OFF 3 1 0\n# nothing else\n"),
            "t.off: line 2: truncated: the counts on line 1 promise 3 vertices and 1 face, \
             expected 3 vertices but the file ends before the first vertex"
        );
        // only the magic
        assert_eq!(
            err("OFF\n"),
            "t.off: line 1: truncated: file ends after the 'OFF' header, before the vertex/face counts"
        );
        assert_eq!(
            err("COFF"),
            "t.off: line 1: truncated: file ends after the 'COFF' header, before the vertex/face counts"
        );
        // vertices complete, no face at all
        assert!(err("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n").ends_with(
            "line 5: truncated: the counts on line 2 promise 3 vertices and 1 face, \
             expected 1 face but the file ends before the first face"
        ));
        // the path is named exactly as given, not its stem
        let e = parse("../data/My Mesh.OFF", b"OFF\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("../data/My Mesh.OFF: line 1: "), "{e}");
    }

    #[test]
    fn huge_counts_do_not_allocate() {
        // claims four billion faces and 2 billion vertices; must fail fast, not allocate
        let e = err("OFF\n2000000000 4000000000 0\n0 0 0\n");
        assert!(e.contains("truncated"), "{e}");
        let e = err("OFF\n99999999999999999999 1 0\n");
        assert!(e.contains("vertex count"), "{e}");
    }
}
