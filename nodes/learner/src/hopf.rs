//! Rhythm/pattern layer: four coupled Hopf cells (paper Eq. 1–3, SPEC 2.1).
//!
//! Cell order (as in `CpgState.msg`): 0 left flexor, 1 left extensor, 2 right flexor,
//! 3 right extensor. Coupling a_ij = −1 between the two cells of one leg
//! (ipsilateral: anti-phase) and +1 between a cell and the opposite-kind cell of the
//! other leg (contralateral LF↔RE, LE↔RF: in phase). Hence LF and RF are in
//! anti-phase: the two legs alternate.

use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

use crate::config::{FastHalf, HopfConfig};

pub const LEFT_FLEXOR: usize = 0;
pub const LEFT_EXTENSOR: usize = 1;
pub const RIGHT_FLEXOR: usize = 2;
pub const RIGHT_EXTENSOR: usize = 3;

/// a_ij of Eq. 2 (row i receives from column j).
pub const COUPLING: [[f64; 4]; 4] = [
    [0.0, -1.0, 0.0, 1.0],
    [-1.0, 0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0, -1.0],
    [1.0, 0.0, -1.0, 0.0],
];

/// The fixed parameters of the four cells, in the units the equations use.
#[derive(Clone, Debug)]
pub struct Hopf {
    a: f64,
    m: f64,
    /// ω_up, ω_down in Hz; Eq. 3 multiplies by 2π.
    omega_up: f64,
    omega_down: f64,
    /// +gain for Eq. 3 as printed, −gain for the text's reading.
    switch: f64,
    /// a_ij; [`COUPLING`] for the network, zeros for isolated cells.
    pub coupling: [[f64; 4]; 4],
}

/// State (z_i, s_i) of the four cells; z_i is the output.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HopfState {
    pub z: [f64; 4],
    pub s: [f64; 4],
}

impl Hopf {
    pub fn new(cfg: &HopfConfig) -> Self {
        let sign = match cfg.fast_half {
            FastHalf::Printed => 1.0,
            FastHalf::Text => -1.0,
        };
        Self {
            a: cfg.a,
            m: cfg.m,
            omega_up: cfg.up_down_ratio * cfg.omega_down_hz,
            omega_down: cfg.omega_down_hz,
            switch: sign * cfg.switch_gain,
            coupling: COUPLING,
        }
    }

    /// A state on the network's limit cycle (z = ±√m, s = 0) with the legs in
    /// anti-phase, so an episode starts walking at once instead of after a transient.
    pub fn start_state(&self) -> HopfState {
        let r = self.m.sqrt();
        HopfState {
            z: [r, -r, -r, r],
            s: [0.0; 4],
        }
    }

    /// Eq. 3: ω_i = 2π (ω_up / (1 + e^(−100 s_i)) + ω_down / (1 + e^(100 s_i)))
    /// (the sign inside the exponentials flipped for [`FastHalf::Text`]).
    #[inline]
    pub fn omega(&self, s: f64) -> f64 {
        let up = 1.0 / (1.0 + (-self.switch * s).exp());
        TAU * (self.omega_up * up + self.omega_down * (1.0 - up))
    }

    /// Eq. 1: dz_i/dt = a (m − z_i² − s_i²) z_i − ω_i s_i and
    /// Eq. 2: ds_i/dt = a (m − z_i² − s_i²) s_i + ω_i z_i + Σ_j a_ij s_j
    /// (the standard Hopf bracket; the PDF's "+ s²" is an extraction error, SPEC 2.1).
    #[inline]
    fn derivative(&self, x: &HopfState) -> HopfState {
        let mut d = HopfState {
            z: [0.0; 4],
            s: [0.0; 4],
        };
        for i in 0..4 {
            let (z, s) = (x.z[i], x.s[i]);
            let radial = self.a * (self.m - z * z - s * s);
            let w = self.omega(s);
            let mut coupled = 0.0;
            for j in 0..4 {
                coupled += self.coupling[i][j] * x.s[j];
            }
            d.z[i] = radial * z - w * s;
            d.s[i] = radial * s + w * z + coupled;
        }
        d
    }

    /// One classical fourth-order Runge–Kutta step of length `dt`.
    pub fn step(&self, x: &mut HopfState, dt: f64) {
        let add = |x: &HopfState, k: &HopfState, h: f64| {
            let mut y = *x;
            for i in 0..4 {
                y.z[i] += h * k.z[i];
                y.s[i] += h * k.s[i];
            }
            y
        };
        let k1 = self.derivative(x);
        let k2 = self.derivative(&add(x, &k1, dt / 2.0));
        let k3 = self.derivative(&add(x, &k2, dt / 2.0));
        let k4 = self.derivative(&add(x, &k3, dt));
        for i in 0..4 {
            x.z[i] += dt / 6.0 * (k1.z[i] + 2.0 * k2.z[i] + 2.0 * k3.z[i] + k4.z[i]);
            x.s[i] += dt / 6.0 * (k1.s[i] + 2.0 * k2.s[i] + 2.0 * k3.s[i] + k4.s[i]);
        }
    }
}
