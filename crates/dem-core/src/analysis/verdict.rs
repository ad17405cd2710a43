//! Are two sets of packings the same? Each fingerprint metric of the candidates is set
//! against the references' seed-to-seed spread and called "within" or "beyond" it.
//!
//! With `n` references of mean `m` and sample standard deviation `s` (the seed spread):
//! - one candidate `x`: within when `|x - m|` is inside the prediction interval of a new
//!   packing drawn like the references, `t(n - 1) s sqrt(1 + 1/n)`;
//! - `k >= 2` candidates of mean `mc` and spread `sc`: within when `|mc - m|` is inside
//!   `t(n + k - 2) sp sqrt(1/n + 1/k)`, `sp` the pooled spread (a two-sample t test);
//!
//! with `t(df)` Student's two-sided quantile at the chosen confidence (95% by default). The
//! bound is never below the metric's resolution. At 95% a packing made exactly like the
//! references still falls beyond on a given metric one time in twenty: over the twenty metrics
//! of a fingerprint, a "beyond" or two is expected by chance, which [`self_check`] shows by
//! comparing each reference with the others.
//!
//! The family-wise reading asks instead whether the fingerprint as a whole is beyond: each
//! metric's p-value (the two-sided Student probability of its distance, 1 within the
//! resolution), then Holm's step-down rule over all the metrics, so that a packing made like
//! the references is called beyond on any metric at most `1 - confidence` of the time.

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
    /// Two-sided probability of a distance this large between packings made alike (1 within
    /// the metric's resolution).
    pub p_value: f64,
    /// Within by Holm's family-wise rule over all the comparison's metrics.
    pub within_family: bool,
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

    /// Metrics beyond by the family-wise rule.
    pub fn beyond_family(&self) -> impl Iterator<Item = &Row> {
        self.rows.iter().filter(|r| !r.within_family)
    }
}

/// Holm's step-down rule at level `alpha`: which of `p` stay accepted ("within").
fn holm(p: &[f64], alpha: f64) -> Vec<bool> {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut within = vec![true; p.len()];
    for (rank, &i) in order.iter().enumerate() {
        if p[i] >= alpha / (p.len() - rank) as f64 {
            break;
        }
        within[i] = false;
    }
    within
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = if v.len() > 1 { (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
    (m, s)
}

fn students(df: usize) -> StudentsT {
    StudentsT::new(0.0, 1.0, df as f64).expect("df >= 1 and unit scale are valid")
}

/// Student's two-sided quantile for `df` degrees of freedom at `confidence`.
fn t_quantile(df: usize, confidence: f64) -> f64 {
    students(df).inverse_cdf(0.5 + 0.5 * confidence)
}

/// Two-sided p-value of `distance` for a standard error `se` with `df` degrees of freedom;
/// 1 when the distance is within `resolution`.
fn p_value(distance: f64, se: f64, df: usize, resolution: f64) -> f64 {
    // The same tolerance as `Row::within`: a distance of one RDF bin is one bin.
    if distance <= resolution * (1.0 + 1e-12) {
        1.0
    } else if se > 0.0 {
        2.0 * (1.0 - students(df).cdf(distance / se))
    } else {
        0.0
    }
}

/// Compares `candidates` (at least one) with `references` (at least two) at `confidence`
/// (in (0, 1), e.g. 0.95).
pub fn compare(
    candidates: &[Fingerprint],
    references: &[Fingerprint],
    confidence: f64,
) -> Result<Comparison, AnalysisError> {
    if references.len() < 2 {
        return Err(AnalysisError::TooFew { arg: "references (a spread needs two)", min: 2, value: references.len() });
    }
    if candidates.is_empty() {
        return Err(AnalysisError::TooFew { arg: "candidates", min: 1, value: 0 });
    }
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(AnalysisError::Invalid {
            arg: "confidence",
            reason: format!("must lie in (0, 1), got {confidence}"),
        });
    }
    let (n, k) = (references.len(), candidates.len());
    let shape = &references[0].metrics;
    for f in candidates.iter().chain(references) {
        if f.metrics.len() != shape.len() || f.metrics.iter().zip(shape).any(|(a, b)| a.key != b.key) {
            return Err(AnalysisError::Invalid {
                arg: "fingerprints",
                reason: "they do not hold the same metrics".into(),
            });
        }
    }
    let mut rows: Vec<Row> = shape
        .iter()
        .enumerate()
        .map(|(i, metric)| {
            let refs: Vec<f64> = references.iter().map(|f| f.metrics[i].value).collect();
            let cands: Vec<f64> = candidates.iter().map(|f| f.metrics[i].value).collect();
            let (m, s) = mean_std(&refs);
            let (mc, sc) = mean_std(&cands);
            // The standard error of the distance and its degrees of freedom.
            let (se, df) = if k == 1 {
                (s * (1.0 + 1.0 / n as f64).sqrt(), n - 1)
            } else {
                let pooled = (((n - 1) as f64 * s * s + (k - 1) as f64 * sc * sc) / (n + k - 2) as f64).sqrt();
                (pooled * (1.0 / n as f64 + 1.0 / k as f64).sqrt(), n + k - 2)
            };
            let bound = (t_quantile(df, confidence) * se).max(metric.resolution);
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
                p_value: p_value(distance, se, df, metric.resolution),
                within_family: true,
            }
        })
        .collect();
    let p: Vec<f64> = rows.iter().map(|r| r.p_value).collect();
    for (r, w) in rows.iter_mut().zip(holm(&p, 1.0 - confidence)) {
        r.within_family = w;
    }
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
            (
                row.key.clone(),
                if bound > 0.0 {
                    d / bound
                } else if d == 0.0 {
                    0.0
                } else {
                    f64::INFINITY
                },
            )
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
                .map(|(i, &v)| Metric {
                    key: format!("m{i}"),
                    label: String::new(),
                    value: v,
                    resolution: if i == 1 { 0.5 } else { 0.0 },
                })
                .collect(),
            rest: RestState {
                rattler_fraction: 0.0,
                touching_mean: 0.0,
                mean_contact_force: 0.0,
                unbalanced_force_ratio: None,
                max_speed: None,
            },
            wall_profile_fine: WallProfile { edges: vec![], solid_fraction: vec![] },
            mean_diameter: 1.0,
        }
    }

    #[test]
    fn p_values_meet_the_bounds_and_holm_reads_the_family() {
        let refs = [fp(&[1.0, 5.0]), fp(&[2.0, 5.0]), fp(&[3.0, 5.0])];
        let b = 4.302652729911275 * (4.0f64 / 3.0).sqrt();
        // A distance at the 95% bound has p = 0.05; within the resolution, p = 1.
        let c = compare(&[fp(&[2.0 + b, 5.4])], &refs, 0.95).unwrap();
        assert!((c.rows[0].p_value - 0.05).abs() < 1e-9, "{}", c.rows[0].p_value);
        assert_eq!(c.rows[1].p_value, 1.0);
        // Twenty metrics: p = 0.01 on one is beyond alone, within the family
        // (0.01 > 0.05 / 20); p = 0.001 on one is beyond either way.
        assert!(holm(&[0.01; 1].iter().chain(&[1.0; 19]).copied().collect::<Vec<_>>(), 0.05)[0]);
        assert!(!holm(&[0.001; 1].iter().chain(&[1.0; 19]).copied().collect::<Vec<_>>(), 0.05)[0]);
        // Step-down: the smallest against 0.05 / 3, the next 0.05 / 2, the last 0.05; the
        // first accepted stops it (0.04 < 0.05 stays within after 0.03 > 0.025).
        assert_eq!(holm(&[0.016, 0.024, 0.049], 0.05), [false, false, false]);
        assert_eq!(holm(&[0.016, 0.06, 0.001], 0.05), [false, true, false]);
        assert_eq!(holm(&[0.03, 0.001, 0.04], 0.05), [true, false, true]);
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
