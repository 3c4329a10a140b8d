//! The policy (docs/method.md section 9): one greedy improvement over the random
//! policy, approximated by supervised learning on the labels: standardise,
//! principal component analysis (85% of the variance), linear discriminant
//! analysis (at most 7 dimensions for 8 classes), then multinomial logistic
//! regression on the discriminant features. All fitted with nalgebra.
//! Beyond the paper: cost regression instead of the classifier, the gains
//! with one shared weight, and regression trees blended in (`crate::trees`).

use crate::trees::{fit_forest, ForestOptions};
use crate::ExperimentError;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::{Deserialize, Serialize};
use vantage_episode::policy::{
    Policy, TrainingReport, CLASSES, LINEAR_VERSION, POLICY_FORMAT, POLICY_VERSION,
};
use vantage_perception::HafConfig;
use vantage_scene::rng::Rng;
use vantage_schemas::STATE_LEN;

/// How to fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// Keep principal components up to this share of the variance.
    pub variance: f64,
    /// Ridge added to the within-class scatter, relative to its mean eigenvalue.
    pub lda_ridge: f64,
    /// L2 penalty of the logistic regression.
    pub l2: f64,
    /// Gradient-descent iterations of the logistic regression (default 3000).
    pub iterations: usize,
    /// Step size of the gradient descent (default 0.5).
    pub learning_rate: f64,
    /// Cross-validation folds (default 5; at least 2, at most one per sample).
    pub folds: usize,
    /// Beyond the paper, with costs: a forest of regression trees on the
    /// whole state whose scores are blended with the linear model's
    /// (`crate::trees`).
    pub forest: Option<ForestOptions>,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            variance: 0.85,
            lda_ridge: 1e-3,
            l2: 1e-3,
            iterations: 3000,
            learning_rate: 0.5,
            folds: 5,
            forest: None,
        }
    }
}

/// Principal components of standardised data.
#[derive(Debug, Clone)]
pub struct Pca {
    /// Columns: the kept components, largest variance first.
    pub components: DMatrix<f64>,
    /// The share of the variance each kept component explains.
    pub explained: Vec<f64>,
}

/// The components explaining at least `share` of the variance of the rows of `x`.
pub fn pca(x: &DMatrix<f64>, share: f64) -> Pca {
    let n = x.nrows().max(2) as f64;
    let mean = x.row_mean();
    let centred = DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)] - mean[j]);
    let cov = centred.transpose() * &centred / (n - 1.0);
    let eig = SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let total: f64 = eig.eigenvalues.iter().map(|v| v.max(0.0)).sum();
    let mut kept = Vec::new();
    let mut explained = Vec::new();
    let mut sum = 0.0;
    for &k in &order {
        if total <= 0.0 || (sum >= share * total && !kept.is_empty()) {
            break;
        }
        let v = eig.eigenvalues[k].max(0.0);
        sum += v;
        kept.push(k);
        explained.push(if total > 0.0 { v / total } else { 0.0 });
    }
    if kept.is_empty() {
        kept.push(order[0]);
        explained.push(0.0);
    }
    let components = DMatrix::from_fn(x.ncols(), kept.len(), |i, j| eig.eigenvectors[(i, kept[j])]);
    Pca {
        components,
        explained,
    }
}

/// Linear discriminant analysis: the projection (columns) that maximises the
/// between-class scatter against the within-class scatter, at most
/// (classes present - 1) dimensions, whitened so that the within-class
/// scatter of the projected data is the identity.
pub fn lda(z: &DMatrix<f64>, labels: &[usize], ridge: f64) -> DMatrix<f64> {
    let d = z.ncols();
    let mut means = vec![DVector::<f64>::zeros(d); CLASSES];
    let mut counts = [0usize; CLASSES];
    for (i, &c) in labels.iter().enumerate() {
        means[c] += z.row(i).transpose();
        counts[c] += 1;
    }
    for c in 0..CLASSES {
        if counts[c] > 0 {
            means[c] /= counts[c] as f64;
        }
    }
    let overall = z.row_mean().transpose();
    let mut sw = DMatrix::<f64>::zeros(d, d);
    for (i, &c) in labels.iter().enumerate() {
        let e = z.row(i).transpose() - &means[c];
        sw += &e * e.transpose();
    }
    let mut sb = DMatrix::<f64>::zeros(d, d);
    for c in 0..CLASSES {
        if counts[c] > 0 {
            let e = &means[c] - &overall;
            sb += (&e * e.transpose()) * counts[c] as f64;
        }
    }
    let n = labels.len().max(1) as f64;
    sw /= n;
    sb /= n;
    // Regularise: a class with few samples leaves Sw near singular.
    let mean_eig = sw.trace() / d.max(1) as f64;
    for k in 0..d {
        sw[(k, k)] += ridge * mean_eig.max(1e-12);
    }
    // Whitening W = V D^-1/2 turns the generalised problem into a symmetric one.
    let e = SymmetricEigen::new(sw);
    let whiten = DMatrix::from_fn(d, d, |i, j| {
        e.eigenvectors[(i, j)] / e.eigenvalues[j].max(1e-12).sqrt()
    });
    let m = whiten.transpose() * sb * &whiten;
    let eb = SymmetricEigen::new((&m + m.transpose()) / 2.0);
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&a, &b| eb.eigenvalues[b].total_cmp(&eb.eigenvalues[a]));
    let present = counts.iter().filter(|&&c| c > 0).count();
    let keep = present.saturating_sub(1).clamp(1, d);
    let u = DMatrix::from_fn(d, keep, |i, j| eb.eigenvectors[(i, order[j])]);
    whiten * u
}

/// Multinomial logistic regression: weights (CLASSES x (dims + 1), the last
/// column the bias) by full-batch gradient descent on the mean log loss.
pub fn logistic(f: &DMatrix<f64>, labels: &[usize], opts: &FitOptions) -> DMatrix<f64> {
    let (n, d) = (f.nrows(), f.ncols());
    let mut w = DMatrix::<f64>::zeros(CLASSES, d + 1);
    let x = DMatrix::from_fn(n, d + 1, |i, j| if j < d { f[(i, j)] } else { 1.0 });
    for _ in 0..opts.iterations {
        let scores = &x * w.transpose(); // n x C
        let mut grad = DMatrix::<f64>::zeros(CLASSES, d + 1);
        for i in 0..n {
            let p = softmax(scores.row(i).iter().copied());
            for c in 0..CLASSES {
                let g = p[c] - (labels[i] == c) as u8 as f64;
                for j in 0..=d {
                    grad[(c, j)] += g * x[(i, j)];
                }
            }
        }
        grad /= n.max(1) as f64;
        for c in 0..CLASSES {
            for j in 0..d {
                grad[(c, j)] += opts.l2 * w[(c, j)];
            }
        }
        w -= grad * opts.learning_rate;
    }
    w
}

/// Per direction, a ridge regression of minus its cost on the features (plus
/// a bias): weights CLASSES x (dims + 1), so the highest score is the lowest
/// predicted cost.
fn ridge_costs(f: &DMatrix<f64>, costs: &[[f64; CLASSES]], l2: f64) -> DMatrix<f64> {
    let (n, d) = (f.nrows(), f.ncols());
    let x = DMatrix::from_fn(n, d + 1, |i, j| if j < d { f[(i, j)] } else { 1.0 });
    let mut xtx = x.transpose() * &x;
    for j in 0..d {
        xtx[(j, j)] += l2 * n as f64;
    }
    let mut w = DMatrix::<f64>::zeros(CLASSES, d + 1);
    let Some(chol) = xtx.cholesky() else {
        return w;
    };
    for c in 0..CLASSES {
        let y = DVector::from_fn(n, |i, _| -costs[i][c]);
        let sol = chol.solve(&(x.transpose() * y));
        for j in 0..=d {
            w[(c, j)] = sol[j];
        }
    }
    w
}

/// As [`ridge_costs`], with one more weight shared by every direction: on
/// its own gain (the state's numbers after the 52 heights), so that a
/// direction's score is its regression plus `gain_weight` x its gain.
fn ridge_costs_with_gains(
    f: &DMatrix<f64>,
    states: &[Vec<f32>],
    costs: &[[f64; CLASSES]],
    l2: f64,
) -> (DMatrix<f64>, f64) {
    let (n, d) = (f.nrows(), f.ncols());
    // Unknowns: CLASSES blocks of (d weights, bias), then the gain weight.
    let m = CLASSES * (d + 1) + 1;
    let mut xtx = DMatrix::<f64>::zeros(m, m);
    let mut xty = DVector::<f64>::zeros(m);
    let mut row = DVector::<f64>::zeros(m);
    for i in 0..n {
        for c in 0..CLASSES {
            row.fill(0.0);
            let b = c * (d + 1);
            for j in 0..d {
                row[b + j] = f[(i, j)];
            }
            row[b + d] = 1.0;
            row[m - 1] = states[i][STATE_LEN + c] as f64;
            xtx.ger(1.0, &row, &row, 1.0);
            xty.axpy(-costs[i][c], &row, 1.0);
        }
    }
    for c in 0..CLASSES {
        for j in 0..d {
            let k = c * (d + 1) + j;
            xtx[(k, k)] += l2 * n as f64;
        }
    }
    let mut w = DMatrix::<f64>::zeros(CLASSES, d + 1);
    let Some(sol) = xtx.cholesky().map(|ch| ch.solve(&xty)) else {
        return (w, 0.0);
    };
    for c in 0..CLASSES {
        for j in 0..=d {
            w[(c, j)] = sol[c * (d + 1) + j];
        }
    }
    (w, sol[m - 1])
}

fn softmax(scores: impl Iterator<Item = f64>) -> Vec<f64> {
    let s: Vec<f64> = scores.collect();
    let max = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = s.iter().map(|v| (v - max).exp()).collect();
    let sum: f64 = e.iter().sum();
    e.into_iter().map(|v| v / sum).collect()
}

/// What a fit to labelled data predicts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    /// The paper's: classify the label.
    Classify,
    /// Regress each direction's cost: its moves to a good grasp, ties
    /// broken towards the higher quality; with `cap`, moves past it count
    /// as `cap`.
    Regress {
        /// The most moves a cost counts (None: every move, up to the walks'
        /// limit and its "none found" record).
        cap: Option<usize>,
    },
}

/// Fits a policy to a labelled dataset: each sample's HAF state and label,
/// or each direction's cost (see [`Objective`]).
pub fn fit_dataset(
    samples: &[crate::dataset::Sample],
    haf: HafConfig,
    objective: Objective,
    forest: Option<ForestOptions>,
    seed: u64,
) -> Result<Policy, ExperimentError> {
    let episode = vantage_episode::EpisodeConfig::new();
    let states: Vec<Vec<f32>> = samples.iter().map(|s| s.state(&haf, &episode)).collect();
    let labels: Vec<usize> = samples.iter().map(|s| s.record.label).collect();
    let (regress, cap) = match objective {
        Objective::Classify => (false, None),
        Objective::Regress { cap } => (true, cap),
    };
    let costs: Vec<[f64; CLASSES]> = samples
        .iter()
        .map(|s| std::array::from_fn(|k| direction_cost(&s.record, k, cap)))
        .collect();
    let opts = FitOptions {
        forest,
        ..FitOptions::default()
    };
    let costs = regress.then_some(costs.as_slice());
    let mut policy = fit_with(&states, &labels, costs, haf, &opts, seed)?;
    policy.report.cost_cap = cap;
    Ok(policy)
}

/// What the regression fits for direction `k` of a sample: its moves to a
/// good grasp (counted up to `cap`), less its quality / 1000 so that ties
/// go to the better grasp (qualities lie within 0 to 180 degrees: the
/// tie-break never outweighs a move).
fn direction_cost(record: &crate::dataset::SampleRecord, k: usize, cap: Option<usize>) -> f64 {
    let steps = cap.map_or(record.steps[k], |c| record.steps[k].min(c));
    steps as f64 - record.qualities[k] as f64 / 1000.0
}

/// Fits on `states` (rows) and their labels (direction indices).
pub fn fit(
    states: &[Vec<f32>],
    labels: &[usize],
    haf: HafConfig,
    opts: &FitOptions,
    seed: u64,
) -> Result<Policy, ExperimentError> {
    fit_with(states, labels, None, haf, opts, seed)
}

/// As `fit`; with `costs` (per sample, per direction: lower is better)
/// the last stage regresses each direction's cost on the discriminant
/// features and the policy picks the lowest predicted cost, which uses
/// every direction's outcome rather than only the best one's index.
pub fn fit_with(
    states: &[Vec<f32>],
    labels: &[usize],
    costs: Option<&[[f64; CLASSES]]>,
    haf: HafConfig,
    opts: &FitOptions,
    seed: u64,
) -> Result<Policy, ExperimentError> {
    if costs.is_some_and(|c| c.len() != states.len()) {
        return Err(ExperimentError::Training(
            "one cost row per sample is needed".into(),
        ));
    }
    let mut policy = fit_once(states, labels, costs, haf, opts, seed)?;
    let n = states.len();
    let folds = opts.folds.clamp(2, n.max(2));
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = Rng::new(seed);
    for i in (1..n).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let mut right = 0;
    for f in 0..folds {
        let test: Vec<usize> = order.iter().copied().skip(f).step_by(folds).collect();
        let train: Vec<usize> = order
            .iter()
            .copied()
            .enumerate()
            .filter(|(k, _)| k % folds != f)
            .map(|(_, i)| i)
            .collect();
        let s: Vec<Vec<f32>> = train.iter().map(|&i| states[i].clone()).collect();
        let l: Vec<usize> = train.iter().map(|&i| labels[i]).collect();
        let c: Option<Vec<[f64; CLASSES]>> = costs.map(|c| train.iter().map(|&i| c[i]).collect());
        let p = fit_once(&s, &l, c.as_deref(), haf, opts, seed)?;
        right += test
            .iter()
            .filter(|&&i| p.predict(&states[i]).index() == labels[i])
            .count();
    }
    policy.report.cv_accuracy = right as f64 / n as f64;
    policy.report.cv_folds = folds;
    policy.report.seed = seed;
    Ok(policy)
}

fn fit_once(
    states: &[Vec<f32>],
    labels: &[usize],
    costs: Option<&[[f64; CLASSES]]>,
    haf: HafConfig,
    opts: &FitOptions,
    seed: u64,
) -> Result<Policy, ExperimentError> {
    let n = states.len();
    if n < 2 || labels.len() != n {
        return Err(ExperimentError::Training(format!(
            "at least 2 samples with one label each are needed ({n} states, {} labels)",
            labels.len()
        )));
    }
    if opts.forest.is_some() && costs.is_none() {
        return Err(ExperimentError::Training(
            "the forest regresses the costs: it needs them (train --regress)".into(),
        ));
    }
    let d = states[0].len();
    if let Some((i, s)) = states.iter().enumerate().find(|(_, s)| s.len() != d) {
        return Err(ExperimentError::Training(format!(
            "sample {i}: state has {} numbers, expected {d}",
            s.len()
        )));
    }
    for (i, s) in states.iter().enumerate() {
        if let Some(j) = s.iter().position(|v| !v.is_finite()) {
            return Err(ExperimentError::Training(format!(
                "sample {i}: state number {j} is not finite (the dataset holds a number too large for the encoder)"
            )));
        }
    }
    if let Some((i, l)) = labels.iter().enumerate().find(|(_, &l)| l >= CLASSES) {
        return Err(ExperimentError::Training(format!(
            "sample {i}: label {l} is not a direction (0 to 7)"
        )));
    }
    let x = DMatrix::from_fn(n, d, |i, j| states[i][j] as f64);
    let mean: Vec<f64> = (0..d).map(|j| x.column(j).mean()).collect();
    let scale: Vec<f64> = (0..d)
        .map(|j| {
            let v = x
                .column(j)
                .iter()
                .map(|v| (v - mean[j]).powi(2))
                .sum::<f64>()
                / (n as f64 - 1.0);
            // A constant feature (a cell never filled) carries nothing.
            if v.sqrt() > 1e-9 {
                v.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let xs = DMatrix::from_fn(n, d, |i, j| (x[(i, j)] - mean[j]) / scale[j]);
    // The gains are not projected: each enters its own direction's score
    // with one shared weight, so PCA and LDA see the paper's 52 numbers.
    let projected = if haf.gains { STATE_LEN } else { d };
    let xh = xs.columns(0, projected).into_owned();
    let p = pca(&xh, opts.variance);
    let z = &xh * &p.components;
    let l = lda(&z, labels, opts.lda_ridge);
    let mut projection = DMatrix::<f64>::zeros(d, l.ncols());
    projection
        .rows_mut(0, projected)
        .copy_from(&(&p.components * &l));
    let f = &xs * &projection;
    let (w, gain_weight) = match (costs, haf.gains) {
        (None, false) => (logistic(&f, labels, opts), 0.0),
        (Some(c), false) => (ridge_costs(&f, c, opts.l2), 0.0),
        (Some(c), true) => ridge_costs_with_gains(&f, states, c, opts.l2),
        (None, true) => {
            return Err(ExperimentError::Training(
                "a state with gains is fitted by cost regression only (train --regress)".into(),
            ))
        }
    };
    let dims = projection.ncols();
    let mut label_counts = vec![0; CLASSES];
    for &l in labels {
        label_counts[l] += 1;
    }
    let majority = *label_counts.iter().max().unwrap_or(&0) as f64 / n as f64;
    let mut policy = Policy {
        format: POLICY_FORMAT.to_string(),
        version: LINEAR_VERSION,
        haf,
        input_dims: d,
        mean,
        scale,
        projection: row_major(&projection),
        dims,
        weights: row_major(&w),
        gain_weight,
        forest: None,
        report: TrainingReport {
            samples: n,
            label_counts,
            pca_components: p.components.ncols(),
            pca_explained: p.explained.iter().sum(),
            lda_dims: dims,
            train_accuracy: 0.0,
            cv_accuracy: 0.0,
            cv_folds: 0,
            majority_accuracy: majority,
            seed: 0,
            objective: costs.map(|_| "regress".to_string()),
            mirrored: false,
            cost_cap: None,
        },
    };
    if let (Some(f), Some(c)) = (opts.forest, costs) {
        policy.forest = Some(fit_forest(states, c, &f, seed));
        policy.version = POLICY_VERSION;
    }
    let right = (0..n)
        .filter(|&i| policy.predict(&states[i]).index() == labels[i])
        .count();
    policy.report.train_accuracy = right as f64 / n as f64;
    Ok(policy)
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cost_cap_counts_moves_up_to_it_and_keeps_the_quality_tie_break() {
        // steps [5, 1, 3, 5, 5, 2, 5, 5], qualities 40, 170, 165, 0, ...
        let r = crate::dataset::tests::record();
        let costs =
            |cap| -> Vec<f64> { (0..CLASSES).map(|k| direction_cost(&r, k, cap)).collect() };
        let (plain, capped) = (costs(None), costs(Some(2)));
        assert!((plain[0] - 4.96).abs() < 1e-9 && (plain[2] - 2.835).abs() < 1e-9);
        // 1 and 2 moves are as they were; 3 and 5 both count 2, and the
        // better grasp (165 against 40) still costs less.
        assert_eq!((capped[1], capped[5]), (plain[1], plain[5]));
        assert!((capped[0] - 1.96).abs() < 1e-9 && (capped[2] - 1.835).abs() < 1e-9);
        assert!(capped[2] < capped[0] && capped[1] < capped[5]);
    }

    #[test]
    fn a_non_finite_state_is_refused_by_its_sample_and_number() {
        // 1e300 in a dataset's points becomes an infinite HAF number.
        let mut states = vec![vec![0.5f32; 52]; 10];
        states[7][3] = f32::INFINITY;
        let labels: Vec<usize> = (0..10).map(|i| i % 2).collect();
        let e = fit(&states, &labels, paper(), &FitOptions::default(), 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sample 7: state number 3 is not finite"), "{e}");
    }

    /// Points along (1, 1)/sqrt 2 with a little noise across it.
    #[test]
    fn pca_finds_the_direction_of_largest_variance() {
        let mut rng = Rng::new(1);
        let x = DMatrix::from_fn(400, 2, |_, _| 0.0);
        let mut x = x;
        for i in 0..400 {
            let t = rng.normal() * 3.0;
            let s = rng.normal() * 0.1;
            x[(i, 0)] = (t + s) / 2f64.sqrt();
            x[(i, 1)] = (t - s) / 2f64.sqrt();
        }
        let p = pca(&x, 0.85);
        assert_eq!(p.components.ncols(), 1, "one component explains > 85%");
        let c = p.components.column(0);
        let cos = (c[0] + c[1]).abs() / 2f64.sqrt();
        assert!(cos > 0.999, "component {c:?}");
        assert!(
            (p.explained[0] - 900.0 / 900.01).abs() < 0.01,
            "{:?}",
            p.explained
        );
        // At 100% both components are kept.
        assert_eq!(pca(&x, 1.0).components.ncols(), 2);
    }

    /// Two classes apart along x, spread widely along y: PCA would keep y,
    /// LDA must pick x.
    #[test]
    fn lda_picks_the_separating_direction_not_the_widest() {
        let mut rng = Rng::new(2);
        let n = 300;
        let mut z = DMatrix::zeros(n, 2);
        let mut labels = Vec::new();
        for i in 0..n {
            let c = i % 2;
            z[(i, 0)] = if c == 0 { -1.0 } else { 1.0 } + rng.normal() * 0.3;
            z[(i, 1)] = rng.normal() * 5.0;
            labels.push(c);
        }
        let l = lda(&z, &labels, 1e-6);
        assert_eq!(l.ncols(), 1, "two classes: one discriminant");
        let v = l.column(0).normalize();
        assert!(v[0].abs() > 0.99, "discriminant {v:?}");
        // Whitened: the within-class variance of the projection is ~1.
        let f = &z * &l;
        let within: f64 = (0..n)
            .map(|i| {
                let m: f64 = (0..n)
                    .filter(|&k| labels[k] == labels[i])
                    .map(|k| f[(k, 0)])
                    .sum::<f64>()
                    / (n / 2) as f64;
                (f[(i, 0)] - m).powi(2)
            })
            .sum::<f64>()
            / n as f64;
        assert!((within - 1.0).abs() < 0.05, "{within}");
    }

    fn blobs(seed: u64) -> (Vec<Vec<f32>>, Vec<usize>) {
        // Eight classes, each a blob at its own corner in a 52-d space.
        let mut rng = Rng::new(seed);
        let mut states = Vec::new();
        let mut labels = Vec::new();
        for i in 0..320 {
            let c = i % CLASSES;
            let s: Vec<f32> = (0..52)
                .map(|j| {
                    let centre = if j < 8 && j == c { 2.0 } else { 0.0 };
                    (centre + rng.normal() * 0.5) as f32
                })
                .collect();
            states.push(s);
            labels.push(c);
        }
        (states, labels)
    }

    /// Per sample, its label's direction costs 1 move and every other 5.
    fn label_costs(labels: &[usize]) -> Vec<[f64; CLASSES]> {
        labels
            .iter()
            .map(|&l| std::array::from_fn(|k| if k == l { 1.0 } else { 5.0 }))
            .collect()
    }

    /// The paper's 52-number state (the encoder's default adds the gains).
    fn paper() -> HafConfig {
        HafConfig {
            gains: false,
            ..HafConfig::default()
        }
    }

    #[test]
    fn the_pipeline_learns_separable_classes_and_reloads_identically() {
        let (states, labels) = blobs(3);
        let opts = FitOptions {
            iterations: 500,
            ..FitOptions::default()
        };
        let p = fit(&states, &labels, paper(), &opts, 9).unwrap();
        assert!(p.report.train_accuracy > 0.9, "{:?}", p.report);
        assert!(p.report.cv_accuracy > 0.85, "{:?}", p.report);
        assert!(p.dims <= 7);
        let dir = std::env::temp_dir().join(format!("vantage-policy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.json");
        p.save(&path).unwrap();
        let q = Policy::load(&path).unwrap();
        assert_eq!(p, q);
        for s in &states {
            assert_eq!(p.predict(s), q.predict(s));
        }
        // The same data and seed fit the same policy.
        let again = fit(&states, &labels, paper(), &opts, 9).unwrap();
        assert_eq!(p, again);

        // Cost regression: each blob's own direction is cheap, the rest dear.
        let costs = label_costs(&labels);
        let r = fit_with(&states, &labels, Some(&costs), paper(), &opts, 9).unwrap();
        assert_eq!(r.report.objective.as_deref(), Some("regress"));
        assert!(r.report.cv_accuracy > 0.85, "{:?}", r.report);
        assert!(p.report.objective.is_none());

        // A damaged file is refused with the field named.
        let mut bad: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        bad["weights"] = serde_json::json!([1.0, 2.0]);
        std::fs::write(&path, bad.to_string()).unwrap();
        let e = Policy::load(&path).unwrap_err().to_string();
        assert!(e.contains("field `weights`: 2 numbers"), "{e}");
        std::fs::write(&path, "{\n  \"format\": 3\n}").unwrap();
        let e = Policy::load(&path).unwrap_err().to_string();
        assert!(e.contains("p.json:2:"), "{e}");
        let e = Policy::load(&dir.join("missing.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing.json"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_forest_policy_is_version_2_reloads_identically_and_needs_costs() {
        let (states, labels) = blobs(4);
        let costs = label_costs(&labels);
        let opts = FitOptions {
            iterations: 200,
            forest: Some(ForestOptions {
                trees: 10,
                min_leaf: 5,
                linear_share: 0.5,
            }),
            ..FitOptions::default()
        };
        let p = fit_with(&states, &labels, Some(&costs), paper(), &opts, 3).unwrap();
        assert_eq!(p.version, POLICY_VERSION);
        assert!(p.report.cv_accuracy > 0.85, "{:?}", p.report);
        let text = serde_json::to_string(&p).unwrap();
        assert_eq!(Policy::from_json(&text, "x").unwrap(), p);
        // A linear file claiming a forest is refused: its readers would not score it.
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["version"] = serde_json::json!(LINEAR_VERSION);
        let e = Policy::from_json(&v.to_string(), "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("field `version`: 1 holds no forest"), "{e}");
        let e = fit(&states, &labels, paper(), &opts, 3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("needs them (train --regress)"), "{e}");
    }

    #[test]
    fn with_gains_the_direction_the_gains_favour_wins_where_the_heights_say_nothing() {
        // Heights that carry no information (noise); the cheap direction is
        // the one with the largest gain. The fit must put its weight on the
        // gains, and then choose by them on states it never saw.
        let mut rng = Rng::new(4);
        let haf = HafConfig {
            gains: true,
            ..HafConfig::default()
        };
        let state = |rng: &mut Rng, best: usize| -> Vec<f32> {
            let mut s: Vec<f32> = (0..STATE_LEN).map(|_| rng.uniform() as f32).collect();
            s.extend((0..CLASSES).map(|k| {
                if k == best {
                    1.0
                } else {
                    0.3 * rng.uniform() as f32
                }
            }));
            s
        };
        let labels: Vec<usize> = (0..400).map(|i| i % CLASSES).collect();
        let states: Vec<Vec<f32>> = labels.iter().map(|&l| state(&mut rng, l)).collect();
        let costs: Vec<[f64; CLASSES]> = labels
            .iter()
            .map(|&l| std::array::from_fn(|k| if k == l { 1.0 } else { 4.0 }))
            .collect();
        let opts = FitOptions::default();
        let p = fit_with(&states, &labels, Some(&costs), haf, &opts, 2).unwrap();
        assert_eq!(p.input_dims, 60);
        assert!(p.gain_weight > 0.5, "gain weight {}", p.gain_weight);
        // The projection leaves the gains out: PCA and LDA saw the 52 heights.
        assert!(p.projection[STATE_LEN * p.dims..].iter().all(|&w| w == 0.0));
        let right = (0..80)
            .filter(|&i| {
                let best = (i * 3) % CLASSES;
                p.predict(&state(&mut rng, best)).index() == best
            })
            .count();
        assert!(right >= 76, "{right} of 80");
        // A classifier is not fitted on gains, and says so.
        let e = fit(&states, &labels, haf, &opts, 2)
            .unwrap_err()
            .to_string();
        assert!(e.contains("train --regress"), "{e}");
    }
}
