//! The statistics both evaluations report: a sample's mean and spread.

/// Mean and population standard deviation of `v` (NaN, NaN for an empty `v`: a table cell with
/// no runs, which the reports write as null).
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    (m, s)
}

#[cfg(test)]
mod tests {
    use super::mean_std;

    #[test]
    fn mean_and_population_spread() {
        assert_eq!(mean_std(&[1.0, 3.0]), (2.0, 1.0));
        let (m, s) = mean_std(&[]);
        assert!(m.is_nan() && s.is_nan());
    }
}
