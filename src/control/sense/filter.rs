//! A first-order low-pass coefficient shared by the controller (trolley acceleration) and
//! the load-cell filter; kept apart so that neither imports the other.

/// A first-order filter coefficient 1 - exp(-dt / tc), cached for the last dt (the cycle
/// period almost always repeats, so exp runs once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrder {
    dt: f64,
    alpha: f64,
}

impl FirstOrder {
    pub const fn new() -> Self {
        Self {
            dt: f64::NAN,
            alpha: 1.0,
        }
    }

    /// 1 - exp(-dt / tc) (1 when tc is 0).
    pub fn get(&mut self, dt: f64, tc: f64) -> f64 {
        if dt != self.dt {
            self.dt = dt;
            self.alpha = if tc > 0.0 {
                1.0 - (-dt / tc).exp()
            } else {
                1.0
            };
        }
        self.alpha
    }
}

impl Default for FirstOrder {
    fn default() -> Self {
        Self::new()
    }
}
