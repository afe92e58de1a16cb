//! The two-degree-of-freedom anti-sway law: feedforward does the move, feedback removes only
//! what the feedforward did not foresee.
//!
//! ```text
//!  operator demand --> period-following shaper --+--> u_ff --+--> (+) --> command
//!  (or the planner, positioning mode)            |           |     ^
//!                                                v           |     | a_fb = law(xi)
//!                                   reference: nominal drive lag + single-mode sway model
//!                                     x_r, v_r, phi_r                 |
//!  measured x, v, sway ---> observer phi_o ---> e = phi_o - f phi_r --+
//! ```
//!
//! The reference runs the feedforward through the same models the planner uses (first-order
//! drive lag, exact single-mode oscillator with the modal momentum kept while hoisting), so in
//! a nominal move e stays near zero and the feedback has nothing to do: the move takes the
//! operator's time. Wind, model and load-cell error make e non-zero and the feedback acts on
//! that. When the feedforward ends, f fades from 1 to 0 over `error_fade_time`: from then
//! on the feedback damps the whole sway (a gust at rest).
//!
//! Laws on the error (see `docs/control.md`):
//! - `lqr`: a_fb = -K(w) [x - x_r, v - v_r, e/b, e'/b], K from a Riccati table in w;
//! - `ssc`: the trolley tracks x_r + kc L_e e(t - tau), tau = delay_fraction T every cycle;
//! - `none`: the trolley tracks x_r (feedforward only).

use super::delay_line::DelayLine;
use super::drive_model::LaggedTrolley;
use super::estimator::ObserverGains;
use super::lqr::{GainTable, LqrError};
use super::frequency::SwayMode;
use super::modal::{ModeParams, Oscillator};
use super::modal_observer::ModalObserver;
use super::phase_shaper::{PhaseShaper, SwayForecast};
use super::settings::{ControllerSettings, FeedbackLaw};
use super::ssc::{correction, OperatorMotion, Tracking, REST_DEMAND_DEADBAND};

/// Reference speed [m/s] and acceleration [m/s^2] below which the feedforward counts as
/// finished (the fade to whole-sway feedback may start).
const REST_SPEED: f64 = 1e-3;
const REST_ACCELERATION: f64 = 1e-4;

/// An operator speed below this [m/s] with no demand is zero (ends the residue bleed).
const SPEED_SNAP: f64 = 1e-6;

/// Time constant over which speed held back by the jerk limit is paid back [s].
const DEBT_PAYBACK_TIME: f64 = 0.2;

/// What one cycle of the law needs besides its state.
#[derive(Debug, Clone, Copy)]
pub struct LawInputs {
    pub x: f64,
    pub v: f64,
    /// The operator's demand, clamped to the acceleration limit [m/s^2].
    pub demand: f64,
    pub dt: f64,
    pub mode: SwayMode,
    /// The sway sensor reading this cycle, if usable.
    pub measurement: Option<f64>,
    /// The command reaches the drive (blend > 0): the reference runs; otherwise it follows
    /// the trolley (bumpless entry).
    pub engaged: bool,
    /// Restart from the measurements (first cycle, after a fault).
    pub restart: bool,
    /// The lowest sway frequency this move is expected to see [rad/s]: the mode at the
    /// hoist target when the PLC gives one, else this cycle's.
    pub slowest_omega: f64,
    /// The sway frequency expected over the next period (rope-length forecast).
    pub forecast: SwayForecast,
}

/// One cycle's result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOutputs {
    /// The anti-sway command [m/s^2] (before the limiter).
    pub acceleration: f64,
    /// Observed sway angle [rad].
    pub sway_angle: f64,
    /// The sway error e the feedback acts on [rad].
    pub error: f64,
    /// SSC delay in use [s] (0 for the other laws).
    pub delay: f64,
    /// Position correction of the SSC law [m], or the reference's lead over the trolley.
    pub correction: f64,
    /// Whether a feedforward move is under way (the model mass stays frozen).
    pub moving: bool,
}

/// The law's state.
#[derive(Debug, Clone)]
pub struct TwoDof {
    law: FeedbackLaw,
    drive_lag: f64,
    fade_time: f64,
    gain: f64,
    delay_fraction: f64,
    max_correction: f64,
    max_speed: f64,
    rest_speed: f64,
    max_jerk: f64,
    gains: ObserverGains,
    tracking: Tracking,
    observer: ModalObserver,
    reference: LaggedTrolley,
    reference_sway: Oscillator,
    reference_mode: Option<ModeParams>,
    /// The jerk-limited feedforward command of the last cycle.
    feedforward: f64,
    /// Speed the jerk limit has held back from the shaped feedforward so far [m/s].
    speed_debt: f64,
    shaper: PhaseShaper,
    operator: OperatorMotion,
    previous_demand: f64,
    fade: f64,
    /// The shaper's mean delay held over a move [s] (see `PhaseShaper::step`).
    mean_delay: f64,
    /// [e, e', e''] for the SSC law.
    errors: DelayLine<3>,
    started: bool,
    /// The LQR gain table (`lqr` law only).
    lqr: Option<GainTable>,
}

impl TwoDof {
    /// Builds the law; `longest_period` [s] sizes the shaper and delay histories.
    pub fn new(
        settings: &ControllerSettings,
        longest_period: f64,
        cycle_period: f64,
    ) -> Result<Self, LqrError> {
        let s = settings;
        let lqr = if s.feedback_law == FeedbackLaw::Lqr {
            Some(GainTable::new(s.lqr)?)
        } else {
            None
        };
        Ok(Self {
            lqr,
            law: s.feedback_law,
            drive_lag: s.drive_lag,
            fade_time: s.error_fade_time,
            gain: s.gain,
            delay_fraction: s.delay_fraction,
            max_correction: s.limits.max_correction,
            max_speed: s.limits.max_speed,
            rest_speed: s.operator_rest_speed,
            max_jerk: s.limits.max_jerk,
            gains: ObserverGains {
                bandwidth_ratio: s.observer.bandwidth_ratio,
                damping: s.observer.damping,
            },
            tracking: Tracking::new(s.tracking.bandwidth, s.tracking.damping),
            observer: ModalObserver::default(),
            reference: LaggedTrolley::default(),
            reference_sway: Oscillator::REST,
            reference_mode: None,
            feedforward: 0.0,
            speed_debt: 0.0,
            shaper: PhaseShaper::new(s.shaper, longest_period * 1.05, cycle_period),
            operator: OperatorMotion::default(),
            previous_demand: 0.0,
            fade: 0.0,
            mean_delay: 0.0,
            errors: DelayLine::new(
                s.delay_fraction * longest_period * 1.05,
                cycle_period,
                [0.0; 3],
            ),
            started: false,
        })
    }

    /// Back to the power-on state.
    pub fn reset(&mut self) {
        self.observer.reset();
        self.started = false;
    }

    /// Whether a feedforward move is under way.
    pub fn moving(&self) -> bool {
        self.fade > 0.0
    }

    /// The reference trolley motion and sway (for tests and plots).
    pub fn reference(&self) -> (LaggedTrolley, Oscillator) {
        (self.reference, self.reference_sway)
    }

    fn follow_trolley(&mut self, i: &LawInputs, mode: &ModeParams) {
        self.reference = LaggedTrolley {
            x: i.x,
            v: i.v,
            a: self.observer.trolley_acceleration(),
        };
        self.reference_sway = Oscillator::REST;
        self.reference_mode = Some(*mode);
        self.feedforward = i.demand;
        self.speed_debt = 0.0;
        self.operator = OperatorMotion {
            position: i.x,
            velocity: i.v,
        };
        self.previous_demand = i.demand;
        self.shaper.clear();
        self.fade = 0.0;
    }

    /// One cycle.
    pub fn step(&mut self, i: &LawInputs) -> LawOutputs {
        let mode = i.mode.params();
        let dt = i.dt;
        if i.restart || !self.started || !self.observer.is_started() {
            self.observer.start(i.measurement.unwrap_or(0.0), i.v, mode);
            self.errors.fill([0.0; 3]);
            self.follow_trolley(i, &mode);
            self.started = true;
        } else {
            self.observer
                .update(i.v, mode, dt, i.measurement, self.gains);
        }
        if !i.engaged {
            self.follow_trolley(i, &mode);
        } else {
            self.feedforward_step(i, &mode);
        }
        let obs = self.observer.sway();
        let f = self.fade;
        let e = obs.phi - f * self.reference_sway.phi;
        let e_rate = obs.rate - f * self.reference_sway.rate;
        let b = mode.coupling;
        let a_meas = self.observer.trolley_acceleration();
        let e_acc = -mode.omega * mode.omega * e - b * (a_meas - f * self.reference.a);
        self.errors.push([e, e_rate, e_acc], dt);
        let (a_fb, delay, corr) = match self.law {
            FeedbackLaw::Ssc => {
                let tau = self.delay_fraction * i.mode.period;
                let c = correction(
                    self.gain,
                    i.mode.effective_length,
                    self.errors.read(tau),
                    self.max_correction,
                );
                let a = self.tracking.command(
                    self.reference.x + c.position,
                    self.reference.v + c.velocity,
                    c.acceleration,
                    i.x,
                    i.v,
                );
                (a, tau, c.position)
            }
            FeedbackLaw::Lqr if self.lqr.is_some() => {
                let xi = [
                    i.x - self.reference.x,
                    i.v - self.reference.v,
                    e / b,
                    e_rate / b,
                ];
                let a = self
                    .lqr
                    .as_ref()
                    .map_or(0.0, |t| t.feedback(mode.omega, &xi));
                (a, 0.0, self.reference.x - i.x)
            }
            FeedbackLaw::None | FeedbackLaw::Lqr => {
                let a = self
                    .tracking
                    .command(self.reference.x, self.reference.v, 0.0, i.x, i.v);
                (a, 0.0, self.reference.x - i.x)
            }
        };
        // In bypass/shadow the reference follows the trolley: the published command is the
        // operator's demand plus what the feedback would add.
        let base = if i.engaged {
            self.feedforward
        } else {
            i.demand
        };
        let acceleration = base + a_fb;
        LawOutputs {
            acceleration: if acceleration.is_finite() {
                acceleration
            } else {
                0.0
            },
            sway_angle: obs.phi,
            error: e,
            delay,
            correction: corr,
            moving: self.moving(),
        }
    }

    /// The feedforward and the reference for one engaged cycle (joystick mode).
    fn feedforward_step(&mut self, i: &LawInputs, mode: &ModeParams) {
        let dt = i.dt;
        let before = self.operator.velocity;
        self.operator
            .advance(self.previous_demand, dt, self.max_speed);
        self.operator
            .bleed_residue(self.previous_demand, dt, self.rest_speed);
        if self.operator.velocity.abs() < SPEED_SNAP && i.demand.abs() <= REST_DEMAND_DEADBAND {
            // The bleed decays for ever; below this it is over.
            self.operator.velocity = 0.0;
        }
        self.previous_demand = i.demand;
        // Hold the mean delay of the slowest period the move will see; it may grow during
        // a move (an unannounced hoist), never shrink until the move is over.
        let wanted = self.shaper.mean_delay_at(i.slowest_omega.min(mode.omega));
        self.mean_delay = if self.moving() {
            self.mean_delay.max(wanted)
        } else {
            wanted
        };
        let shaped = self.shaper.step(
            self.operator.velocity - before,
            dt,
            mode.omega,
            &i.forecast,
            self.mean_delay,
        );
        // Jerk-limit the feedforward as the command limiter will, keeping the speed the limit
        // held back as a debt paid back as soon as the jerk allows: the reference still
        // reaches exactly the shaped (= the operator's) speeds.
        let step = self.max_jerk * dt;
        let want = shaped + self.speed_debt / DEBT_PAYBACK_TIME;
        let u = want.clamp(self.feedforward - step, self.feedforward + step);
        self.speed_debt += (shaped - u) * dt;
        self.advance_reference(u, dt, mode);
        let running = u.abs() > REST_ACCELERATION
            || self.reference.v.abs() > REST_SPEED
            || i.demand.abs() > REST_DEMAND_DEADBAND
            || self.shaper.pending()
            || self.speed_debt.abs() > 1e-9;
        self.update_fade(running, dt);
    }

    fn advance_reference(&mut self, u: f64, dt: f64, mode: &ModeParams) {
        if let Some(old) = self.reference_mode {
            if old != *mode {
                self.reference_sway.remode(&old, mode);
            }
        }
        self.reference_mode = Some(*mode);
        let mean = self.reference.step(u, self.drive_lag, dt);
        self.reference_sway.step(mode, mean, dt);
        self.feedforward = u;
    }

    fn update_fade(&mut self, running: bool, dt: f64) {
        if running {
            if self.fade <= 0.0 {
                // A new move: the reference sway is what THIS feedforward excites.
                self.reference_sway = Oscillator::REST;
            }
            self.fade = 1.0;
        } else {
            self.fade = (self.fade - dt / self.fade_time).max(0.0);
        }
    }
}
