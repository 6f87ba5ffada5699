//! Figures over values that both the recorder (`summary.json`) and the analysis use.

/// The median of `v` (the mean of the two middle values for an even count); `None` if `v`
/// is empty. NaN sorts last (`f64::total_cmp`).
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 { s[n / 2] } else { (s[n / 2 - 1] + s[n / 2]) / 2.0 })
}

/// [`median`] of whole numbers.
pub fn median_u32(v: &[u32]) -> Option<f64> {
    median(&v.iter().map(|&x| f64::from(x)).collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_even_and_empty() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[]), None);
        assert_eq!(median_u32(&[7, 1]), Some(4.0));
        assert_eq!(median_u32(&[u32::MAX, u32::MAX]), Some(u32::MAX as f64));
    }
}
