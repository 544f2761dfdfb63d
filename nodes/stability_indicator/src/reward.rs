//! The immediate reward of the stability indicator (paper Eq. 30).

/// Standard gravity in m/s^2, the 70-unit mark of NAO's accelerometer.
pub const G: f64 = 9.8;
/// NAO accelerometer units per g: ±70 ↔ ±9.8 m/s^2 (paper, section 2.4).
pub const NAO_UNITS_PER_G: f64 = 70.0;

/// Converts an acceleration in m/s^2 to NAO accelerometer units.
pub fn to_nao_units(acc: f64) -> f64 {
    acc * NAO_UNITS_PER_G / G
}

/// The three terms of Eq. 30 and their sum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reward {
    pub r_height: f64,
    pub r_acc: f64,
    pub r_distance: f64,
}

impl Reward {
    /// r = r_height + r_acc + r_distance (Eq. 30).
    pub fn total(&self) -> f64 {
        self.r_height + self.r_acc + self.r_distance
    }
}

/// Eq. 30, first term: r_height = e^(25 (H − H_init)), H the centre-of-mass
/// height (m) and H_init its value at the initial standing pose.
pub fn r_height(h: f64, h_init: f64) -> f64 {
    (25.0 * (h - h_init)).exp()
}

/// Eq. 30, second term: r_acc = 2 cos(accX/10) + 2 cos(accY/22), accX and
/// accY in NAO units. Only evaluated while the robot is not falling.
pub fn r_acc(acc_x: f64, acc_y: f64) -> f64 {
    2.0 * (acc_x / 10.0).cos() + 2.0 * (acc_y / 22.0).cos()
}

/// Eq. 30, third term: r_distance = 2 S, S the distance walked so far (m).
pub fn r_distance(s: f64) -> f64 {
    2.0 * s
}

/// Eq. 30 for one control step.
pub fn reward(h: f64, h_init: f64, acc_x: f64, acc_y: f64, s: f64) -> Reward {
    Reward {
        r_height: r_height(h, h_init),
        r_acc: r_acc(acc_x, acc_y),
        r_distance: r_distance(s),
    }
}
