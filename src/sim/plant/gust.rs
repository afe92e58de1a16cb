//! A horizontal force pulse on the payload (wind gust) and the RK4 step that includes it.
//!
//! The force acts at the payload centre of mass, so it adds F/m to x'' and nothing to the
//! rotation. The model's own `accelerations` gives the cable and gravity terms; this module
//! only adds the external force, leaving `NonlinearModel` unchanged.

use crate::model::{Hoist, NonlinearModel, State, Trolley};

use super::scenario::{GustSection, GustShape};

/// A gust: force over time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gust {
    pub start: f64,
    pub duration: f64,
    pub force: f64,
    pub shape: GustShape,
}

impl From<&GustSection> for Gust {
    fn from(g: &GustSection) -> Self {
        Self {
            start: g.start,
            duration: g.duration,
            force: g.force,
            shape: g.shape,
        }
    }
}

impl Gust {
    /// Horizontal force at time `t` [N].
    pub fn force_at(&self, t: f64) -> f64 {
        let tau = t - self.start;
        if tau < 0.0 || tau > self.duration {
            return 0.0;
        }
        match self.shape {
            GustShape::Rectangle => self.force,
            GustShape::HalfSine => self.force * (std::f64::consts::PI * tau / self.duration).sin(),
        }
    }

    /// End of the gust [s].
    pub fn end(&self) -> f64 {
        self.start + self.duration
    }
}

/// One RK4 step of the model with an extra horizontal force `force` [N] on the payload
/// (constant over the step): [`NonlinearModel::step_with_force`], the model's one RK4.
pub fn step_with_force(
    m: &NonlinearModel,
    s: &mut State,
    trolley: Trolley,
    hoist: Hoist,
    force: f64,
    dt: f64,
) {
    m.step_with_force(s, trolley, hoist, force, dt);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::CraneParams;

    #[test]
    fn zero_force_matches_the_model_step() {
        let m = NonlinearModel::new(CraneParams::default(), 50e3).unwrap();
        let mut a = m.equilibrium(0.0, 25.0);
        let mut b = a;
        let tr = Trolley {
            position: 0.0,
            velocity: 0.3,
            acceleration: 0.5,
        };
        let ho = Hoist {
            length: 25.0,
            rate: 1.0,
        };
        for _ in 0..100 {
            m.step(&mut a, tr, ho, 1e-3);
            step_with_force(&m, &mut b, tr, ho, 0.0, 1e-3);
        }
        assert!((a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12);
    }

    #[test]
    fn gust_impulse_sets_the_payload_swinging() {
        // A 5 kN, 2 s rectangular push on 50 t: impulse 10 kN s -> about 0.2 m/s.
        let m = NonlinearModel::new(CraneParams::default(), 50e3).unwrap();
        let g = Gust {
            start: 0.0,
            duration: 2.0,
            force: 5e3,
            shape: GustShape::Rectangle,
        };
        let mut s = m.equilibrium(0.0, 25.0);
        let mut peak: f64 = 0.0;
        for k in 0..20_000 {
            let t = k as f64 * 1e-3;
            step_with_force(
                &m,
                &mut s,
                Trolley::at_rest(0.0),
                Hoist::fixed(25.0),
                g.force_at(t + 0.5e-3),
                1e-3,
            );
            peak = peak.max(s.x.abs());
        }
        // Free pendulum after an impulse: amplitude ~ v / omega, omega ~ 0.6 rad/s.
        assert!(peak > 0.15 && peak < 0.6, "{peak}");
        assert_eq!(g.force_at(3.0), 0.0);
    }
}
