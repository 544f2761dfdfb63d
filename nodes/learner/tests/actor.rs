//! ∇θ log π of the Gaussian actor against central finite differences (SPEC 3).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use toddler_learner::actor::{Actor, N_POLICY, N_THETA};
use toddler_learner::config::ActorConfig;

fn check(analytic: &[f64; N_POLICY], f: impl Fn(&[f64; N_THETA]) -> f64, theta: &[f64; N_THETA]) {
    for j in 0..N_POLICY {
        let h = 1e-5 * (1.0 + theta[j].abs());
        let (mut up, mut down) = (*theta, *theta);
        up[j] += h;
        down[j] -= h;
        let fd = (f(&up) - f(&down)) / (2.0 * h);
        let scale = analytic[j].abs().max(fd.abs()).max(1e-300);
        assert!(
            (analytic[j] - fd).abs() <= 1e-6 * scale || (analytic[j] == 0.0 && fd.abs() < 1e-9),
            "θ{j}: analytic {} vs finite difference {fd}",
            analytic[j]
        );
    }
    // θ9 is the critic's weight: the policy does not depend on it.
    let mut t9 = *theta;
    t9[8] += 1.0;
    assert_eq!(f(theta), f(&t9));
}

#[test]
fn grad_log_pi_matches_central_differences() {
    let cfg = ActorConfig {
        sigma_feedback: [0.02, 0.03, 0.05, 0.02, 0.1, 0.02],
        sigma_posture: [0.05, 0.08],
        ..ActorConfig::default()
    };
    let actor = Actor::new(&cfg);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let theta = [0.43, 1.01, -11.8, 21.7, 3.24, 3.82, -0.61, 0.18, -12.8];
    let x = [0.49, 0.51, 0.83, 0.83, 0.40, 0.60, 0.51, 0.49, 0.5, 0.5, 0.0, 0.0];
    for _ in 0..5 {
        let u = actor.sample_feedback(&theta, &x, &mut rng);
        let mut g = [0.0; N_POLICY];
        actor.add_grad_log_pi_feedback(&theta, &x, &u, &mut g);
        assert!(g[..6].iter().any(|v| v.abs() > 1.0), "non-trivial gradient {g:?}");
        assert_eq!(g[6..], [0.0, 0.0]);
        check(&g, |t| actor.log_pi_feedback(t, &x, &u), &theta);

        let up = actor.sample_posture(&theta, &mut rng);
        let mut g = [0.0; N_POLICY];
        actor.add_grad_log_pi_posture(&theta, &up, &mut g);
        assert_eq!(g[..6], [0.0; 6]);
        check(&g, |t| actor.log_pi_posture(t, &up), &theta);
    }
}

#[test]
fn zero_sigma_terms_are_deterministic_and_carry_no_gradient() {
    let actor = Actor::new(&ActorConfig {
        sigma_feedback: [0.0; 6],
        sigma_posture: [0.0, 0.05],
        ..Default::default()
    });
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let theta = ActorConfig::default().initial_theta;
    let x = [0.5; 12];
    let u = actor.sample_feedback(&theta, &x, &mut rng);
    assert_eq!(u, Actor::mean_feedback(&theta, &x));
    let mut g = [0.0; N_POLICY];
    actor.add_grad_log_pi_feedback(&theta, &x, &u, &mut g);
    assert_eq!(g, [0.0; N_POLICY]);
    let up = actor.sample_posture(&theta, &mut rng);
    assert_eq!(up[0], theta[6]);
    assert_ne!(up[1], theta[7]);
}
