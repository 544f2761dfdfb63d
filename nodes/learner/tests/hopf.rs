//! SPEC 2.1 limit-cycle checks of the Hopf layer (issue 4, first "Show" item).

use std::f64::consts::{PI, TAU};
use toddler_learner::config::{FastHalf, HopfConfig};
use toddler_learner::hopf::{Hopf, HopfState, LEFT_EXTENSOR, LEFT_FLEXOR, RIGHT_EXTENSOR, RIGHT_FLEXOR};

const DT: f64 = 0.001;

fn isolated(cfg: &HopfConfig) -> Hopf {
    let mut h = Hopf::new(cfg);
    h.coupling = [[0.0; 4]; 4];
    h
}

/// Runs `seconds` and returns z of every cell at every step.
fn run(h: &Hopf, x: &mut HopfState, seconds: f64) -> Vec<[f64; 4]> {
    (0..(seconds / DT).round() as usize)
        .map(|_| {
            h.step(x, DT);
            x.z
        })
        .collect()
}

/// Indices where z crosses zero upwards.
fn upward_crossings(z: &[f64]) -> Vec<f64> {
    (1..z.len())
        .filter(|&i| z[i - 1] < 0.0 && z[i] >= 0.0)
        .map(|i| (i - 1) as f64 + z[i - 1] / (z[i - 1] - z[i]))
        .collect()
}

/// Mean durations (s) of the rising (min → max) and falling (max → min) halves of z.
fn half_periods(z: &[f64]) -> (f64, f64) {
    let ext: Vec<(usize, bool)> = (1..z.len() - 1)
        .filter_map(|i| {
            if z[i] > z[i - 1] && z[i] >= z[i + 1] {
                Some((i, true))
            } else if z[i] < z[i - 1] && z[i] <= z[i + 1] {
                Some((i, false))
            } else {
                None
            }
        })
        .collect();
    let (mut rise, mut fall) = (vec![], vec![]);
    for p in ext.windows(2) {
        let d = (p[1].0 - p[0].0) as f64 * DT;
        if p[1].1 { rise.push(d) } else { fall.push(d) }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    (mean(&rise), mean(&fall))
}

#[test]
fn isolated_cell_converges_to_amplitude_sqrt_m_from_any_nonzero_start() {
    for m in [1.0, 2.25] {
        let cfg = HopfConfig {
            m,
            ..HopfConfig::default()
        };
        let h = isolated(&cfg);
        for (z0, s0) in [(0.01, 0.0), (0.0, -0.01), (2.0, -1.5), (-0.5, 3.0), (1e-4, 1e-4)] {
            let mut x = HopfState { z: [z0; 4], s: [s0; 4] };
            run(&h, &mut x, 8.0);
            let r = (x.z[0] * x.z[0] + x.s[0] * x.s[0]).sqrt();
            // RK4 at 1 ms keeps the radius to ~1e-5 through the fast ω switch.
            assert!((r - m.sqrt()).abs() < 1e-4, "m = {m}, start ({z0}, {s0}): radius {r}");
        }
    }
}

#[test]
fn rising_half_is_five_times_faster_than_falling_half() {
    let cfg = HopfConfig::default();
    assert_eq!(cfg.fast_half, FastHalf::Text);
    let h = isolated(&cfg);
    let mut x = h.start_state();
    run(&h, &mut x, 3.0);
    let z: Vec<f64> = run(&h, &mut x, 5.0).iter().map(|z| z[0]).collect();
    let (rise, fall) = half_periods(&z);
    let ratio = rise / fall;
    assert!(
        (ratio - 0.2).abs() <= 0.02,
        "rise {rise} s, fall {fall} s, ratio {ratio}"
    );
    // The period is half a turn at each frequency: 1/(2 ω_up) + 1/(2 ω_down).
    let expected = 0.5 / (5.0 * cfg.omega_down_hz) + 0.5 / cfg.omega_down_hz;
    assert!(
        ((rise + fall) - expected).abs() < 0.02 * expected,
        "period {} vs {expected}",
        rise + fall
    );

    // Eq. 3 as printed runs the other way: z falls fast.
    let h = isolated(&HopfConfig {
        fast_half: FastHalf::Printed,
        ..cfg
    });
    let mut x = h.start_state();
    run(&h, &mut x, 3.0);
    let z: Vec<f64> = run(&h, &mut x, 5.0).iter().map(|z| z[0]).collect();
    let (rise, fall) = half_periods(&z);
    assert!(
        (fall / rise - 0.2).abs() <= 0.02,
        "printed: rise {rise} s, fall {fall} s"
    );
}

#[test]
fn network_legs_are_in_anti_phase_on_the_limit_cycle() {
    for fast_half in [FastHalf::Text, FastHalf::Printed] {
        let h = Hopf::new(&HopfConfig {
            fast_half,
            ..HopfConfig::default()
        });
        // Start off the cycle and away from the anti-phase pattern.
        let mut x = HopfState {
            z: [0.3, 0.1, -0.2, 0.05],
            s: [0.0, 0.2, 0.1, -0.1],
        };
        run(&h, &mut x, 20.0);
        let zs = run(&h, &mut x, 10.0);
        let cell = |c: usize| upward_crossings(&zs.iter().map(|z| z[c]).collect::<Vec<_>>());
        let (lf, rf) = (cell(LEFT_FLEXOR), cell(RIGHT_FLEXOR));
        let period = (lf[lf.len() - 1] - lf[0]) / (lf.len() - 1) as f64;
        let phase = |a: &[f64], b: &[f64]| {
            // Phase of b's first crossing after a's first, in rad.
            let t = b.iter().find(|&&t| t > a[0]).unwrap() - a[0];
            TAU * t / period
        };
        let lr = phase(&lf, &rf);
        assert!((lr - PI).abs() < 0.1, "{fast_half:?}: left/right phase {lr} rad");
        // Within a leg the cells are in anti-phase too, across legs LF/RE in phase:
        // sign patterns of z at any instant, away from the zero crossings.
        for z in zs.iter().filter(|z| z[LEFT_FLEXOR].abs() > 0.5) {
            assert!(z[LEFT_FLEXOR] * z[LEFT_EXTENSOR] < 0.0);
            assert!(z[LEFT_FLEXOR] * z[RIGHT_EXTENSOR] > 0.0);
        }
        let amp = zs.iter().map(|z| z[LEFT_FLEXOR].abs()).fold(0.0, f64::max);
        assert!((0.9..1.3).contains(&amp), "network amplitude {amp}");
    }
}
