//! Figures over the seeds of an experiment: median and range, curves of mean and spread.

/// Median, range and mean of some values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    pub n: usize,
    pub median: f64,
    pub min: f64,
    pub max: f64,
    pub mean: f64,
}

/// The spread of the finite values of `v`; None if there is none.
pub fn spread(v: &[f64]) -> Option<Spread> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let median = crate::stats::median(&s)?;
    Some(Spread { n, median, min: s[0], max: s[n - 1], mean: s.iter().sum::<f64>() / n as f64 })
}

/// Mean, smallest and largest value at each index over several equally long series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

/// The band of `series` (each one value per `x`); series shorter than `x` count where they
/// have a value.
pub fn band(x: &[f64], series: &[Vec<f64>]) -> Band {
    let mut b = Band::default();
    for (i, &xi) in x.iter().enumerate() {
        let vals: Vec<f64> = series.iter().filter_map(|s| s.get(i).copied()).collect();
        if let Some(s) = spread(&vals) {
            b.x.push(xi);
            b.mean.push(s.mean);
            b.min.push(s.min);
            b.max.push(s.max);
        }
    }
    b
}

/// The first index at which `v` reaches `level`.
pub fn first_reaching(v: &[f64], level: f64) -> Option<usize> {
    v.iter().position(|&x| x >= level)
}

/// A step count or a median of them: `105`, `42.5`.
pub fn steps(v: f64) -> String {
    format!("{v}")
}

/// A mean of steps: one decimal, none when whole (`24.3`, `16`).
pub fn mean_steps(v: f64) -> String {
    let s = format!("{v:.1}");
    s.strip_suffix(".0").map_or(s.clone(), str::to_string)
}

/// A fraction such as a coverage: three decimals.
pub fn frac(v: f64) -> String {
    format!("{v:.3}")
}

/// `median (min–max)` with `f` for each number, or `–` when there is nothing.
pub fn median_range(s: Option<Spread>, f: fn(f64) -> String) -> (String, String) {
    match s {
        Some(s) => (f(s.median), format!("{}–{}", f(s.min), f(s.max))),
        None => ("–".into(), "–".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_of_odd_even_and_empty() {
        let s = spread(&[5.0, 1.0, 3.0]).unwrap();
        assert_eq!((s.n, s.median, s.min, s.max, s.mean), (3, 3.0, 1.0, 5.0, 3.0));
        let s = spread(&[4.0, 1.0, 3.0, 10.0]).unwrap();
        assert_eq!((s.median, s.mean), (3.5, 4.5));
        assert_eq!(spread(&[]), None);
        assert_eq!(spread(&[f64::NAN]), None);
    }

    #[test]
    fn band_over_ragged_series() {
        let b = band(&[1.0, 2.0, 3.0], &[vec![1.0, 2.0, 3.0], vec![3.0, 4.0]]);
        assert_eq!(b.x, vec![1.0, 2.0, 3.0]);
        assert_eq!(b.mean, vec![2.0, 3.0, 3.0]);
        assert_eq!(b.min, vec![1.0, 2.0, 3.0]);
        assert_eq!(b.max, vec![3.0, 4.0, 3.0]);
    }

    #[test]
    fn formats() {
        assert_eq!(steps(105.0), "105");
        assert_eq!(steps(42.5), "42.5");
        assert_eq!(frac(0.98765), "0.988");
        assert_eq!(mean_steps(24.333333333333332), "24.3");
        assert_eq!(mean_steps(16.0), "16");
        assert_eq!(median_range(spread(&[1.0, 9.0, 4.0]), steps), ("4".to_string(), "1–9".to_string()));
        assert_eq!(first_reaching(&[0.1, 0.5, 0.95, 0.99], 0.9), Some(2));
        assert_eq!(first_reaching(&[0.1], 0.9), None);
    }
}
