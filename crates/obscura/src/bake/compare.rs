//! Comparing two per-vertex AO arrays: the error metrics users judge a baker by.
//!
//! Vertices that are NaN in either array (no element, or no reference value) are left out of
//! every metric and counted separately.

use std::fmt;

/// Error metrics of a candidate against a truth, over the vertices finite in both.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Number of values in each array.
    pub count: usize,
    /// Vertices used in the metrics (finite in both).
    pub compared: usize,
    /// Vertices NaN (or infinite) in the truth only, in the candidate only, and in both.
    pub nan_truth_only: usize,
    pub nan_candidate_only: usize,
    pub nan_both: usize,
    pub rmse: f64,
    pub mae: f64,
    /// Mean of candidate − truth: positive means the candidate is too open (too light).
    pub mean_signed_error: f64,
    pub max_abs_error: f64,
    /// 99th percentile of |candidate − truth| (nearest-rank).
    pub p99_abs_error: f64,
    /// Pearson correlation (NaN when either side is constant).
    pub pearson: f64,
}

/// Why two arrays cannot be compared.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CompareError {
    #[error("the arrays have different lengths: truth {truth}, candidate {candidate}")]
    LengthMismatch { truth: usize, candidate: usize },
}

/// Compares `candidate` against `truth` value by value.
pub fn compare(truth: &[f32], candidate: &[f32]) -> Result<Comparison, CompareError> {
    if truth.len() != candidate.len() {
        return Err(CompareError::LengthMismatch {
            truth: truth.len(),
            candidate: candidate.len(),
        });
    }
    let mut c = Comparison {
        count: truth.len(),
        ..Comparison::default()
    };
    let mut errors = Vec::with_capacity(truth.len());
    let (mut st, mut sc, mut stt, mut scc, mut stc) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut se, mut sa, mut ss) = (0.0f64, 0.0f64, 0.0f64);
    for (&t, &x) in truth.iter().zip(candidate) {
        match (t.is_finite(), x.is_finite()) {
            (false, false) => c.nan_both += 1,
            (false, true) => c.nan_truth_only += 1,
            (true, false) => c.nan_candidate_only += 1,
            (true, true) => {
                let (t, x) = (t as f64, x as f64);
                let e = x - t;
                se += e;
                sa += e.abs();
                ss += e * e;
                errors.push(e.abs());
                st += t;
                sc += x;
                stt += t * t;
                scc += x * x;
                stc += t * x;
            }
        }
    }
    let n = errors.len();
    c.compared = n;
    if n == 0 {
        c.rmse = f64::NAN;
        c.mae = f64::NAN;
        c.mean_signed_error = f64::NAN;
        c.max_abs_error = f64::NAN;
        c.p99_abs_error = f64::NAN;
        c.pearson = f64::NAN;
        return Ok(c);
    }
    let nf = n as f64;
    c.rmse = (ss / nf).sqrt();
    c.mae = sa / nf;
    c.mean_signed_error = se / nf;
    errors.sort_by(|a, b| a.total_cmp(b));
    c.max_abs_error = errors[n - 1];
    // Nearest-rank percentile: the smallest value with at least 99% of values at or below it.
    let rank = ((0.99 * nf).ceil() as usize).clamp(1, n);
    c.p99_abs_error = errors[rank - 1];
    let cov = stc / nf - (st / nf) * (sc / nf);
    let vt = stt / nf - (st / nf).powi(2);
    let vc = scc / nf - (sc / nf).powi(2);
    c.pearson = if vt > 0.0 && vc > 0.0 {
        (cov / (vt.sqrt() * vc.sqrt())).clamp(-1.0, 1.0)
    } else {
        f64::NAN
    };
    Ok(c)
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "values      {} ({} compared; NaN in truth only {}, candidate only {}, both {})",
            self.count, self.compared, self.nan_truth_only, self.nan_candidate_only, self.nan_both
        )?;
        writeln!(f, "rmse        {:.6}", self.rmse)?;
        writeln!(f, "mae         {:.6}", self.mae)?;
        writeln!(
            f,
            "mean error  {:+.6} (candidate − truth; + = too open)",
            self.mean_signed_error
        )?;
        writeln!(f, "max |error| {:.6}", self.max_abs_error)?;
        writeln!(f, "p99 |error| {:.6}", self.p99_abs_error)?;
        write!(f, "pearson r   {:.6}", self.pearson)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_metrics() {
        let truth = [1.0, 0.5, 0.0, 0.25, f32::NAN, 0.7];
        let cand = [0.9, 0.5, 0.2, 0.25, 0.3, f32::NAN];
        let c = compare(&truth, &cand).unwrap();
        assert_eq!(
            (c.count, c.compared, c.nan_truth_only, c.nan_candidate_only),
            (6, 4, 1, 1)
        );
        // errors: −0.1, 0, +0.2, 0
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
        assert!(close(c.rmse, (0.05f64 / 4.0).sqrt()), "{}", c.rmse);
        assert!(close(c.mae, 0.3 / 4.0));
        assert!(close(c.mean_signed_error, 0.1 / 4.0));
        assert!(close(c.max_abs_error, 0.2));
        assert!(close(c.p99_abs_error, 0.2));
        // Pearson of (1, .5, 0, .25) and (.9, .5, .2, .25).
        let (t, x) = ([1.0f64, 0.5, 0.0, 0.25], [0.9f64, 0.5, 0.2, 0.25]);
        let (mt, mx) = (t.iter().sum::<f64>() / 4.0, x.iter().sum::<f64>() / 4.0);
        let cov: f64 = t.iter().zip(&x).map(|(a, b)| (a - mt) * (b - mx)).sum();
        let vt: f64 = t.iter().map(|a| (a - mt).powi(2)).sum();
        let vx: f64 = x.iter().map(|b| (b - mx).powi(2)).sum();
        assert!((c.pearson - cov / (vt * vx).sqrt()).abs() < 1e-5);
    }

    #[test]
    fn identical_arrays_have_zero_error_and_unit_correlation() {
        let a: Vec<f32> = (0..100).map(|i| (i as f32 / 99.0).powi(2)).collect();
        let c = compare(&a, &a).unwrap();
        assert_eq!((c.rmse, c.max_abs_error, c.p99_abs_error), (0.0, 0.0, 0.0));
        assert!((c.pearson - 1.0).abs() < 1e-9);
    }

    #[test]
    fn p99_is_nearest_rank() {
        let truth = vec![0.0f32; 200];
        let cand: Vec<f32> = (0..200).map(|i| i as f32 / 1000.0).collect();
        // 99% of 200 = 198th smallest error = 0.197.
        let c = compare(&truth, &cand).unwrap();
        assert!(
            (c.p99_abs_error - 0.197).abs() < 1e-6,
            "{}",
            c.p99_abs_error
        );
        assert!(c.pearson.is_nan());
    }

    #[test]
    fn length_mismatch_is_an_error() {
        assert_eq!(
            compare(&[1.0], &[1.0, 2.0]).unwrap_err(),
            CompareError::LengthMismatch {
                truth: 1,
                candidate: 2
            }
        );
    }
}
