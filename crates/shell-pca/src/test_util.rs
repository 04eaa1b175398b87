//! Helpers shared by the unit tests of several modules.

/// `max_i |a_i − b_i|` over the common length of `a` and `b` (0 for none).
pub(crate) fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
