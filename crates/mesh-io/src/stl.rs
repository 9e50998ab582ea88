//! STL reader (binary and ASCII) with exact-coordinate vertex welding.
//!
//! STL stores every facet with its own three corners, so a shared vertex is repeated once
//! per incident facet. The reader welds corners whose coordinates are **bit-identical as
//! 32-bit floats** (STL's own precision; `-0.0` and `+0.0` count as equal) into one vertex,
//! numbered in order of first appearance, and widens them to `f64` exactly. No tolerance is
//! applied: corners that differ in the last bit stay distinct, as they do in the file, so
//! welding never merges geometry the file keeps apart. ASCII coordinates are rounded to
//! `f32` before welding, so an ASCII file and the binary file written from it weld to the
//! same mesh.
//!
//! Every facet is one input face ([`Mesh::source_face`] is the facet index). Facet normals
//! and the binary attribute word are ignored (normals are recomputed from the geometry).
//! Degenerate facets (two corners welded together, zero area) are kept, like every other
//! reader keeps them; [`crate::report`] counts them.
//!
//! Format detection: a file of exactly `84 + 50 * count` bytes, where `count` is the
//! little-endian `u32` at byte 80, is binary even if its 80-byte header starts with
//! `solid` (many CAD exporters write that). Otherwise a file starting with `solid` is ASCII
//! and anything else is binary. Bytes after the declared binary facets are ignored.
//!
//! ASCII grammar (keywords case-insensitive, one statement per line, blank lines allowed,
//! several `solid ... endsolid` blocks allowed):
//! `solid [name]`, then per facet `facet normal nx ny nz`, `outer loop`, three
//! `vertex x y z`, `endloop`, `endfacet`, and finally `endsolid [name]`.
//! Normals must be numbers but may be non-finite (exporters write `nan` normals for
//! degenerate facets; they are ignored); vertex coordinates must be finite.

use crate::error::{Location, MeshError};
use crate::Mesh;
use std::collections::HashMap;

/// Bytes in a binary STL header (80 free bytes + `u32` facet count).
const HEADER: usize = 84;
/// Bytes per binary facet: normal and three corners (12 `f32`) + `u16` attribute.
const FACET: usize = 50;

/// Parses STL `bytes` (binary or ASCII, detected as described in the module doc); `file`
/// names the source in errors.
///
/// # Errors
/// [`MeshError`] naming the file, for: an empty file; a binary file shorter than its
/// 84-byte header or shorter than `84 + 50 * count` bytes (checked before anything is
/// allocated); a non-finite vertex coordinate (with its byte offset or line); an ASCII
/// keyword, number or line structure that does not match the grammar (with its line); an
/// ASCII file that ends inside a solid; a file with no facets; more than `u32::MAX` corners.
pub fn parse(file: &str, bytes: &[u8]) -> Result<Mesh, MeshError> {
    if bytes.is_empty() {
        return Err(MeshError::invalid(file, "file is empty"));
    }
    let binary_size_matches = bytes.len() >= HEADER
        && (binary_count(bytes) as u64) * FACET as u64 + HEADER as u64 == bytes.len() as u64;
    let facets = if !binary_size_matches && starts_with_solid(bytes) {
        parse_ascii(file, bytes)?
    } else {
        parse_binary(file, bytes)?
    };
    if facets.is_empty() {
        return Err(MeshError::invalid(file, "STL file has no facets"));
    }
    weld(file, &facets)
}

/// The facet count stored at bytes 80..84 (caller checks `bytes.len() >= 84`).
fn binary_count(bytes: &[u8]) -> u32 {
    u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]])
}

fn starts_with_solid(bytes: &[u8]) -> bool {
    let b = bytes.trim_ascii_start();
    b.len() >= 5
        && b[..5].eq_ignore_ascii_case(b"solid")
        && b.get(5).is_none_or(|c| c.is_ascii_whitespace())
}

/// Corners of every facet, in file order, as `f32` (STL's precision).
type Facet = [[f32; 3]; 3];

fn parse_binary(file: &str, bytes: &[u8]) -> Result<Vec<Facet>, MeshError> {
    if bytes.len() < HEADER {
        return Err(MeshError::invalid(
            file,
            format!(
                "not an STL file: {} bytes is shorter than a binary STL header (84 bytes) and \
                 the file does not start with 'solid'",
                bytes.len()
            ),
        ));
    }
    let count = binary_count(bytes) as usize;
    let need = (count as u64) * FACET as u64 + HEADER as u64;
    if need > bytes.len() as u64 {
        return Err(MeshError::invalid(
            file,
            format!(
                "truncated binary STL: header declares {count} facets ({need} bytes) but the \
                 file has {} bytes",
                bytes.len()
            ),
        ));
    }
    // `count` is now proven by the file size, so reserving for it is safe.
    let mut facets = Vec::with_capacity(count);
    for (t, rec) in bytes[HEADER..].chunks_exact(FACET).take(count).enumerate() {
        let at = HEADER + t * FACET;
        let mut f = [[0f32; 3]; 3];
        for (c, corner) in f.iter_mut().enumerate() {
            for (k, x) in corner.iter_mut().enumerate() {
                let o = 12 + 12 * c + 4 * k;
                let v = f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]);
                if !v.is_finite() {
                    return Err(MeshError::parse(
                        file,
                        Location::Byte(at + o),
                        format!("facet {t}: corner {c} has a non-finite coordinate ({v})"),
                    ));
                }
                *x = v;
            }
        }
        facets.push(f);
    }
    Ok(facets)
}

/// What the ASCII parser expects next.
#[derive(Clone, Copy, PartialEq)]
enum Want {
    Solid,
    FacetOrEnd,
    OuterLoop,
    Vertex(usize),
    EndLoop,
    EndFacet,
    SolidOrEof,
}

impl Want {
    fn describe(self) -> &'static str {
        match self {
            Want::Solid => "'solid'",
            Want::FacetOrEnd => "'facet normal' or 'endsolid'",
            Want::OuterLoop => "'outer loop'",
            Want::Vertex(_) => "'vertex x y z'",
            Want::EndLoop => "'endloop'",
            Want::EndFacet => "'endfacet'",
            Want::SolidOrEof => "'solid' or the end of the file",
        }
    }
}

fn parse_ascii(file: &str, bytes: &[u8]) -> Result<Vec<Facet>, MeshError> {
    let err = |line: usize, what: String| MeshError::parse(file, Location::Line(line), what);
    // Every facet takes at least 7 lines of at least 6 bytes, so this never over-reserves
    // by more than the file's size.
    let mut facets = Vec::with_capacity(bytes.len() / 64);
    let mut want = Want::Solid;
    let mut cur: Facet = [[0.0; 3]; 3];
    let mut last_line = 0;
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = i + 1;
        let text = std::str::from_utf8(raw).map_err(|_| {
            err(
                line,
                "not valid text (a binary STL must be exactly 84 + 50 x facet count bytes)".into(),
            )
        })?;
        let mut toks = text.split_ascii_whitespace();
        let Some(key) = toks.next() else { continue };
        last_line = line;
        let key = key.to_ascii_lowercase();
        let unexpected = || {
            err(
                line,
                format!(
                    "expected {}, found '{}'",
                    want.describe(),
                    crate::off::truncate(text.trim())
                ),
            )
        };
        want = match (want, key.as_str()) {
            (Want::Solid | Want::SolidOrEof, "solid") => Want::FacetOrEnd,
            (Want::FacetOrEnd, "endsolid") => Want::SolidOrEof,
            (Want::FacetOrEnd, "facet") => {
                if !toks
                    .next()
                    .is_some_and(|t| t.eq_ignore_ascii_case("normal"))
                {
                    return Err(err(line, "expected 'normal' after 'facet'".into()));
                }
                // Normals are ignored but must be three numbers.
                numbers(&mut toks, false).map_err(|w| err(line, format!("facet normal: {w}")))?;
                Want::OuterLoop
            }
            (Want::OuterLoop, "outer") => {
                if !toks.next().is_some_and(|t| t.eq_ignore_ascii_case("loop"))
                    || toks.next().is_some()
                {
                    return Err(unexpected());
                }
                Want::Vertex(0)
            }
            (Want::Vertex(c), "vertex") => {
                cur[c] = numbers(&mut toks, true)
                    .map_err(|w| err(line, format!("facet {} vertex {c}: {w}", facets.len())))?;
                if c == 2 {
                    Want::EndLoop
                } else {
                    Want::Vertex(c + 1)
                }
            }
            (Want::EndLoop, "endloop") if toks.next().is_none() => Want::EndFacet,
            (Want::EndFacet, "endfacet") if toks.next().is_none() => {
                facets.push(cur);
                Want::FacetOrEnd
            }
            _ => return Err(unexpected()),
        };
    }
    if want != Want::SolidOrEof {
        return Err(err(
            last_line.max(1),
            format!("file ends where {} was expected", want.describe()),
        ));
    }
    Ok(facets)
}

/// Reads exactly three `f32` numbers from `toks`; `finite` rejects NaN and infinities.
fn numbers<'a>(toks: &mut impl Iterator<Item = &'a str>, finite: bool) -> Result<[f32; 3], String> {
    let mut out = [0f32; 3];
    for x in &mut out {
        let t = toks.next().ok_or("expected three numbers")?;
        let v: f32 = t
            .parse()
            .map_err(|_| format!("'{}' is not a number", crate::off::truncate(t)))?;
        if finite && !v.is_finite() {
            return Err(format!(
                "coordinate '{}' is not finite",
                crate::off::truncate(t)
            ));
        }
        *x = v;
    }
    if let Some(t) = toks.next() {
        return Err(format!(
            "unexpected '{}' after three numbers",
            crate::off::truncate(t)
        ));
    }
    Ok(out)
}

/// Welds bit-identical corners (with `-0.0 == +0.0`) into shared vertices.
fn weld(file: &str, facets: &[Facet]) -> Result<Mesh, MeshError> {
    if facets.len() > u32::MAX as usize / 3 {
        return Err(MeshError::invalid(
            file,
            format!(
                "{} facets is more than 32-bit vertex indices can address",
                facets.len()
            ),
        ));
    }
    let mut index: HashMap<[u32; 3], u32> = HashMap::with_capacity(facets.len());
    let mut vertices: Vec<[f64; 3]> = Vec::with_capacity(facets.len());
    let mut triangles = Vec::with_capacity(facets.len());
    for f in facets {
        let mut tri = [0u32; 3];
        for (c, p) in f.iter().enumerate() {
            // `+ 0.0` turns -0.0 into +0.0 and leaves every other finite value unchanged.
            let key = p.map(|x| (x + 0.0).to_bits());
            tri[c] = *index.entry(key).or_insert_with(|| {
                vertices.push(p.map(|x| (x + 0.0) as f64));
                (vertices.len() - 1) as u32
            });
        }
        triangles.push(tri);
    }
    let n = triangles.len();
    let mesh = Mesh {
        vertices,
        triangles,
        source_face: (0..n as u32).collect(),
        n_input_faces: n,
    };
    mesh.validate(file)?;
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit cube's 12 facets (two per side, outward winding).
    fn cube_facets() -> Vec<Facet> {
        let c = |i: usize| -> [f32; 3] {
            [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32]
        };
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut out = Vec::new();
        for q in quads {
            out.push([c(q[0]), c(q[1]), c(q[2])]);
            out.push([c(q[0]), c(q[2]), c(q[3])]);
        }
        out
    }

    fn binary(facets: &[Facet], header: &[u8]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend_from_slice(&(facets.len() as u32).to_le_bytes());
        for f in facets {
            b.extend_from_slice(&[0u8; 12]);
            for p in f {
                for x in p {
                    b.extend_from_slice(&x.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0, 0]);
        }
        b
    }

    fn ascii(facets: &[Facet]) -> String {
        let mut s = String::from("solid cube\n");
        for f in facets {
            s.push_str("  facet normal 0 0 0\n    outer loop\n");
            for p in f {
                s.push_str(&format!("      vertex {} {} {}\n", p[0], p[1], p[2]));
            }
            s.push_str("    endloop\n  endfacet\n");
        }
        s.push_str("endsolid cube\n");
        s
    }

    #[test]
    fn binary_and_ascii_cube_weld_to_the_same_closed_mesh() {
        let f = cube_facets();
        let b = parse("c.stl", &binary(&f, b"")).unwrap();
        let a = parse("c.stl", ascii(&f).as_bytes()).unwrap();
        // A closed cube: 8 corners, 12 triangles, every edge shared by exactly two.
        assert_eq!(b.n_vertices(), 8);
        assert_eq!(b.n_triangles(), 12);
        assert_eq!(a, b);
        assert_eq!(b.source_face, (0..12).collect::<Vec<u32>>());
        let mut edges = HashMap::new();
        for t in &b.triangles {
            for k in 0..3 {
                let (i, j) = (t[k], t[(k + 1) % 3]);
                *edges.entry((i.min(j), i.max(j))).or_insert(0) += 1;
            }
        }
        assert_eq!(edges.len(), 18);
        assert!(edges.values().all(|&n| n == 2));
    }

    #[test]
    fn binary_with_solid_header_is_read_as_binary() {
        let f = cube_facets();
        let m = parse("s.stl", &binary(&f, b"solid exported by CAD")).unwrap();
        assert_eq!((m.n_vertices(), m.n_triangles()), (8, 12));
    }

    #[test]
    fn negative_zero_welds_with_zero_but_nearby_values_do_not() {
        let f = vec![
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            [[-0.0, 0.0, -0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
            [
                [f32::from_bits(1.0f32.to_bits() + 1), 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
        ];
        let m = parse("z.stl", &binary(&f, b"")).unwrap();
        assert_eq!(m.triangles[1], [0, 2, 1]);
        assert_eq!(m.n_vertices(), 5);
        assert_eq!(m.vertices[0], [0.0, 0.0, 0.0]);
        assert!(m.vertices[0][0].is_sign_positive());
    }

    #[test]
    fn degenerate_facets_are_kept() {
        let p = [1.0f32, 2.0, 3.0];
        let f = vec![
            [p, p, p],
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        ];
        let m = parse("d.stl", &binary(&f, b"")).unwrap();
        assert_eq!(m.triangles, vec![[0, 0, 0], [1, 2, 3]]);
        assert_eq!(m.n_vertices(), 4);
        let a = parse("d.stl", ascii(&f).as_bytes()).unwrap();
        assert_eq!(a, m);
    }

    fn err(bytes: &[u8]) -> String {
        let e = parse("bad.stl", bytes).unwrap_err().to_string();
        assert!(e.starts_with("bad.stl: "), "{e}");
        assert!(!e.contains('\n'), "{e}");
        e
    }

    #[test]
    fn empty_short_and_truncated_binary_are_errors() {
        assert_eq!(err(b""), "bad.stl: file is empty");
        assert!(err(b"abc").contains("shorter than a binary STL header"));
        let mut b = binary(&cube_facets(), b"");
        b.truncate(b.len() - 1);
        let e = err(&b);
        assert!(
            e.contains("truncated binary STL: header declares 12 facets (684 bytes)"),
            "{e}"
        );
        // A count far larger than the file must fail before any allocation.
        let mut huge = vec![0u8; 84];
        huge[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = err(&huge);
        assert!(e.contains(&format!("declares {} facets", u32::MAX)), "{e}");
        assert!(err(&binary(&[], b"")).contains("no facets"));
    }

    #[test]
    fn nan_is_an_error_in_both_encodings() {
        let mut f = cube_facets();
        f[3][1][2] = f32::NAN;
        let e = err(&binary(&f, b""));
        // facet 3, corner 1, z: 84 + 3*50 + 12 + 12 + 8.
        assert!(e.contains("byte 266: facet 3: corner 1"), "{e}");
        let e = err(ascii(&f).as_bytes());
        assert!(e.contains("not finite"), "{e}");
        assert!(e.contains("line 26:"), "{e}");
        let e = err(b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 inf 0\n");
        assert!(
            e.contains("line 4: facet 0 vertex 0: coordinate 'inf' is not finite"),
            "{e}"
        );
    }

    #[test]
    fn nan_normals_are_ignored() {
        let s = "solid x\nfacet normal nan nan nan\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n\
                 vertex 0 1 0\nendloop\nendfacet\nendsolid x\n";
        assert_eq!(parse("n.stl", s.as_bytes()).unwrap().n_triangles(), 1);
    }

    #[test]
    fn bad_ascii_keywords_are_errors_with_their_line() {
        let good = ascii(&cube_facets()[..1]);
        let cases = [
            (
                "facet normal",
                "facet nromal",
                "line 2: expected 'normal' after 'facet'",
            ),
            ("outer loop", "outer lop", "line 3: expected 'outer loop'"),
            (
                "vertex 0 0 0",
                "vertex 0 0",
                "line 4: facet 0 vertex 0: expected three numbers",
            ),
            ("vertex 0 0 0", "vertex 0 0 x", "'x' is not a number"),
            (
                "endloop",
                "endlop",
                "line 7: expected 'endloop', found 'endlop'",
            ),
            ("endfacet", "end facet", "line 8: expected 'endfacet'"),
            (
                "endsolid",
                "endsolidx",
                "line 9: expected 'facet normal' or 'endsolid'",
            ),
        ];
        for (from, to, want) in cases {
            let bad = good.replacen(from, to, 1);
            assert_ne!(bad, good);
            let e = err(bad.as_bytes());
            assert!(e.contains(want), "{to}: {e}");
        }
        let cut = good.replace("endsolid cube\n", "");
        assert!(err(cut.as_bytes()).contains("file ends where 'facet normal' or 'endsolid'"));
        assert!(err(b"solid x\n").contains("line 1: file ends where"));
        assert!(err(b"solid x\nendsolid x\n").contains("no facets"));
        assert!(err(b"solid x\n\xff\xfe\n").contains("line 2: not valid text"));
    }

    #[test]
    fn uppercase_keywords_and_several_solids_are_accepted() {
        let f = cube_facets();
        let two = format!("{}{}", ascii(&f[..6]), ascii(&f[6..])).to_uppercase();
        let m = parse("u.stl", two.as_bytes()).unwrap();
        assert_eq!(m, parse("c.stl", &binary(&f, b"")).unwrap());
    }
}
