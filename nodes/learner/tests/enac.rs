//! eNAC (Schema 1) on a problem with a known answer: a one-step linear-Gaussian task
//! u ~ N(S θ, σ² I), R = −|u − u*|², optimum S θ = u*. With S = I and with one
//! parameter scaled by 100, the natural gradient takes the same path (it is
//! invariant to the parameterisation); the vanilla gradient cannot cope with both.

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use toddler_learner::config::StepRule;
use toddler_learner::enac::{Enac, Ridge};

const SIGMA: f64 = 0.1;
const TARGET: [f64; 2] = [1.0, -0.5];
const RIDGE: Ridge = Ridge {
    diag: 1e-3,
    identity: 1e-9,
};
const EPISODES_PER_UPDATE: usize = 30;
const UPDATES: usize = 40;
const TOLERANCE: f64 = 0.05;

#[derive(Clone, Copy, Debug)]
enum Method {
    /// θ += α w.
    Natural(f64),
    /// θ += α (vanilla gradient).
    Vanilla(f64),
}

/// Runs the task; returns the action mean S θ after every update.
fn learn(scale: [f64; 2], method: Method) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut theta = [0.0; 2];
    let mut enac = Enac::new(2, 0);
    let mut path = vec![];
    for _ in 0..UPDATES {
        for _ in 0..EPISODES_PER_UPDATE {
            let n: [f64; 2] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
            let u: [f64; 2] = std::array::from_fn(|k| scale[k] * theta[k] + SIGMA * n[k]);
            // ∇θ log N(u; Sθ, σ²) = S (u − Sθ) / σ².
            let phi: Vec<f64> = (0..2)
                .map(|k| scale[k] * (u[k] - scale[k] * theta[k]) / (SIGMA * SIGMA))
                .collect();
            let r = -(0..2).map(|k| (u[k] - TARGET[k]).powi(2)).sum::<f64>();
            enac.add_episode(&phi, &[], r);
        }
        let delta = match method {
            Method::Natural(alpha) => {
                let ng = enac.solve(RIDGE);
                assert_eq!(ng.fisher_rank, 2);
                StepRule::Alpha { alpha }.delta(&ng.w, &ng.fisher_bar, 1.0)
            }
            Method::Vanilla(alpha) => enac.vanilla_gradient().iter().map(|g| alpha * g).collect(),
        };
        theta[0] += delta[0];
        theta[1] += delta[1];
        // Each update evaluates its own batch: forget everything before it.
        enac.forget(0.0);
        path.push([scale[0] * theta[0], scale[1] * theta[1]]);
    }
    path
}

fn error(mu: &[f64; 2]) -> f64 {
    (mu[0] - TARGET[0]).abs().max((mu[1] - TARGET[1]).abs())
}

/// Updates until the mean is first within tolerance of the optimum for three
/// updates in a row (estimation noise keeps it jittering around u* afterwards).
fn updates_to_converge(path: &[[f64; 2]]) -> Option<usize> {
    path.windows(3)
        .position(|w| w.iter().all(|mu| error(mu) < TOLERANCE))
        .map(|i| i + 1)
}

// α such that one exact update halves the error: the natural step moves the mean by
// −2σ²α(μ − u*), the vanilla step by −2α s²(μ − u*).
const ALPHA_NATURAL: f64 = 0.25 / (SIGMA * SIGMA);
const ALPHA_VANILLA: f64 = 0.25;

#[test]
fn natural_gradient_converges_to_the_optimum_whatever_the_scale() {
    let plain = learn([1.0, 1.0], Method::Natural(ALPHA_NATURAL));
    let scaled = learn([100.0, 1.0], Method::Natural(ALPHA_NATURAL));
    let (a, b) = (
        updates_to_converge(&plain).unwrap(),
        updates_to_converge(&scaled).unwrap(),
    );
    println!("natural: {a} updates (plain), {b} updates (θ1 × 100)");
    assert!(a <= 10, "{a} updates");
    assert!(a.abs_diff(b) <= 1, "plain {a} vs scaled {b}");
    // The same random numbers give the same path: invariance to the parameterisation
    // (up to the 1e-9·I part of the ridge).
    for (p, s) in plain.iter().zip(&scaled) {
        assert!(
            (p[0] - s[0]).abs() < 1e-6 && (p[1] - s[1]).abs() < 1e-6,
            "{p:?} vs {s:?}"
        );
    }
    // And it stays there.
    assert!(plain[a..].iter().all(|mu| error(mu) < 2.0 * TOLERANCE));
}

#[test]
fn vanilla_gradient_does_not_reach_the_optimum_when_badly_scaled() {
    // Well scaled, vanilla works too (a sanity check of the task).
    let plain = learn([1.0, 1.0], Method::Vanilla(ALPHA_VANILLA));
    assert!(updates_to_converge(&plain).unwrap() <= 10);
    // θ1 × 100 with the same α: the θ1 direction overshoots by 10⁴ and diverges.
    let scaled = learn([100.0, 1.0], Method::Vanilla(ALPHA_VANILLA));
    assert_eq!(updates_to_converge(&scaled), None);
    let e = error(scaled.last().unwrap());
    assert!(e.is_nan() || e > 1e3, "diverges: {:?}", scaled.last());
    // α small enough for θ1 (÷ 10⁴): θ2 then barely moves within the budget.
    let slow = learn([100.0, 1.0], Method::Vanilla(ALPHA_VANILLA / 1e4));
    assert_eq!(updates_to_converge(&slow), None);
    let end = slow.last().unwrap();
    assert!((end[0] - TARGET[0]).abs() < TOLERANCE, "θ1 converges: {end:?}");
    assert!((end[1] - TARGET[1]).abs() > 0.4, "θ2 stays near its start: {end:?}");
}

#[test]
fn step_rules() {
    let w = [3.0, -4.0];
    let f = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
    // wᵀF̄w = 18 − 12 + 16 = 22.
    let d = StepRule::Normalised { epsilon: 0.5 }.delta(&w, &f, 1.0);
    let quad = |d: &[f64]| d[0] * d[0] * 2.0 + d[0] * d[1] + d[1] * d[1];
    assert!((quad(&d) - 0.25).abs() < 1e-12, "the step has Fisher length ε");
    assert!((d[0] - 1.5 / 22f64.sqrt()).abs() < 1e-12);
    assert_eq!(
        StepRule::Normalised { epsilon: 0.5 }.delta(&[0.0, 0.0], &f, 1.0),
        [0.0, 0.0]
    );
    assert_eq!(StepRule::Alpha { alpha: 0.01 }.delta(&w, &f, 0.5), [0.015, -0.02]);
    assert_eq!(
        StepRule::Capped {
            alpha: 0.01,
            cap: 0.035
        }
        .delta(&w, &f, 1.0),
        [0.03, -0.035]
    );
}

#[test]
fn schema1_formulas_equal_least_squares_with_a_baseline() {
    // Without ridge and with M > n, Schema 1's w and b solve R ≈ φᵀw + b exactly.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (n, m) = (4, 40);
    let mut enac = Enac::new(3, 1);
    let mut rows = vec![];
    let mut rets = vec![];
    for _ in 0..m {
        let x: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        let noise: f64 = StandardNormal.sample(&mut rng);
        let r = 2.0 * x[0] - x[1] + 0.5 * x[2] + 3.0 * x[3] + 7.0 + 0.1 * noise;
        enac.add_episode(&x[..3], &x[3..], r);
        rows.extend(x.iter().copied().chain([1.0]));
        rets.push(r);
    }
    let a = DMatrix::from_row_slice(m, n + 1, &rows);
    let y = nalgebra::DVector::from_vec(rets);
    let ls = (a.transpose() * &a).lu().solve(&(a.transpose() * y)).unwrap();
    let ng = enac.solve(Ridge {
        diag: 0.0,
        identity: 0.0,
    });
    for i in 0..n {
        assert!((ng.w[i] - ls[i]).abs() < 1e-9, "w{i}: {} vs {}", ng.w[i], ls[i]);
    }
    assert!((ng.baseline - ls[n]).abs() < 1e-9, "b: {} vs {}", ng.baseline, ls[n]);
    assert_eq!(ng.fisher_rank, 4);
    assert!(ng.fisher_condition.is_finite() && ng.fisher_condition >= 1.0);
}

#[test]
fn with_fewer_episodes_than_columns_the_fisher_is_rank_deficient_but_finite() {
    let mut enac = Enac::new(8, 1);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..4 {
        let phi: Vec<f64> = (0..8).map(|_| StandardNormal.sample(&mut rng)).collect();
        enac.add_episode(&phi, &[0.1 * -0.45], 1.0);
    }
    let ng = enac.solve(RIDGE);
    assert_eq!(ng.fisher_rank, 4);
    assert!(ng.w.iter().all(|w| w.is_finite()));
    assert!(ng.fisher_condition.is_finite());
}
