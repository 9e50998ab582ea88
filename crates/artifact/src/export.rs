//! Plain-array export for numpy and spreadsheets: `.npy` (format 1.0) and `.csv`, plus
//! Matrix Market for sparse matrices.

use crate::Sparse;

/// A dense array to export: `rows x cols`, row-major.
pub enum Array<'a> {
    /// Floating point values.
    F64 {
        rows: usize,
        cols: usize,
        data: Vec<f64>,
    },
    /// Unsigned integer values (labels).
    U32 { rows: usize, data: &'a [u32] },
}

/// Interleaves channel-major channels (each length n) into a row-major n x d array.
pub fn rows_from_channels(channels: &[&[f64]]) -> Array<'static> {
    let n = channels.first().map_or(0, |c| c.len());
    let d = channels.len();
    let mut data = Vec::with_capacity(n * d);
    for i in 0..n {
        for c in channels {
            data.push(c[i]);
        }
    }
    Array::F64 {
        rows: n,
        cols: d,
        data,
    }
}

/// Encodes as `.npy` version 1.0 (little endian; `<f8` of shape (rows, cols) — or (rows,)
/// when cols is 1 — or `<u4` of shape (rows,)).
pub fn to_npy(a: &Array) -> Vec<u8> {
    let (descr, shape) = match a {
        Array::F64 { rows, cols: 1, .. } => ("<f8", format!("({rows},)")),
        Array::F64 { rows, cols, .. } => ("<f8", format!("({rows}, {cols})")),
        Array::U32 { rows, .. } => ("<u4", format!("({rows},)")),
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    // pad so that 10 + header length is a multiple of 64, ending in '\n'
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::new();
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    match a {
        Array::F64 { data, .. } => data
            .iter()
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        Array::U32 { data, .. } => data
            .iter()
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
    }
    out
}

/// Encodes as CSV: one row per line, comma-separated, with an optional header line.
pub fn to_csv(a: &Array, names: Option<&[String]>) -> String {
    let mut s = String::new();
    if let Some(n) = names {
        s.push_str(&n.join(","));
        s.push('\n');
    }
    match a {
        Array::F64 { cols, data, .. } => {
            for row in data.chunks((*cols).max(1)) {
                let r: Vec<String> = row.iter().map(|x| format!("{x:e}")).collect();
                s.push_str(&r.join(","));
                s.push('\n');
            }
        }
        Array::U32 { data, .. } => data.iter().for_each(|x| {
            s.push_str(&x.to_string());
            s.push('\n');
        }),
    }
    s
}

/// Encodes a sparse matrix as Matrix Market `coordinate real general` (1-based).
pub fn to_matrix_market(m: &Sparse) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(m.vals.len() * 32);
    let _ = writeln!(
        s,
        "%%MatrixMarket matrix coordinate real general\n{} {} {}",
        m.n,
        m.n,
        m.vals.len()
    );
    for r in 0..m.n {
        for k in m.offsets[r]..m.offsets[r + 1] {
            let _ = writeln!(s, "{} {} {:e}", r + 1, m.cols[k] + 1, m.vals[k]);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_aligned_and_data_follows() {
        let a = rows_from_channels(&[&[1.0, 2.0], &[3.0, 4.0]]);
        let b = to_npy(&a);
        let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        let h = std::str::from_utf8(&b[10..10 + hl]).unwrap();
        assert!(h.contains("'shape': (2, 2)"));
        let vals: Vec<f64> = b[10 + hl..]
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(vals, vec![1.0, 3.0, 2.0, 4.0]);
        assert_eq!(to_csv(&a, None), "1e0,3e0\n2e0,4e0\n");
    }

    #[test]
    fn matrix_market_is_one_based() {
        let m = Sparse {
            n: 2,
            offsets: vec![0, 1, 2],
            cols: vec![1, 0],
            vals: vec![-1.0, -1.0],
        };
        assert_eq!(
            to_matrix_market(&m),
            "%%MatrixMarket matrix coordinate real general\n2 2 2\n1 2 -1e0\n2 1 -1e0\n"
        );
    }
}
