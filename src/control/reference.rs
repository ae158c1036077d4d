//! Test support: a computed matrix against a reference solution (scipy,
//! a textbook, the paper), entry by entry, each within `tol · (1 + |want|)`:
//! relative for large entries and absolute near zero, where a relative
//! test would demand the impossible of an entry that should vanish.

use nalgebra::DMatrix;

/// Panics with the first entry of `got` that is not within `tol` of
/// `want`, naming `source` (where the reference comes from).
pub(crate) fn assert_matches<const R: usize, const C: usize>(
    got: &DMatrix<f64>,
    want: &[[f64; C]; R],
    tol: f64,
    source: &str,
) {
    assert_eq!(got.shape(), (R, C), "shape against {source}");
    for (i, row) in want.iter().enumerate() {
        for (j, &w) in row.iter().enumerate() {
            assert!(
                (got[(i, j)] - w).abs() <= tol * (1.0 + w.abs()),
                "[{i}][{j}] = {} vs {source} {w}",
                got[(i, j)]
            );
        }
    }
}
