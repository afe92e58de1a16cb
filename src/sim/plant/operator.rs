//! The operator's program turned into a timetable: trolley acceleration demand, hoist
//! target and mass changes as functions of time.
//!
//! A travel is a trapezoidal speed profile (accelerate, cruise, decelerate); its phase
//! boundaries are rounded to the program's time quantum so that a controller or PLC cycling
//! at a divisor of the quantum sees each phase change exactly on a cycle boundary (a
//! deceleration phase cut short by one cycle would leave the trolley creeping forever).

use super::scenario::{OperatorSection, Step};

/// A planned trolley move.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TravelPlan {
    /// +1 or -1.
    sign: f64,
    acceleration: f64,
    /// Duration of the acceleration (and of the deceleration) phase [s].
    t_acc: f64,
    /// Duration of the cruise phase [s].
    t_cruise: f64,
}

impl TravelPlan {
    fn new(distance: f64, speed: f64, acceleration: f64, quantum: f64) -> Option<Self> {
        let d = distance.abs();
        if d == 0.0 {
            return None;
        }
        // Round the acceleration phase to the quantum, then shorten the cruise so the
        // distance comes out exact: the cruise speed changes by well under 1 %.
        let t_acc_ideal = (speed / acceleration).min((d / acceleration).sqrt());
        let t_acc = ((t_acc_ideal / quantum).round() * quantum).max(quantum);
        let v = acceleration * t_acc;
        let rest = d - v * t_acc; // distance left for the cruise
        let t_cruise = if rest > 0.0 {
            (rest / v / quantum).round() * quantum
        } else {
            0.0
        };
        // Scale the acceleration so that 2 * (a t_acc^2 / 2) + a t_acc t_cruise = d exactly.
        let a = d / (t_acc * t_acc + t_acc * t_cruise);
        Some(Self {
            sign: distance.signum(),
            acceleration: a,
            t_acc,
            t_cruise,
        })
    }

    fn duration(&self) -> f64 {
        2.0 * self.t_acc + self.t_cruise
    }

    /// The joystick's speed reference `tau` into the travel [m/s]: the cruise speed from the
    /// start until the deceleration begins, then 0 (released). Through a ramp at the
    /// travel's acceleration this is the trapezoid of [`TravelPlan::demand`]; through any
    /// symmetric ramp it covers the same distance (speed x time held).
    fn speed_reference(&self, tau: f64) -> f64 {
        if tau < 0.0 || tau >= self.t_acc + self.t_cruise {
            0.0
        } else {
            self.sign * self.acceleration * self.t_acc
        }
    }

    fn demand(&self, tau: f64) -> f64 {
        if tau < 0.0 || tau >= self.duration() {
            0.0
        } else if tau < self.t_acc {
            self.sign * self.acceleration
        } else if tau < self.t_acc + self.t_cruise {
            0.0
        } else {
            -self.sign * self.acceleration
        }
    }
}

/// A planned hoist move.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HoistPlan {
    from: f64,
    to: f64,
    speed: f64,
    delay: f64,
}

/// One step of the timetable.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PlannedStep {
    start: f64,
    duration: f64,
    travel: Option<TravelPlan>,
    hoist: Option<HoistPlan>,
    mass: Option<f64>,
    /// The travel is a positioning move.
    positioning: bool,
    /// Sum of the travel distances up to and including this step [m].
    travel_offset: f64,
}

/// What the hoist should do now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoistDemand {
    /// Target unstretched cable length [m].
    pub target: f64,
    /// Speed to get there with [m/s].
    pub speed: f64,
}

/// A positioning travel of the program (see [`OperatorProgram::final_positioning_travel`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositioningTravel {
    /// Time the travel starts [s].
    pub start: f64,
    /// +1 or -1: the direction of travel.
    pub direction: f64,
    /// Its end point (the target) as an offset from the trolley's initial position [m].
    pub target_offset: f64,
}

/// The operator's program as a timetable.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatorProgram {
    steps: Vec<PlannedStep>,
    /// Duration of one pass through the steps [s].
    cycle: f64,
    repeat: bool,
    /// Time the program starts [s].
    initial_length: f64,
}

fn round_up(t: f64, q: f64) -> f64 {
    // Tolerate float noise: 6.0000000001 is 6.0, not 6.01.
    ((t / q) - 1e-9).ceil().max(0.0) * q
}

impl OperatorProgram {
    /// Plans `op` for a hoist starting at `initial_length` whose acceleration limit is
    /// `hoist_acceleration` (used to allow for the hoist's speed ramps).
    pub fn new(op: &OperatorSection, initial_length: f64, hoist_acceleration: f64) -> Self {
        let q = op.time_quantum;
        let mut t = 0.0;
        let mut lo = initial_length;
        let mut offset = 0.0;
        let mut steps = Vec::with_capacity(op.steps.len());
        for s in &op.steps {
            let mut p = Self::plan(s, t, lo, q, hoist_acceleration);
            p.positioning = p.travel.is_some() && (op.positioning || s.positioning);
            offset += s.travel.map_or(0.0, |tr| tr.distance);
            p.travel_offset = offset;
            if let Some(h) = &p.hoist {
                lo = h.to;
            }
            t += p.duration;
            steps.push(p);
        }
        Self {
            steps,
            cycle: t,
            repeat: op.repeat,
            initial_length,
        }
    }

    fn plan(s: &Step, start: f64, lo: f64, q: f64, hoist_acc: f64) -> PlannedStep {
        let travel = s
            .travel
            .and_then(|t| TravelPlan::new(t.distance, t.speed, t.acceleration, q));
        let hoist = s.hoist.map(|h| HoistPlan {
            from: lo,
            to: h.to,
            speed: h.speed,
            delay: h.delay,
        });
        let travel_time = travel.map_or(0.0, |t| t.duration());
        // Constant speed plus one ramp up and one ramp down at the hoist's acceleration.
        let hoist_time = hoist.map_or(0.0, |h| {
            h.delay + (h.to - h.from).abs() / h.speed + h.speed / hoist_acc
        });
        let duration = round_up(s.wait.max(travel_time).max(hoist_time), q);
        PlannedStep {
            start,
            duration,
            travel,
            hoist,
            mass: s.mass,
            positioning: false,
            travel_offset: 0.0,
        }
    }

    /// In positioning mode at `t`, the latest travel that has started, while it is a
    /// positioning move (latched after its own trapezoid ends).
    fn positioning_step(&self, t: f64) -> Option<&PlannedStep> {
        let i = match self.locate(t) {
            Some((i, _)) => i,
            None if t >= 0.0 && !self.repeat => self.steps.len().checked_sub(1)?,
            None => return None,
        };
        self.steps
            .iter()
            .take(i + 1)
            .rev()
            .find(|s| s.travel.is_some())
            .filter(|s| s.positioning)
    }

    /// In positioning mode at `t`, the target as an offset from the trolley's initial
    /// position [m]: the end point of the latest travel that has started, while it is a
    /// positioning move (latched after its own trapezoid ends, so that a controller whose
    /// planned move takes a little longer keeps its target).
    pub fn positioning_target(&self, t: f64) -> Option<f64> {
        // A repeating program returns to where it started each pass.
        self.positioning_step(t).map(|s| s.travel_offset)
    }

    /// In positioning mode at `t`, the cruise speed and acceleration [m/s, m/s^2] of the
    /// travel whose end point [`OperatorProgram::positioning_target`] gives: the limits a
    /// PLC's own positioning runs at.
    pub fn positioning_limits(&self, t: f64) -> Option<(f64, f64)> {
        let travel = self.positioning_step(t)?.travel?;
        Some((travel.acceleration * travel.t_acc, travel.acceleration))
    }

    /// The hoist target and speed of the step running at `t`, announced from the start of
    /// the step (what a PLC that commands the hoist knows before the hoist moves; the
    /// hoist may start later, by the step's hoist delay).
    pub fn announced_hoist(&self, t: f64) -> Option<HoistDemand> {
        let (i, _) = self.locate(t)?;
        let h = self.steps.get(i)?.hoist?;
        Some(HoistDemand {
            target: h.to,
            speed: h.speed,
        })
    }

    /// The program's last travel, when the program does not repeat and that travel is a
    /// positioning move: what a target-mode run is judged against (end error, overshoot).
    /// `None` for a repeating program, whose target changes every pass.
    pub fn final_positioning_travel(&self) -> Option<PositioningTravel> {
        if self.repeat {
            return None;
        }
        let step = self.steps.iter().rev().find(|s| s.travel.is_some())?;
        let travel = step.travel?;
        step.positioning.then_some(PositioningTravel {
            start: step.start,
            direction: travel.sign,
            target_offset: step.travel_offset,
        })
    }

    /// Duration of one pass through the program [s].
    pub fn cycle_duration(&self) -> f64 {
        self.cycle
    }

    /// Whether the program repeats forever.
    pub fn repeats(&self) -> bool {
        self.repeat
    }

    /// Time at which the program is over (infinite for a repeating program) [s].
    pub fn end_time(&self) -> f64 {
        if self.repeat {
            f64::INFINITY
        } else {
            self.cycle
        }
    }

    /// End of the last trolley move of one pass [s] (0 when the program has none).
    pub fn last_travel_end(&self) -> f64 {
        self.steps
            .iter()
            .filter_map(|s| s.travel.map(|t| s.start + t.duration()))
            .fold(0.0, f64::max)
    }

    /// (index of the step running at `t`, time into that step), or `None` after the end.
    fn locate(&self, t: f64) -> Option<(usize, f64)> {
        if t < 0.0 || self.cycle <= 0.0 {
            return None;
        }
        let local = if self.repeat {
            t.rem_euclid(self.cycle)
        } else if t >= self.cycle {
            return None;
        } else {
            t
        };
        let i = self
            .steps
            .iter()
            .position(|s| local < s.start + s.duration)?;
        let s = self.steps.get(i)?;
        Some((i, local - s.start))
    }

    /// Index of the step running at `t` and the pass number, to detect step changes.
    pub fn step_index(&self, t: f64) -> Option<(u64, usize)> {
        let (i, _) = self.locate(t)?;
        let pass = if self.repeat && self.cycle > 0.0 {
            (t / self.cycle).floor().max(0.0) as u64
        } else {
            0
        };
        Some((pass, i))
    }

    /// The mass the step running at `t` sets, if it sets one.
    pub fn mass_at_step(&self, index: usize) -> Option<f64> {
        self.steps.get(index).and_then(|s| s.mass)
    }

    /// The travel running at `t` and the time into it, if one is.
    fn travel_at(&self, t: f64) -> Option<(TravelPlan, f64)> {
        let (i, tau) = self.locate(t)?;
        self.steps.get(i)?.travel.map(|tr| (tr, tau))
    }

    /// Trolley acceleration demand at time `t` [m/s^2].
    pub fn acceleration(&self, t: f64) -> f64 {
        self.travel_at(t).map_or(0.0, |(tr, tau)| tr.demand(tau))
    }

    /// The joystick's trolley speed reference at time `t` [m/s] (see
    /// [`TravelPlan::speed_reference`]): the same program as [`OperatorProgram::acceleration`]
    /// for a PLC whose joystick gives a speed.
    pub fn speed_reference(&self, t: f64) -> f64 {
        self.travel_at(t)
            .map_or(0.0, |(tr, tau)| tr.speed_reference(tau))
    }

    /// What the hoist should do at time `t`.
    pub fn hoist(&self, t: f64) -> HoistDemand {
        let hold = |lo: f64| HoistDemand {
            target: lo,
            speed: 0.0,
        };
        let Some((i, tau)) = self.locate(t) else {
            // After the end (or before the start): hold the last planned length.
            let lo = if t < 0.0 {
                self.initial_length
            } else {
                self.final_length()
            };
            return hold(lo);
        };
        // The length reached before this step: the latest hoist target of earlier steps.
        let before = self
            .steps
            .iter()
            .take(i)
            .filter_map(|s| s.hoist.map(|h| h.to))
            .next_back()
            .unwrap_or(self.initial_length);
        match self.steps.get(i).and_then(|s| s.hoist) {
            Some(h) if tau >= h.delay => HoistDemand {
                target: h.to,
                speed: h.speed,
            },
            _ => hold(before),
        }
    }

    fn final_length(&self) -> f64 {
        self.steps
            .iter()
            .filter_map(|s| s.hoist.map(|h| h.to))
            .next_back()
            .unwrap_or(self.initial_length)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::{HoistMove, Travel};

    fn program(steps: Vec<Step>, repeat: bool) -> OperatorProgram {
        OperatorProgram::new(
            &OperatorSection {
                repeat,
                time_quantum: 0.01,
                positioning: false,
                interface: Default::default(),
                ramp: Default::default(),
                steps,
            },
            15.0,
            1.0,
        )
    }

    fn travel(d: f64) -> Step {
        Step {
            travel: Some(Travel {
                distance: d,
                speed: 3.0,
                acceleration: 0.5,
            }),
            ..Step::default()
        }
    }

    /// Integrates the demand like an ideal drive and returns (end position, end speed, end time).
    fn integrate(p: &OperatorProgram, h: f64, until: f64) -> (f64, f64) {
        let (mut x, mut v) = (0.0, 0.0);
        let n = (until / h).round() as usize;
        for k in 0..n {
            let a = p.acceleration((k as f64 + 0.5) * h);
            x += v * h + 0.5 * a * h * h;
            v += a * h;
        }
        (x, v)
    }

    #[test]
    fn forty_metre_move_reaches_40_m_and_stops() {
        let p = program(vec![travel(40.0)], false);
        // 3 m/s at 0.5 m/s^2: 6 s + 7.33 s + 6 s = 19.33 s (the rigid-body minimum).
        assert!(
            (p.last_travel_end() - 19.33).abs() < 0.011,
            "{}",
            p.last_travel_end()
        );
        let (x, v) = integrate(&p, 1e-3, 25.0);
        assert!((x - 40.0).abs() < 1e-6, "x = {x}");
        assert!(v.abs() < 1e-9, "v = {v}");
        // Peak speed within 1 % of 3 m/s, acceleration within 1 % of 0.5.
        assert!((p.acceleration(1.0) - 0.5).abs() < 0.005);
        assert_eq!(p.acceleration(10.0), 0.0);
        assert!((p.acceleration(18.0) + 0.5).abs() < 0.005);
        assert_eq!(p.acceleration(30.0), 0.0);
        // The same profile at the 10 ms cycle rate ends at the same place.
        let (x10, v10) = integrate(&p, 1e-2, 25.0);
        assert!((x10 - 40.0).abs() < 1e-6 && v10.abs() < 1e-9, "{x10} {v10}");
    }

    #[test]
    fn final_positioning_travel_is_the_last_travel_when_it_is_a_target_move() {
        let wait = Step {
            wait: 1.0,
            ..Step::default()
        };
        let joystick = program(vec![wait, travel(40.0)], false);
        assert_eq!(joystick.final_positioning_travel(), None);
        let mut back = travel(-15.0);
        back.positioning = true;
        let p = program(vec![wait, travel(40.0), back], false);
        let f = p.final_positioning_travel().unwrap();
        assert!((f.start - 20.33).abs() < 1e-9, "{}", f.start);
        assert_eq!(f.direction, -1.0);
        assert!((f.target_offset - 25.0).abs() < 1e-12);
        // A repeating program's target changes every pass: nothing to judge at the end.
        let mut there = travel(40.0);
        there.positioning = true;
        let mut home = travel(-40.0);
        home.positioning = true;
        assert_eq!(
            program(vec![there, home], true).final_positioning_travel(),
            None
        );
    }

    /// The speed-reference form of the program, through the PLC's ramp at the travel's
    /// acceleration, is the acceleration program: same distance, same rest.
    #[test]
    fn the_speed_reference_through_the_ramp_is_the_trapezoid() {
        use crate::control::feedforward::operator_ramp::{DriveRamp, RampState};
        for d in [40.0, -2.0, 55.0] {
            let p = program(vec![travel(d)], false);
            let ramp = DriveRamp::default();
            let mut s = RampState::REST;
            let (mut x, mut v, mut worst) = (0.0, 0.0, 0.0_f64);
            let h = 0.001;
            for k in 0..30_000 {
                let t = (k as f64 + 0.5) * h;
                let v0 = s.velocity;
                s.step(&ramp, p.speed_reference(t), h);
                x += 0.5 * (v0 + s.velocity) * h;
                let a = p.acceleration(t);
                v += a * h;
                worst = worst.max((s.velocity - v).abs());
            }
            let (xa, _) = integrate(&p, h, 30.0);
            assert!((x - xa).abs() <= 1e-6, "{d}: {x} vs {xa}");
            assert!((x - d).abs() <= 1e-6, "{d}: {x}");
            assert_eq!(s.velocity, 0.0);
            // The program's acceleration is the ramp's within 1 % (rounded phases).
            assert!(worst <= 0.03, "{d}: {worst}");
        }
    }

    #[test]
    fn short_move_is_triangular() {
        let p = program(vec![travel(-2.0)], false);
        let (x, v) = integrate(&p, 1e-3, 10.0);
        assert!((x + 2.0).abs() < 1e-6 && v.abs() < 1e-9, "{x} {v}");
        assert!(p.last_travel_end() < 4.1);
    }

    #[test]
    fn hoist_targets_follow_the_steps() {
        let mut s = travel(40.0);
        s.hoist = Some(HoistMove {
            to: 35.0,
            speed: 1.5,
            delay: 2.0,
        });
        let p = program(vec![s], false);
        assert_eq!(p.hoist(1.0).target, 15.0);
        assert_eq!(p.hoist(3.0).target, 35.0);
        assert_eq!(p.hoist(3.0).speed, 1.5);
        assert_eq!(p.hoist(100.0).target, 35.0);
        // hoist needs 2 + 13.33 + 1.5 s: the step lasts for the travel (19.33 s)
        assert!((p.cycle_duration() - 19.33).abs() < 0.011);
    }

    #[test]
    fn repeating_program_wraps_and_changes_mass() {
        let mut pick = Step {
            wait: 2.0,
            mass: Some(40e3),
            ..Step::default()
        };
        pick.hoist = None;
        let down = Step {
            wait: 2.0,
            mass: Some(10e3),
            ..Step::default()
        };
        let p = program(vec![pick, travel(40.0), down, travel(-40.0)], true);
        let c = p.cycle_duration();
        assert!(p.repeats() && p.end_time().is_infinite());
        assert_eq!(p.step_index(0.5), Some((0, 0)));
        assert_eq!(p.step_index(c + 0.5), Some((1, 0)));
        assert_eq!(p.mass_at_step(2), Some(10e3));
        assert!((p.acceleration(2.5) - p.acceleration(c + 2.5)).abs() < 1e-12);
        let (x, v) = integrate(&p, 1e-3, 3.0 * c);
        assert!(x.abs() < 1e-6 && v.abs() < 1e-9, "{x} {v}");
    }
}
