//! Are two sets of packings the same? Each fingerprint metric of the candidates is set
//! against the references' seed-to-seed spread and called "within" or "beyond" it.
//!
//! With `n` references of mean `m` and sample standard deviation `s` (the seed spread):
//! - one candidate `x`: within when `|x - m|` is inside the prediction interval of a new
//!   packing drawn like the references, `t(n - 1) s sqrt(1 + 1/n)`;
//! - `k >= 2` candidates of mean `mc` and spread `sc`: within when `|mc - m|` is inside
//!   `t(n + k - 2) sp sqrt(1/n + 1/k)`, `sp` the pooled spread (a two-sample t test),
//! with `t(df)` Student's two-sided quantile at the chosen confidence (95% by default). The
//! bound is never below the metric's resolution. At 95% a packing made exactly like the
//! references still falls beyond on a given metric one time in twenty: over the twenty metrics
//! of a fingerprint, a "beyond" or two is expected by chance, which [`self_check`] shows by
//! comparing each reference with the others.

use super::AnalysisError;
use super::fingerprint::Fingerprint;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// One metric of a comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Metric key.
    pub key: String,
    /// Metric label.
    pub label: String,
    /// Each candidate's value.
    pub candidates: Vec<f64>,
    /// Mean of the candidates.
    pub candidate_mean: f64,
    /// Mean of the references.
    pub reference_mean: f64,
    /// Sample standard deviation of the references (the seed-to-seed spread).
    pub reference_spread: f64,
    /// |candidate mean - reference mean|.
    pub distance: f64,
    /// Largest distance called "within".
    pub bound: f64,
    /// `distance <= bound`.
    pub within: bool,
}

/// A comparison of candidates with references.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Number of references.
    pub n_references: usize,
    /// Number of candidates.
    pub n_candidates: usize,
    /// Two-sided confidence of the bounds.
    pub confidence: f64,
    /// One row per metric, in fingerprint order.
    pub rows: Vec<Row>,
}

impl Comparison {
    /// Metrics beyond the references' spread.
    pub fn beyond(&self) -> impl Iterator<Item = &Row> {
        self.rows.iter().filter(|r| !r.within)
    }
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = if v.len() > 1 { (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
    (m, s)
}

/// Student's two-sided quantile for `df` degrees of freedom at `confidence`.
fn t_quantile(df: usize, confidence: f64) -> f64 {
    let t = StudentsT::new(0.0, 1.0, df as f64).expect("df >= 1 and unit scale are valid");
    t.inverse_cdf(0.5 + 0.5 * confidence)
}

/// Compares `candidates` (at least one) with `references` (at least two) at `confidence`
/// (in (0, 1), e.g. 0.95).
pub fn compare(candidates: &[Fingerprint], references: &[Fingerprint], confidence: f64) -> Result<Comparison, AnalysisError> {
    if references.len() < 2 {
        return Err(AnalysisError::TooFew { arg: "references (a spread needs two)", min: 2, value: references.len() });
    }
    if candidates.is_empty() {
        return Err(AnalysisError::TooFew { arg: "candidates", min: 1, value: 0 });
    }
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(AnalysisError::Invalid { arg: "confidence", reason: format!("must lie in (0, 1), got {confidence}") });
    }
    let (n, k) = (references.len(), candidates.len());
    let shape = &references[0].metrics;
    for f in candidates.iter().chain(references) {
        if f.metrics.len() != shape.len() || f.metrics.iter().zip(shape).any(|(a, b)| a.key != b.key) {
            return Err(AnalysisError::Invalid { arg: "fingerprints", reason: "they do not hold the same metrics".into() });
        }
    }
    let rows = shape
        .iter()
        .enumerate()
        .map(|(i, metric)| {
            let refs: Vec<f64> = references.iter().map(|f| f.metrics[i].value).collect();
            let cands: Vec<f64> = candidates.iter().map(|f| f.metrics[i].value).collect();
            let (m, s) = mean_std(&refs);
            let (mc, sc) = mean_std(&cands);
            let spread = if k == 1 {
                t_quantile(n - 1, confidence) * s * (1.0 + 1.0 / n as f64).sqrt()
            } else {
                let pooled = (((n - 1) as f64 * s * s + (k - 1) as f64 * sc * sc) / (n + k - 2) as f64).sqrt();
                t_quantile(n + k - 2, confidence) * pooled * (1.0 / n as f64 + 1.0 / k as f64).sqrt()
            };
            let bound = spread.max(metric.resolution);
            let distance = (mc - m).abs();
            Row {
                key: metric.key.clone(),
                label: metric.label.clone(),
                candidates: cands,
                candidate_mean: mc,
                reference_mean: m,
                reference_spread: s,
                distance,
                bound,
                within: distance <= bound * (1.0 + 1e-12),
            }
        })
        .collect();
    Ok(Comparison { n_references: n, n_candidates: k, confidence, rows })
}

/// Whether two single packings `a` and `b` are the same packing, by the seed spread of
/// `references` (two or more): per metric (in fingerprint order), |a - b| over the 95%-style
/// bound on the difference of two packings drawn like the references, `t(n - 1) s sqrt(2)`
/// (never below the metric's resolution); a ratio up to 1 is within. For packings that share
/// no seed family, e.g. a GP run against its FF run.
pub fn pair_distances(
    a: &Fingerprint,
    b: &Fingerprint,
    references: &[Fingerprint],
    confidence: f64,
) -> Result<Vec<(String, f64)>, AnalysisError> {
    let c = compare(std::slice::from_ref(a), references, confidence)?;
    if b.metrics.len() != a.metrics.len() || b.metrics.iter().zip(&a.metrics).any(|(x, y)| x.key != y.key) {
        return Err(AnalysisError::Invalid { arg: "fingerprints", reason: "they do not hold the same metrics".into() });
    }
    let n = references.len();
    let t = t_quantile(n - 1, confidence);
    Ok(c.rows
        .iter()
        .zip(a.metrics.iter().zip(&b.metrics))
        .map(|(row, (x, y))| {
            let bound = (t * row.reference_spread * 2f64.sqrt()).max(x.resolution);
            let d = (x.value - y.value).abs();
            (row.key.clone(), if bound > 0.0 { d / bound } else if d == 0.0 { 0.0 } else { f64::INFINITY })
        })
        .collect())
}

/// Each reference compared alone with the others (needs three or more): how often the test
/// calls a packing made like the references "beyond". Returns, per reference, the keys of the
/// metrics beyond.
pub fn self_check(references: &[Fingerprint], confidence: f64) -> Result<Vec<Vec<String>>, AnalysisError> {
    if references.len() < 3 {
        return Err(AnalysisError::TooFew { arg: "references for a self-check", min: 3, value: references.len() });
    }
    (0..references.len())
        .map(|i| {
            let others: Vec<Fingerprint> =
                references.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, f)| f.clone()).collect();
            let c = compare(std::slice::from_ref(&references[i]), &others, confidence)?;
            Ok(c.beyond().map(|r| r.key.clone()).collect())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::fingerprint::Metric;
    use crate::analysis::rest::RestState;
    use crate::analysis::wall_profile::WallProfile;

    fn fp(values: &[f64]) -> Fingerprint {
        Fingerprint {
            metrics: values
                .iter()
                .enumerate()
                .map(|(i, &v)| Metric { key: format!("m{i}"), label: String::new(), value: v, resolution: if i == 1 { 0.5 } else { 0.0 } })
                .collect(),
            rest: RestState { rattler_fraction: 0.0, touching_mean: 0.0, mean_contact_force: 0.0, unbalanced_force_ratio: None, max_speed: None },
            wall_profile_fine: WallProfile { edges: vec![], solid_fraction: vec![] },
            mean_diameter: 1.0,
        }
    }

    #[test]
    fn the_bounds_are_students() {
        let refs = [fp(&[1.0, 5.0]), fp(&[2.0, 5.0]), fp(&[3.0, 5.0])];
        // n = 3, s = 1: a lone candidate's 95% bound is t(2) sqrt(4/3) = 4.303 * 1.1547.
        let c = compare(&[fp(&[2.0 + 4.96, 5.4])], &refs, 0.95).unwrap();
        let b = 4.302652729911275 * (4.0f64 / 3.0).sqrt();
        assert!((c.rows[0].bound - b).abs() < 1e-9, "{}", c.rows[0].bound);
        assert!(c.rows[0].within, "4.96 < {b}");
        assert!(!compare(&[fp(&[2.0 + 4.98, 5.0])], &refs, 0.95).unwrap().rows[0].within);
        // A metric with no spread at all is bounded by its resolution.
        assert_eq!(c.rows[1].bound, 0.5);
        assert!(c.rows[1].within);
        assert!(!compare(&[fp(&[2.0, 5.6])], &refs, 0.95).unwrap().rows[1].within);
        // Three candidates, pooled: s = 1 in both sets, t(4) sqrt(2/3).
        let cands = [fp(&[4.0, 5.0]), fp(&[5.0, 5.0]), fp(&[6.0, 5.0])];
        let c = compare(&cands, &refs, 0.95).unwrap();
        let b = 2.7764451051977987 * (2.0f64 / 3.0).sqrt();
        assert!((c.rows[0].bound - b).abs() < 1e-9);
        assert_eq!(c.rows[0].distance, 3.0);
        assert!(!c.rows[0].within);
        assert_eq!(c.beyond().count(), 1);
    }

    #[test]
    fn misuse_is_an_error() {
        let refs = [fp(&[1.0]), fp(&[2.0])];
        assert!(compare(&[fp(&[1.0])], &refs[..1], 0.95).is_err());
        assert!(compare(&[], &refs, 0.95).is_err());
        assert!(compare(&[fp(&[1.0])], &refs, 1.0).is_err());
        assert!(compare(&[fp(&[1.0, 2.0])], &refs, 0.95).is_err());
        assert!(self_check(&refs, 0.95).is_err());
        let three = [fp(&[1.0]), fp(&[2.0]), fp(&[3.0])];
        assert_eq!(self_check(&three, 0.95).unwrap(), vec![Vec::<String>::new(); 3]);
    }
}
