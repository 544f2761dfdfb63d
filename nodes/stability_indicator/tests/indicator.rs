//! Golden values of Eq. 30 and the fall rule, computed by hand from SPEC section 5.

use toddler_msgs::ros::Time;
use toddler_stability::reward::{r_acc, r_distance, r_height, to_nao_units};
use toddler_stability::{IndicatorConfig, Sample, StabilityIndicator};

fn sample(step: u32, acc_x: f64, acc_y: f64, h: f64, s: f64, tilt: f64) -> Sample {
    Sample {
        stamp: Time::from_nanos(step as u64 * 10_000_000),
        acc_x,
        acc_y,
        com_height: h,
        distance: s,
        tilt,
    }
}

#[test]
fn nao_units_map_9_8_to_70() {
    assert_eq!(to_nao_units(9.8), 70.0);
    assert_eq!(to_nao_units(-4.9), -35.0);
}

#[test]
fn eq30_terms_at_known_inputs() {
    assert_eq!(r_height(0.27, 0.27), 1.0);
    assert!((r_height(0.28, 0.27) - (0.25f64).exp()).abs() < 1e-12);
    assert_eq!(r_acc(0.0, 0.0), 4.0);
    // accX = 10π/2 -> cos = 0; accY = 22π -> cos = -1
    assert!((r_acc(5.0 * std::f64::consts::PI, 22.0 * std::f64::consts::PI) - (-2.0)).abs() < 1e-12);
    assert_eq!(r_distance(0.5), 1.0);
}

#[test]
fn standing_still_scores_the_spec_value() {
    // SPEC 10.7: a settled stance leaning 0.105 rad gives accX ≈ -7.3 NAO units,
    // AR ≈ 1 + 2cos(0.73) + 2 = 4.49.
    let mut ind = StabilityIndicator::new(IndicatorConfig::default());
    let ax = -7.3 * 9.8 / 70.0;
    for k in 0..100 {
        let r = ind.on_sample(&sample(k, ax, 0.0, 0.27, 0.0, 0.1));
        assert!(!r.fell);
    }
    let sum = ind.summary(Time::default());
    assert_eq!(sum.steps, 100);
    assert!(
        (sum.ar - (1.0 + 2.0 * (0.73f64).cos() + 2.0)).abs() < 1e-9,
        "{}",
        sum.ar
    );
    assert!(!sum.fell);
}

#[test]
fn the_raw_paper_rule_trips_on_one_spike_the_filtered_rule_does_not() {
    let spike = 30.0 * 9.8 / 70.0; // 30 NAO units for one 10 ms sample
    let run = |cfg: IndicatorConfig| {
        let mut ind = StabilityIndicator::new(cfg);
        ind.on_sample(&sample(0, 0.0, 0.0, 0.27, 0.0, 0.0));
        ind.on_sample(&sample(1, spike, 0.0, 0.27, 0.0, 0.0))
    };
    let raw = run(IndicatorConfig::paper());
    assert!(raw.fell);
    assert_eq!(raw.fall_reason, "acc_x");
    assert_eq!(raw.r_acc, 0.0);
    let filtered = run(IndicatorConfig::default());
    assert!(!filtered.fell);
    // τ = 0.1 s, dt = 0.01 s: y = 30 · 0.01/0.11
    assert!((filtered.acc_x - 30.0 * 0.01 / 0.11).abs() < 1e-9);
}

#[test]
fn sustained_lean_and_geometry_trip_the_rule() {
    let mut ind = StabilityIndicator::new(IndicatorConfig::default());
    let lean = 40.0 * 9.8 / 70.0;
    let mut fell_at = None;
    ind.on_sample(&sample(0, 0.0, 0.0, 0.27, 0.0, 0.0));
    for k in 1..100 {
        if ind.on_sample(&sample(k, lean, 0.0, 0.27, 0.0, 0.3)).fell {
            fell_at = Some(k);
            break;
        }
    }
    // after j leaning samples the filter reads 40·(1 − (10/11)^j), ≥ 25 first at j = 11
    assert_eq!(fell_at, Some(11));
    let mut ind = StabilityIndicator::new(IndicatorConfig::default());
    assert_eq!(
        ind.on_sample(&sample(0, 0.0, 0.0, 0.10, 0.0, 0.0)).fall_reason,
        "height"
    );
    let mut ind = StabilityIndicator::new(IndicatorConfig::default());
    assert_eq!(ind.on_sample(&sample(0, 0.0, 0.0, 0.27, 0.0, 0.9)).fall_reason, "tilt");
}

#[test]
fn h_init_is_the_first_sample_of_each_episode_and_distance_pays() {
    let mut ind = StabilityIndicator::new(IndicatorConfig::default());
    ind.on_sample(&sample(0, 0.0, 0.0, 0.30, 0.0, 0.0));
    let r = ind.on_sample(&sample(1, 0.0, 0.0, 0.30, 0.25, 0.0));
    assert_eq!(
        (r.r_height, r.r_acc, r.r_distance, r.r, r.step),
        (1.0, 4.0, 0.5, 5.5, 1)
    );
    ind.begin_episode(7, 0);
    let r = ind.on_sample(&sample(0, 0.0, 0.0, 0.26, 0.0, 0.0));
    assert_eq!((r.episode, r.step, r.r_height), (7, 0, 1.0));
}

#[test]
fn discounted_return_uses_gamma() {
    let cfg = IndicatorConfig {
        gamma: 0.5,
        ..IndicatorConfig::default()
    };
    let mut ind = StabilityIndicator::new(cfg);
    for k in 0..3 {
        ind.on_sample(&sample(k, 0.0, 0.0, 0.27, 0.0, 0.0));
    }
    let s = ind.summary(Time::default());
    assert!((s.discounted_return - 5.0 * (1.0 + 0.5 + 0.25)).abs() < 1e-12);
    assert_eq!(s.ar, 5.0);
}

#[test]
fn the_summary_carries_each_steps_reward_as_sent_and_a_new_episode_starts_empty() {
    let mut ind = StabilityIndicator::new(IndicatorConfig::default());
    let sent: Vec<f64> = (0..4)
        .map(|k| {
            ind.on_sample(&sample(
                k,
                0.3 * k as f64,
                0.0,
                0.27 - 0.01 * k as f64,
                0.1 * k as f64,
                0.0,
            ))
            .r
        })
        .collect();
    let s = ind.summary(Time::default());
    assert_eq!(s.rewards, sent, "bit for bit, in step order");
    assert!(
        sent.windows(2).any(|w| w[0] != w[1]),
        "the steps' rewards differ: {sent:?}"
    );
    ind.begin_episode(1, 0);
    assert!(ind.summary(Time::default()).rewards.is_empty());
}

#[test]
fn a_raw_reading_beyond_the_thresholds_the_filter_absorbs_is_scored_as_chosen() {
    let spike = 63.0 * 9.8 / 70.0; // 63 NAO units for one sample: 2cos(6.3) ≈ 2
    let run = |cfg: IndicatorConfig| {
        let mut ind = StabilityIndicator::new(cfg);
        ind.on_sample(&sample(0, 0.0, 0.0, 0.27, 0.0, 0.0));
        ind.on_sample(&sample(1, spike, 0.0, 0.27, 0.0, 0.0))
    };
    let cosine = run(IndicatorConfig::default());
    assert!(!cosine.fell, "the low-passed rule absorbs one spike");
    assert!(
        (cosine.r_acc - (2.0 * (6.3f64).cos() + 2.0)).abs() < 1e-9,
        "{}",
        cosine.r_acc
    );
    let zero = run(IndicatorConfig {
        r_acc_zero_beyond_thresholds: true,
        ..IndicatorConfig::default()
    });
    assert!(!zero.fell);
    assert_eq!(zero.r_acc, 0.0, "outside Eq. 30's domain");
    assert_eq!(zero.r_height, cosine.r_height);
}
