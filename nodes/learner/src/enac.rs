//! Episodic Natural Actor-Critic (paper Schema 1, Eq. 21–29; Peters 2007), on a
//! generic episodic problem: each episode contributes φ = Σ_t ∇θ log π(U_t|X_t),
//! the critic's terminal-state basis values and its return R.
//!
//! The regression columns are [φ (n_params), terminal basis (n_terminal)]; w holds the
//! natural gradient in its first n_params entries and the terminal weights (θ9 for the
//! walker) after them. The step uses only the policy block.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::config::StepRule;

/// Ridge regularisation of a matrix A before its pseudo-inverse:
/// A + diag·diag(A) + identity·I.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ridge {
    pub diag: f64,
    pub identity: f64,
}

/// Schema 1's sufficient statistics, summed over all episodes (optionally with
/// forgetting). Stored as plain vectors (row-major F) so they serialise exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Enac {
    n_params: usize,
    n_terminal: usize,
    /// Fisher matrix F = ⟨φφᵀ⟩.
    fisher: Vec<f64>,
    /// Vanilla gradient g = ⟨φ R⟩.
    g: Vec<f64>,
    /// Eligibility ψ = ⟨φ⟩.
    eligibility: Vec<f64>,
    /// General reward r̄ = ⟨R⟩.
    r_sum: f64,
    /// M, the (forgetting-weighted) number of episodes in the sums.
    m: f64,
    /// Episodes added since the start, unweighted.
    episodes: u64,
}

/// The natural gradient of the current statistics.
#[derive(Clone, Debug)]
pub struct NaturalGradient {
    /// w = F⁻¹(g − ψ b); policy entries first, then the terminal-basis weights.
    pub w: Vec<f64>,
    /// b, the eNAC baseline (the value of the start state).
    pub baseline: f64,
    /// Numerical rank of the raw (unregularised) F.
    pub fisher_rank: u32,
    /// Condition number σ_max/σ_min of the regularised F that is inverted.
    pub fisher_condition: f64,
    /// F̄ = regularised F / M, policy block: the per-episode Fisher for step sizes.
    pub fisher_bar: DMatrix<f64>,
}

impl Enac {
    pub fn new(n_params: usize, n_terminal: usize) -> Self {
        let n = n_params + n_terminal;
        Self {
            n_params,
            n_terminal,
            fisher: vec![0.0; n * n],
            g: vec![0.0; n],
            eligibility: vec![0.0; n],
            r_sum: 0.0,
            m: 0.0,
            episodes: 0,
        }
    }

    fn n(&self) -> usize {
        self.n_params + self.n_terminal
    }

    /// Episodes added so far (not weighted by forgetting).
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// Adds one episode to the sums of Schema 1.
    pub fn add_episode(&mut self, phi: &[f64], terminal: &[f64], ret: f64) {
        assert_eq!(phi.len(), self.n_params, "φ has one entry per policy parameter");
        assert_eq!(terminal.len(), self.n_terminal, "one value per terminal basis function");
        let n = self.n();
        let x: Vec<f64> = phi.iter().chain(terminal).copied().collect();
        for i in 0..n {
            for j in 0..n {
                self.fisher[i * n + j] += x[i] * x[j];
            }
            self.g[i] += x[i] * ret;
            self.eligibility[i] += x[i];
        }
        self.r_sum += ret;
        self.m += 1.0;
        self.episodes += 1;
    }

    /// Multiplies every sum by λ (1 = keep all history, as the paper).
    pub fn forget(&mut self, lambda: f64) {
        for v in self.fisher.iter_mut().chain(&mut self.g).chain(&mut self.eligibility) {
            *v *= lambda;
        }
        self.r_sum *= lambda;
        self.m *= lambda;
    }

    /// Schema 1:
    ///   Q = M⁻¹ (1 + ψᵀ (M F − ψψᵀ)⁻¹ ψ),
    ///   b = Q (r̄ − ψᵀ F⁻¹ g),
    ///   w = F⁻¹ (g − ψ b)                (Eq. 24–25: the natural gradient).
    /// Both inverses are SVD pseudo-inverses of the ridged matrices ([`Ridge`]): F is
    /// rank-deficient until M exceeds the number of columns.
    pub fn solve(&self, ridge: Ridge) -> NaturalGradient {
        let n = self.n();
        let f = DMatrix::from_row_slice(n, n, &self.fisher);
        let g = DVector::from_column_slice(&self.g);
        let psi = DVector::from_column_slice(&self.eligibility);
        let m = self.m.max(f64::MIN_POSITIVE);

        let raw = f.clone().svd(false, false).singular_values;
        let tol = raw.max() * n as f64 * f64::EPSILON;
        let fisher_rank = raw.iter().filter(|s| **s > tol).count() as u32;

        let f_r = regularise(&f, ridge);
        let sv = f_r.clone().svd(false, false).singular_values;
        let fisher_condition = sv.max() / sv.min();
        let f_inv = pseudo_inverse(f_r.clone());
        let a_inv = pseudo_inverse(regularise(&(&f * m - &psi * psi.transpose()), ridge));

        let q = (1.0 + psi.dot(&(&a_inv * &psi))) / m;
        let baseline = q * (self.r_sum - psi.dot(&(&f_inv * &g)));
        let w = &f_inv * (g - &psi * baseline);
        let p = self.n_params;
        NaturalGradient {
            w: w.iter().copied().collect(),
            baseline,
            fisher_rank,
            fisher_condition,
            fisher_bar: f_r.view((0, 0), (p, p)) / m,
        }
    }

    /// The vanilla ("normal", Eq. 20) policy gradient with the mean return as
    /// baseline: (g − ψ r̄/M) / M, policy entries only. For comparisons.
    pub fn vanilla_gradient(&self) -> Vec<f64> {
        let m = self.m.max(f64::MIN_POSITIVE);
        (0..self.n_params)
            .map(|i| (self.g[i] - self.eligibility[i] * self.r_sum / m) / m)
            .collect()
    }
}

fn regularise(a: &DMatrix<f64>, ridge: Ridge) -> DMatrix<f64> {
    let mut r = a.clone();
    for i in 0..a.nrows() {
        r[(i, i)] += ridge.diag * a[(i, i)].abs() + ridge.identity;
    }
    r
}

fn pseudo_inverse(a: DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let svd = a.svd(true, true);
    let tol = svd.singular_values.max() * n as f64 * f64::EPSILON;
    svd.pseudo_inverse(tol).expect("tolerance is non-negative")
}

impl StepRule {
    /// Δθ for the policy entries of w, with the step size multiplied by `scale`
    /// (the update rule's decay):
    /// - `Alpha`: Δθ = α w (Eq. 25);
    /// - `Normalised`: Δθ = ε w / √(wᵀ F̄ w), zero when wᵀF̄w is not positive;
    /// - `Capped`: Δθ_i = clamp(α w_i, −cap, cap).
    pub fn delta(&self, w: &[f64], fisher_bar: &DMatrix<f64>, scale: f64) -> Vec<f64> {
        match *self {
            StepRule::Alpha { alpha } => w.iter().map(|w| scale * alpha * w).collect(),
            StepRule::Normalised { epsilon } => {
                let wv = DVector::from_column_slice(w);
                let norm2 = wv.dot(&(fisher_bar * &wv));
                if norm2 > 0.0 && norm2.is_finite() {
                    let k = scale * epsilon / norm2.sqrt();
                    w.iter().map(|w| k * w).collect()
                } else {
                    vec![0.0; w.len()]
                }
            }
            StepRule::Capped { alpha, cap } => w.iter().map(|w| (scale * alpha * w).clamp(-cap, cap)).collect(),
        }
    }
}
