//! Channel data `u*` (d channels of n values) as validated row-major points.

use crate::Error;

/// `n` points of dimension `d`, row-major: point `i` is `data[i*d..(i+1)*d]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Points {
    /// Number of points (vertices).
    pub n: usize,
    /// Dimension (channels).
    pub d: usize,
    /// Row-major coordinates, length `n * d`.
    pub data: Vec<f64>,
}

impl Points {
    /// Transposes `channels` (d channels, each of length n) into points, checking them.
    ///
    /// # Errors
    /// [`Error::Empty`] for no channel or n = 0; [`Error::LengthMismatch`] for channels of
    /// different lengths; [`Error::NonFinite`] naming the first NaN or infinity.
    pub fn from_channels(channels: &[Vec<f64>]) -> Result<Self, Error> {
        let d = channels.len();
        let n = channels.first().map_or(0, Vec::len);
        check_channels(channels, n)?;
        if n == 0 {
            return Err(Error::Empty("channels have no values".into()));
        }
        let mut data = vec![0.0; n * d];
        for (c, ch) in channels.iter().enumerate() {
            for (i, &x) in ch.iter().enumerate() {
                data[i * d + c] = x;
            }
        }
        Ok(Points { n, d, data })
    }

    /// Point `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.d..(i + 1) * self.d]
    }

    /// Number of distinct points (exact equality of all coordinates). O(n d log n).
    pub fn distinct_count(&self) -> usize {
        let mut idx: Vec<usize> = (0..self.n).collect();
        let cmp = |a: &usize, b: &usize| {
            let (ra, rb) = (self.row(*a), self.row(*b));
            ra.iter()
                .zip(rb)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        };
        idx.sort_unstable_by(cmp);
        1 + idx
            .windows(2)
            .filter(|w| self.row(w[0]) != self.row(w[1]))
            .count()
    }

    /// Whether there are at least `k` distinct points, telling points apart by `==` on
    /// every coordinate (so `-0.0 == 0.0`). Such classes are never more than
    /// [`Points::distinct_count`] finds, so `true` implies `distinct_count() >= k`.
    /// Hashes the points in order and stops at the `k`-th new one: O(d) per point
    /// hashed, O(n d) at worst (fewer than k distinct).
    pub fn has_distinct(&self, k: usize) -> bool {
        use std::collections::HashSet;
        if k <= 1 {
            return k == 0 || self.n > 0;
        }
        let mut seen: HashSet<Box<[u64]>> = HashSet::with_capacity(k);
        let mut key = vec![0u64; self.d];
        for i in 0..self.n {
            // `x + 0.0` turns -0.0 into 0.0: equal bits exactly for `==`-equal finite values
            for (b, &x) in key.iter_mut().zip(self.row(i)) {
                *b = (x + 0.0).to_bits();
            }
            if !seen.contains(&key[..]) {
                seen.insert(key.clone().into_boxed_slice());
                if seen.len() >= k {
                    return true;
                }
            }
        }
        false
    }
}

/// Checks channel data: at least one channel, each of length `n`, every value finite.
///
/// # Errors
/// [`Error::Empty`] for no channel; [`Error::LengthMismatch`] naming the first channel of
/// another length; [`Error::NonFinite`] naming the first NaN or infinity.
pub fn check_channels(channels: &[Vec<f64>], n: usize) -> Result<(), Error> {
    if channels.is_empty() {
        return Err(Error::Empty("no channels".into()));
    }
    for (c, ch) in channels.iter().enumerate() {
        if ch.len() != n {
            return Err(Error::LengthMismatch {
                what: format!("channel {c}"),
                got: ch.len(),
                expected: n,
            });
        }
        if let Some(v) = ch.iter().position(|x| !x.is_finite()) {
            return Err(Error::NonFinite {
                channel: c,
                vertex: v,
            });
        }
    }
    Ok(())
}

/// Checks that every centroid has `d` coordinates.
///
/// # Errors
/// [`Error::LengthMismatch`] naming the first centroid of another length.
pub fn check_centroids(centroids: &[Vec<f64>], d: usize) -> Result<(), Error> {
    match centroids.iter().position(|c| c.len() != d) {
        Some(j) => Err(Error::LengthMismatch {
            what: format!("centroid {j}"),
            got: centroids[j].len(),
            expected: d,
        }),
        None => Ok(()),
    }
}

/// Squared Euclidean distance `sum_c (a_c - b_c)^2`.
#[inline]
pub fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Index of the nearest of `centroids` (row-major, `k x d`) to `p` and the squared
/// distance; ties go to the lowest index.
#[inline]
pub fn nearest(p: &[f64], centroids: &[f64], d: usize) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (j, c) in centroids.chunks_exact(d).enumerate() {
        let e = dist2(p, c);
        if e < best.1 {
            best = (j, e);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transpose_validate_and_count() {
        let p = Points::from_channels(&[vec![1.0, 2.0, 1.0], vec![0.0, 5.0, 0.0]]).unwrap();
        assert_eq!((p.n, p.d), (3, 2));
        assert_eq!(p.row(1), &[2.0, 5.0]);
        assert_eq!(p.distinct_count(), 2);
        let (j, e) = nearest(&[1.9, 5.0], &p.data, 2);
        assert_eq!(j, 1);
        assert!((e - 0.01).abs() < 1e-12);
        // ties go to the lowest index: point (1, 0) appears as centroids 0 and 2
        assert_eq!(
            nearest(&[1.0, 0.0], &[1.0, 0.0, 2.0, 5.0, 1.0, 0.0], 2).0,
            0
        );
        assert!(matches!(
            Points::from_channels(&[vec![1.0], vec![]]),
            Err(Error::LengthMismatch { .. })
        ));
        assert_eq!(
            Points::from_channels(&[vec![1.0, f64::NAN]])
                .unwrap_err()
                .to_string(),
            "channel 0 has a non-finite value at vertex 1"
        );
        assert!(matches!(Points::from_channels(&[]), Err(Error::Empty(_))));
    }
}
