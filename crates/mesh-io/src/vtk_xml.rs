//! The part of the VTK XML writers ([`crate::vtp`], [`crate::vtu`]) that does not depend on
//! the dataset type: the XML header, `DataArray` tags with their offsets, the checks on the
//! caller's arrays, and the `<AppendedData encoding="raw">` block.
//!
//! Layout: `<VTKFile type="T" version="1.0" byte_order="LittleEndian"
//! header_type="UInt64">`, `<T>`, one `<Piece>`, then every array's bytes in one
//! `<AppendedData encoding="raw">` block after a `_`. Each array there is a little-endian
//! `u64` byte count followed by its values, little-endian; a `DataArray`'s `offset` is the
//! byte position of its count, counted from just after the `_`, and the blocks follow one
//! another in the order of their tags, with nothing between them (meshio's reader walks
//! them in that order). There is no `compressor` attribute. `NumberOfComponents` is
//! written only when it is not 1 (VTK's default), so that meshio returns scalars as 1-D
//! arrays. Nothing is formatted as text except the XML header, so writing costs one copy
//! of the data.

use crate::error::MeshError;
use crate::vtp::{VtpArray, VtpValues};
use std::fmt::Write;

/// The values of one appended block, borrowed until [`Writer::finish`] copies them out.
#[derive(Clone, Copy)]
pub(crate) enum Block<'a> {
    /// A caller's array.
    Values(VtpValues<'a>),
    /// Point coordinates, `Float64` x 3.
    Points(&'a [[f64; 3]]),
    /// Triangle corners as `Int64`.
    Connectivity(&'a [[u32; 3]]),
    /// `Int64` end offsets `3, 6, .., 3 n` of `n` triangles.
    Offsets(usize),
    /// `UInt8` cell type `.1`, `.0` times.
    Types(usize, u8),
}

impl Block<'_> {
    fn type_name(&self) -> &'static str {
        match self {
            Block::Values(VtpValues::Float64 { .. }) | Block::Points(_) => "Float64",
            Block::Values(VtpValues::Int32(_)) => "Int32",
            Block::Connectivity(_) | Block::Offsets(_) => "Int64",
            Block::Types(..) => "UInt8",
        }
    }
    fn byte_len(&self) -> usize {
        match self {
            Block::Values(VtpValues::Float64 { values, .. }) => values.len() * 8,
            Block::Values(VtpValues::Int32(v)) => v.len() * 4,
            Block::Points(p) => p.len() * 24,
            Block::Connectivity(t) => t.len() * 24,
            Block::Offsets(n) => n * 8,
            Block::Types(n, _) => *n,
        }
    }
    fn append(&self, out: &mut Vec<u8>) {
        match self {
            Block::Values(VtpValues::Float64 { values, .. }) => {
                for x in *values {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
            Block::Values(VtpValues::Int32(v)) => {
                for x in *v {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
            Block::Points(p) => {
                for x in p.iter().flatten() {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
            Block::Connectivity(t) => {
                for &i in t.iter().flatten() {
                    out.extend_from_slice(&i64::from(i).to_le_bytes());
                }
            }
            Block::Offsets(n) => {
                for k in 1..=*n as i64 {
                    out.extend_from_slice(&(3 * k).to_le_bytes());
                }
            }
            Block::Types(n, t) => out.resize(out.len() + n, *t),
        }
    }
}

impl VtpValues<'_> {
    fn components(&self) -> usize {
        match self {
            VtpValues::Float64 { components, .. } => *components,
            VtpValues::Int32(_) => 1,
        }
    }
    fn len(&self) -> usize {
        match self {
            VtpValues::Float64 { values, .. } => values.len(),
            VtpValues::Int32(v) => v.len(),
        }
    }
}

fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if c.is_control() => o.push('_'),
            c => o.push(c),
        }
    }
    o
}

/// Checks that every point array has `n_points` tuples and every cell array `n_cells`, a
/// non-empty name and at least one component; `writer` names the caller in the error
/// (`<vtp writer>`, `<vtu writer>`).
pub(crate) fn check(
    writer: &str,
    point_data: &[VtpArray],
    n_points: usize,
    cell_data: &[VtpArray],
    n_cells: usize,
) -> Result<(), MeshError> {
    for (arrays, n, what) in [
        (point_data, n_points, "point"),
        (cell_data, n_cells, "cell"),
    ] {
        for a in arrays {
            let c = a.values.components();
            if a.name.is_empty() || c == 0 || a.values.len() != n * c {
                return Err(MeshError::invalid(
                    writer,
                    format!(
                        "{what} array '{}' has {} values with {c} components; {n} tuples \
                         and a non-empty name are needed",
                        a.name,
                        a.values.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Builds one file: markup and `DataArray` tags first (offsets follow from the blocks'
/// sizes), then [`Writer::finish`] appends every block once.
pub(crate) struct Writer<'a> {
    dataset: &'static str,
    head: String,
    offset: usize,
    blocks: Vec<Block<'a>>,
}

impl<'a> Writer<'a> {
    /// Starts a file of dataset type `dataset` (`PolyData`, `UnstructuredGrid`) whose
    /// `<Piece>` has the attributes `piece` (e.g. `NumberOfPoints="4" NumberOfCells="2"`).
    pub(crate) fn new(dataset: &'static str, piece: &str) -> Self {
        let mut head = String::with_capacity(1024);
        let _ = write!(
            head,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"{dataset}\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <{dataset}>\n    \
             <Piece {piece}>\n"
        );
        Writer {
            dataset,
            head,
            offset: 0,
            blocks: Vec::new(),
        }
    }

    /// Opens (`open`) or closes a `<Piece>` child such as `Points` or `Cells`.
    pub(crate) fn section(&mut self, name: &str, open: bool) {
        let slash = if open { "" } else { "/" };
        let _ = writeln!(self.head, "      <{slash}{name}>");
    }

    /// A `DataArray` tag named `name` with `components` per tuple, whose values are `block`.
    pub(crate) fn array(&mut self, name: &str, components: usize, block: Block<'a>) {
        let comps = if components == 1 {
            String::new()
        } else {
            format!(" NumberOfComponents=\"{components}\"")
        };
        let _ = writeln!(
            self.head,
            "        <DataArray type=\"{}\" Name=\"{}\"{comps} format=\"appended\" \
             offset=\"{}\"/>",
            block.type_name(),
            escape(name),
            self.offset
        );
        self.offset += 8 + block.byte_len();
        self.blocks.push(block);
    }

    /// The caller's arrays as the section `PointData` or `CellData` (checked by [`check`]).
    pub(crate) fn arrays(&mut self, section: &str, arrays: &[VtpArray<'a>]) {
        self.section(section, true);
        for a in arrays {
            self.array(a.name, a.values.components(), Block::Values(a.values));
        }
        self.section(section, false);
    }

    /// Closes the piece and appends every block, in tag order.
    pub(crate) fn finish(mut self) -> Vec<u8> {
        let _ = write!(
            self.head,
            "    </Piece>\n  </{}>\n  <AppendedData encoding=\"raw\">\n   _",
            self.dataset
        );
        let mut out = self.head.into_bytes();
        out.reserve(self.offset + 32);
        for b in &self.blocks {
            out.extend_from_slice(&(b.byte_len() as u64).to_le_bytes());
            b.append(&mut out);
        }
        out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        out
    }
}

/// A reader of exactly the layout [`Writer`] writes, independent of its code, for the
/// writers' tests.
#[cfg(test)]
pub(crate) mod test_reader {
    use crate::Mesh;
    use std::collections::HashMap;

    /// Two triangles of a non-planar quad: the test mesh of both VTK XML writers.
    pub(crate) fn quad() -> Mesh {
        Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.5, 0.0, 0.0],
                [1.5, 1.0, 0.1],
                [0.0, 1.0, -0.25],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap()
    }

    /// A decoded array: type, components and raw little-endian bytes.
    #[derive(Debug)]
    pub(crate) struct Decoded {
        pub(crate) ty: String,
        pub(crate) components: usize,
        pub(crate) bytes: Vec<u8>,
    }

    pub(crate) fn attr<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
        let k = format!(" {key}=\"");
        let s = tag.find(&k)? + k.len();
        Some(&tag[s..s + tag[s..].find('"')?])
    }

    /// Splits `b` into its XML head and its arrays, keyed `Section/Name` with `Section` the
    /// `<Piece>` child the tag sits in (`PointData/label`, `Cells/types`, ..): finds every
    /// `DataArray` tag,
    /// follows its offset into the appended block, and checks that the blocks tile the
    /// appended data exactly, in tag order.
    pub(crate) fn decode(b: &[u8]) -> (String, HashMap<String, Decoded>) {
        let marker = b"<AppendedData encoding=\"raw\">\n   _";
        let start = b.windows(marker.len()).position(|w| w == marker).unwrap() + marker.len();
        let head = std::str::from_utf8(&b[..start]).unwrap().to_string();
        let tail = b"\n  </AppendedData>\n</VTKFile>\n";
        assert!(b.ends_with(tail));
        let data = &b[start..b.len() - tail.len()];
        let mut out = HashMap::new();
        let mut at = 0;
        let mut section = String::new();
        for line in head.lines() {
            let line = line.trim();
            if let Some(tag) = line.strip_prefix("<DataArray ") {
                let tag = &format!(" {}", tag.strip_suffix("/>").unwrap());
                let off: usize = attr(tag, "offset").unwrap().parse().unwrap();
                assert_eq!(off, at, "blocks follow their tags without gaps");
                let n = u64::from_le_bytes(data[off..off + 8].try_into().unwrap()) as usize;
                at = off + 8 + n;
                let components = attr(tag, "NumberOfComponents").map_or(1, |c| {
                    assert_ne!(c, "1", "NumberOfComponents=1 is left to the default");
                    c.parse().unwrap()
                });
                let old = out.insert(
                    format!("{section}/{}", attr(tag, "Name").unwrap()),
                    Decoded {
                        ty: attr(tag, "type").unwrap().to_string(),
                        components,
                        bytes: data[off + 8..at].to_vec(),
                    },
                );
                assert!(old.is_none(), "duplicate name in {tag}");
            } else if let Some(name) = line.strip_prefix('<').and_then(|l| l.strip_suffix('>')) {
                if !name.starts_with(['/', '?']) && !name.contains(' ') {
                    section = name.to_string();
                }
            }
        }
        assert_eq!(at, data.len());
        (head, out)
    }

    pub(crate) fn f64s(b: &[u8]) -> Vec<f64> {
        b.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    pub(crate) fn i64s(b: &[u8]) -> Vec<i64> {
        b.chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    pub(crate) fn i32s(b: &[u8]) -> Vec<i32> {
        b.chunks_exact(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
}
