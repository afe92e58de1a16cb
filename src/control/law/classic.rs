//! The classic law (`structure = "classic"`): the paper's SSC on the whole sway, behind the
//! input shaper on the operator's demand.
//!
//! ```text
//!  operator demand --> shaper (ZV/ZVD/EI) --> x_op, v_op, a_op --+--> tracking --> command
//!                                                                 ^
//!  measured v, sway ---> observer phi ---> delay line ---> kc L_e phi(t - tau)
//! ```
//!
//! The trolley tracks x_ref = x_op + kc L_e phi(t - tau), tau = delay_fraction T retuned
//! every cycle from the mode (`feedback::ssc`, docs/control.md "The SSC law as an
//! acceleration command"). The feedback acts on all of the sway, the sway the move itself
//! excites included, which is why the default is the two-degree-of-freedom law beside this
//! one (`law::two_dof`). What is here is what only this law keeps from cycle to cycle: its
//! observer and delay line, the shaper on the demand and the operator's motion behind it,
//! the fade of the feedback in and out. The front (`control::controller`) gives it the
//! mode, the sway reading and the demand, and blends and limits what it returns.

use nalgebra::Complex;

use crate::control::feedback::authority::Deviation;
use crate::control::feedback::delay_line::DelayLine;
use crate::control::feedback::ssc::{
    correction, Correction, OperatorMotion, Tracking, AT_REST_SPEED,
};
use crate::control::feedforward::shaper::Shaper;
use crate::control::sense::estimator::{ObserverGains, SwayObserver};
use crate::control::sense::filter::FirstOrder;
use crate::control::settings::{ControllerSettings, ShaperKind, ShaperTuning};

use super::{LawCommand, LawCycle};

/// The classic law's state and the settings it reads.
#[derive(Debug, Clone)]
pub struct Classic {
    // Settings.
    gain: f64,
    delay_fraction: f64,
    retune_every_cycle: bool,
    feedback: bool,
    transfer_time: f64,
    cycle_period: f64,
    shaper_kind: ShaperKind,
    shaper_tuning: ShaperTuning,
    shaper_damping: f64,
    acceleration_filter: f64,
    operator_rest_speed: f64,
    max_correction: f64,
    max_speed: f64,
    gains: ObserverGains,
    tracking: Tracking,
    /// Closed-loop pendulum root in units of w: (natural frequency ratio, damping ratio).
    closed_loop: (f64, f64),
    // State.
    observer: SwayObserver,
    sway_history: DelayLine<3>,
    shaper: Shaper,
    /// The operator's own (unshaped) motion.
    operator: OperatorMotion,
    previous_demand: f64,
    /// The shaper's history is valid (armed at rest); otherwise the reference is unshaped.
    shaping_armed: bool,
    trolley_acceleration: f64,
    previous_velocity: f64,
    feedback_weight: f64,
    /// tau at the last (re)start, used when `retune_every_cycle` is off.
    frozen_delay: f64,
    accel_alpha: FirstOrder,
}

impl Classic {
    /// The law of `settings`, with `root` the dominant closed-loop root of the SSC loop (in
    /// units of w, `feedback::tuning::dominant_root`) and `longest_period` [s] sizing the
    /// shaper and delay histories.
    pub fn new(
        settings: &ControllerSettings,
        root: Complex<f64>,
        longest_period: f64,
        cycle_period: f64,
    ) -> Self {
        let s = settings;
        let closed_loop = (root.norm(), (-root.re / root.norm()).clamp(0.0, 0.9));
        // The shaper's longest span is one damped period of whichever tuning is in use.
        let slowest_ratio = if s.feedback && s.shaper_tuning == ShaperTuning::ClosedLoop {
            root.im.max(1e-3)
        } else {
            (1.0 - s.shaper_damping * s.shaper_damping).sqrt()
        };
        let shaper_span = if s.shaper == ShaperKind::None {
            cycle_period
        } else {
            longest_period / slowest_ratio * 1.02
        };
        let delay_span = s.delay_fraction * longest_period * 1.02;
        Self {
            gain: s.gain,
            delay_fraction: s.delay_fraction,
            retune_every_cycle: s.retune_every_cycle,
            feedback: s.feedback,
            transfer_time: s.transfer_time,
            cycle_period,
            shaper_kind: s.shaper,
            shaper_tuning: s.shaper_tuning,
            shaper_damping: s.shaper_damping,
            acceleration_filter: s.acceleration_filter,
            operator_rest_speed: s.operator_rest_speed,
            max_correction: s.limits.max_correction,
            max_speed: s.limits.max_speed,
            gains: ObserverGains {
                bandwidth_ratio: s.observer.bandwidth_ratio,
                damping: s.observer.damping,
            },
            tracking: Tracking::new(s.tracking.bandwidth, s.tracking.damping),
            closed_loop,
            observer: SwayObserver::default(),
            sway_history: DelayLine::new(delay_span, cycle_period, [0.0; 3]),
            shaper: Shaper::new(s.shaper, shaper_span, cycle_period),
            operator: OperatorMotion::default(),
            previous_demand: 0.0,
            shaping_armed: false,
            trolley_acceleration: 0.0,
            previous_velocity: 0.0,
            feedback_weight: 0.0,
            frozen_delay: 0.0,
            accel_alpha: FirstOrder::new(),
        }
    }

    /// Back to the power-on state: no observer, the operator's motion at rest.
    pub fn reset(&mut self) {
        self.operator = OperatorMotion::default();
        self.previous_demand = 0.0;
        self.interrupt();
    }

    /// An interruption (an I/O gap): the observer restarts from the next measurements, the
    /// shaper re-arms at rest and the feedback fades in again.
    pub fn interrupt(&mut self) {
        self.observer.reset();
        self.shaping_armed = false;
        self.trolley_acceleration = 0.0;
        self.feedback_weight = 0.0;
    }

    /// The observer's sway angle [rad] (NaN before it started).
    pub fn sway_estimate(&self) -> f64 {
        if self.observer.is_started() {
            self.observer.angle()
        } else {
            f64::NAN
        }
    }

    /// The observer's sway angle [rad] as the outputs report it (0 before it started).
    pub fn sway_angle(&self) -> f64 {
        self.observer.angle()
    }

    /// One cycle: the anti-sway command before the blend and the limits.
    pub fn step(&mut self, c: &LawCycle) -> LawCommand {
        let (x, v, dt, mode) = (
            c.inputs.trolley_position,
            c.inputs.trolley_velocity,
            c.dt,
            c.mode,
        );
        let measurement = c.measurement;
        // Trolley acceleration from the measured velocity (for phi'' of the model).
        if c.restart || !self.observer.is_started() {
            self.observer
                .start(measurement.unwrap_or(0.0), v, mode.coupling);
            self.trolley_acceleration = 0.0;
            self.sway_history.fill([self.observer.angle(), 0.0, 0.0]);
            self.previous_demand = 0.0;
            self.shaping_armed = false;
            self.feedback_weight = 0.0;
            self.frozen_delay = self.delay_fraction * mode.period;
        } else {
            let raw = (v - self.previous_velocity) / dt;
            let alpha = self.accel_alpha.get(dt, self.acceleration_filter);
            self.trolley_acceleration += alpha * (raw - self.trolley_acceleration);
            self.observer
                .update(v, mode.omega, mode.coupling, dt, measurement, self.gains);
            let phi = self.observer.angle();
            let phi_dd = -mode.omega * mode.omega * phi - mode.coupling * self.trolley_acceleration;
            self.sway_history
                .push([phi, self.observer.rate(), phi_dd], dt);
        }
        self.previous_velocity = v;

        // SSC correction, delay retuned from this cycle's period.
        let tau = if self.retune_every_cycle {
            self.delay_fraction * mode.period
        } else {
            self.frozen_delay
        };
        let delayed = self.sway_history.read(tau);
        let fb_target = if self.feedback && !c.no_source {
            1.0
        } else {
            0.0
        };
        let fb_rate = dt / self.transfer_time.max(self.cycle_period);
        self.feedback_weight += (fb_target - self.feedback_weight).clamp(-fb_rate, fb_rate);
        let raw_corr = correction(self.gain, c.effective_length, delayed, self.max_correction);
        let w = self.feedback_weight;
        let corr = Correction {
            position: w * raw_corr.position,
            velocity: w * raw_corr.velocity,
            acceleration: w * raw_corr.acceleration,
            clamped: raw_corr.clamped,
        };

        // Shaper on the operator demand, tuned from the same frequency.
        let (wn, zeta) = if self.feedback && self.shaper_tuning == ShaperTuning::ClosedLoop {
            (mode.omega * self.closed_loop.0, self.closed_loop.1)
        } else {
            (mode.omega, self.shaper_damping)
        };
        // The classic law integrates the operator's own motion from its acceleration (the
        // PLC's ramp on a speed reference, else the demand).
        let demand = c.demand;

        // The operator's own (raw) motion: follows the trolley while disengaged (bumpless
        // entry), integrated from the demand once engaged.
        let engaged = c.engaged;
        if engaged {
            self.operator
                .advance(self.previous_demand, dt, self.max_speed);
            self.operator
                .bleed_residue(self.previous_demand, dt, self.operator_rest_speed);
        } else {
            self.operator.position = x - corr.position;
            self.operator.velocity = v - corr.velocity;
            self.shaping_armed = false;
        }
        self.previous_demand = demand;
        let raw = [self.operator.position, self.operator.velocity, demand];
        // The shaper acts on the operator's POSITION, velocity and acceleration together, so
        // a shaped move ends exactly where the raw one does even while the impulse times move
        // with the period (hoisting). It is armed with the trolley at rest (history = at rest
        // here); a move already under way when the controller engages is passed unshaped.
        if engaged && !self.shaping_armed && self.shaper_kind != ShaperKind::None {
            let at_rest = v.abs() < AT_REST_SPEED && self.operator.velocity.abs() < AT_REST_SPEED;
            if at_rest {
                self.shaper.fill([self.operator.position, 0.0, 0.0]);
                self.shaping_armed = true;
            }
        }
        let reference = if self.shaping_armed {
            self.shaper.step(raw, dt, wn, zeta)
        } else {
            raw
        };

        let anti_sway = self.tracking.command(
            reference[0] + corr.position,
            reference[1] + corr.velocity,
            reference[2] + corr.acceleration,
            x,
            v,
        );
        LawCommand {
            acceleration: if anti_sway.is_finite() {
                anti_sway
            } else {
                0.0
            },
            sway_angle: self.observer.angle(),
            sway_rate: self.observer.rate(),
            delay: tau,
            correction: corr.position,
            correction_clamped: corr.clamped,
            positioning: false,
            target_refused: false,
            deviation: Deviation::default(),
            envelope: None,
            reference_speed: None,
        }
    }
}
