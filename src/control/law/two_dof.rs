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

use crate::control::feedback::authority::Deviation;
use crate::control::feedback::delay_line::DelayLine;
use crate::control::feedback::lqr::{feedback_with, GainTable, LqrError};
use crate::control::feedback::ssc::{
    correction, OperatorMotion, Tracking, AT_REST_SPEED, REST_DEMAND_DEADBAND,
};
use crate::control::feedforward::drive_model::LaggedTrolley;
use crate::control::feedforward::phase_shaper::{PhaseShaper, SwayForecast};
use crate::control::feedforward::planner::{
    HoistForecast, Plan, PlanKind, PlanLimits, PlanStart, Planner, PlannerSettings,
};
use crate::control::modal::Oscillator;
use crate::control::sense::estimator::ObserverGains;
use crate::control::sense::modal_observer::{ModalObserver, RotationNotch};
use crate::control::settings::{
    AuthoritySettings, ControllerSettings, FeedbackLaw, LqrWeights, SettingError,
};
use crate::model::{FrequencyModel, SwayMode};

/// Reference speed [m/s] and acceleration [m/s^2] below which the feedforward counts as
/// finished (the fade to whole-sway feedback may start).
const REST_SPEED: f64 = 1e-3;
const REST_ACCELERATION: f64 = 1e-4;

/// The planner's prediction grid [s].
const PLAN_STEP: f64 = 0.025;

/// A target or hoist target that moves by more than this [m] is a new one (replan).
const TARGET_CHANGE: f64 = 1e-3;

/// An operator speed below this [m/s] with no demand is zero (ends the residue bleed).
const SPEED_SNAP: f64 = 1e-6;

/// Time constant over which speed held back by the jerk limit is paid back [s].
const DEBT_PAYBACK_TIME: f64 = 0.2;

/// The shaped acceleration `shaped` [m/s^2] jerk-limited from last cycle's `previous`, as
/// the command limiter will; returns the command and the new speed debt (the speed the
/// limit has held back, `debt` before), paid back within `DEBT_PAYBACK_TIME`.
fn limit_feedforward(shaped: f64, previous: f64, debt: f64, max_jerk: f64, dt: f64) -> (f64, f64) {
    let step = max_jerk * dt;
    let want = shaped + debt / DEBT_PAYBACK_TIME;
    let u = want.clamp(previous - step, previous + step);
    (u, debt + (shaped - u) * dt)
}

/// What one cycle of the law needs besides its state.
#[derive(Clone, Copy)]
pub struct LawInputs<'a> {
    pub x: f64,
    pub v: f64,
    /// The operator's demand, clamped to the acceleration limit [m/s^2]: with a speed
    /// reference, the acceleration of the PLC's ramp on it.
    pub demand: f64,
    /// The operator's own speed [m/s] when the PLC gives a speed reference: the PLC's ramp
    /// on it ([`crate::control::feedforward::operator_ramp`]), exact whatever happened before. `None`: the
    /// acceleration demand is integrated instead.
    pub operator_speed: Option<f64>,
    /// The joystick is deflected: the operator asks for motion (positioning mode hands
    /// over to joystick mode at once).
    pub operator_moves: bool,
    pub dt: f64,
    pub mode: SwayMode,
    /// The effective length L_e [m] of the SSC law on the error, for this cycle's mode
    /// (`control::frequency::effective_length`).
    pub effective_length: f64,
    /// The sway sensor reading this cycle, if usable.
    pub measurement: Option<f64>,
    /// The payload-rotation mode's angular frequency [rad/s] at this operating point (the
    /// observer's innovation notch sits there, and the tone notch uses it; NaN: both off).
    pub rotation_omega: f64,
    /// The bounce (stretch) mode's angular frequency [rad/s] with the model mass (the tone
    /// notch sits at its difference from `rotation_omega`; NaN: no tone notch).
    pub bounce_omega: f64,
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
    /// Positioning mode requested, with its target [m] (`None`: no usable target).
    pub positioning: bool,
    pub target: Option<f64>,
    /// Rope length now and where the hoist is going (for the planner).
    pub rope_length: f64,
    pub hoist: Option<HoistForecast>,
    /// `hoist` is the caller's schedule of the whole hoist motion (path mode), not the
    /// PLC's announcement: it is planned with before the rope is seen moving.
    pub hoist_scheduled: bool,
    /// The caller's move for a new target taken at rest (path mode's checked plan).
    pub scheduled_plan: Option<Plan>,
    /// Measured hoist rate [m/s] (filtered): a hoist target the rope does not move toward
    /// yet is not in the plan's forecast (the PLC may announce it before the hoist starts).
    pub hoist_rate: f64,
    /// The sway mode at a rope length, with the model mass (for the planner).
    pub mode_at: &'a dyn Fn(f64) -> SwayMode,
}

/// Why the law could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LawError {
    #[error("controller.lqr: {0}")]
    Lqr(#[from] LqrError),
    #[error("controller.positioning: {0}")]
    Planner(SettingError),
}

/// One cycle's result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOutputs {
    /// The anti-sway command [m/s^2] (before the limiter).
    pub acceleration: f64,
    /// Observed sway angle [rad].
    pub sway_angle: f64,
    /// Observed sway rate [rad/s].
    pub sway_rate: f64,
    /// The sway error e the feedback acts on [rad].
    pub error: f64,
    /// SSC delay in use [s] (0 for the other laws).
    pub delay: f64,
    /// Position correction of the SSC law [m], or the reference's lead over the trolley as
    /// the feedback sees it (saturated), within `controller.limits.max_correction`.
    pub correction: f64,
    /// Whether a feedforward move is under way (the model mass stays frozen).
    pub moving: bool,
    /// A planned positioning move is running (status bit 9).
    pub positioning: bool,
    /// The target was refused or no sway-free plan exists (status bit 10).
    pub target_refused: bool,
    /// The trolley's deviation from the reference path (what the feedback answers for).
    pub deviation: Deviation,
    /// The feedback's acceleration this cycle [m/s^2] (the command less the feedforward).
    pub feedback: f64,
}

/// A measured hoist rate above this [m/s] is a hoist under way (below it an announced hoist
/// target is not in the forecast yet).
const HOIST_MOVING: f64 = 0.05;

mod cycle;
pub use cycle::HOIST_RATE_DEADBAND;
mod positioning;
pub(crate) use positioning::{MAX_REPLANS, REPLAN_LENGTH};
mod residual;
use positioning::RunningPlan;
mod gap_pulse;
mod rejoin;
mod swing_authority;
mod tone_notch;
use gap_pulse::GapPulse;
use rejoin::{HOLD_Q_POSITION, HOLD_SWING};
use tone_notch::ToneNotch;

/// The law's state.
#[derive(Debug, Clone)]
pub struct TwoDof {
    law: FeedbackLaw,
    /// The sway model and the rope-length range the forecast evaluates the mode in.
    frequency_model: FrequencyModel,
    rope_range: (f64, f64),
    drive_lag: f64,
    fade_time: f64,
    gain: f64,
    delay_fraction: f64,
    max_correction: f64,
    max_speed: f64,
    /// `controller.limits.max_acceleration` [m/s^2].
    max_acceleration: f64,
    rest_speed: f64,
    max_jerk: f64,
    gains: ObserverGains,
    /// `controller.observer.rotation_notch_q` (0: no notch).
    notch_q: f64,
    /// `controller.observer.sensor_delay` [s]: how old a sway reading is.
    sensor_delay: f64,
    /// The rotation-bounce difference tone notched out of the reading at rest
    /// (`controller.observer.tone_notch_q`).
    tone_notch: ToneNotch,
    tracking: Tracking,
    observer: ModalObserver,
    reference: LaggedTrolley,
    reference_sway: Oscillator,
    reference_mode: Option<SwayMode>,
    /// The jerk-limited feedforward command of the last cycle.
    feedforward: f64,
    /// Speed the jerk limit has held back from the shaped feedforward so far [m/s].
    speed_debt: f64,
    shaper: PhaseShaper,
    /// The sway-free speed pulse, fed through `shaper` with the operator's speed changes,
    /// that gives back the gap a mid-move interruption left (`rejoin`).
    gap_pulse: GapPulse,
    /// The trolley is held on the path with the positioning weight (`lqr_positioning`)
    /// while the gap pulse runs and the swing a bypass left is damped (`rejoin`).
    hold_on_path: bool,
    /// Scratch copy of `shaper` for [`TwoDof::predict_residual`] (allocated once).
    scratch: PhaseShaper,
    /// The operator's demand was at rest last cycle (the residual is predicted on the
    /// cycle it comes to rest).
    demand_was_at_rest: bool,
    /// The rope has been seen moving during this move (the shaper's impulses then no
    /// longer cancel exactly in the model, see [`TwoDof::predict_residual`]).
    hoisted: bool,
    operator: OperatorMotion,
    previous_demand: f64,
    fade: f64,
    /// The shaper's mean delay held over a move [s] (see `PhaseShaper::step`).
    mean_delay: f64,
    /// [e, e', e''] for the SSC law.
    errors: DelayLine<3>,
    /// The next step restarts the observer from the measurements ([`TwoDof::restart_observer`]).
    observer_restart: bool,
    started: bool,
    /// The swing terms held within the limit while the joystick drives, after a sustained
    /// saturation (`swing_authority::SATURATION_HOLD`).
    saturation: swing_authority::SaturationHold,
    /// The LQR gain table (`lqr` law only), and the one with the positioning weight on
    /// the position error (while a plan runs).
    lqr: Option<GainTable>,
    lqr_positioning: Option<GainTable>,
    /// The one with the hold's position weight, while the trolley is held on the path after
    /// a rejoin mid-move (`hold_on_path`).
    lqr_hold: Option<GainTable>,
    planner: Planner,
    plan: Option<RunningPlan>,
    /// The target and hoist target the running (or refused) plan was made for.
    planned_for: Option<(f64, Option<f64>)>,
    target_refused: bool,
    travel: (f64, f64),
    /// `[controller.authority]`: LQR error saturations and the rejoin distance.
    authority: AuthoritySettings,
    /// The command reached the drive last cycle.
    was_engaged: bool,
    /// The next entry into ACTIVE puts the path on the trolley (after the envelope was
    /// left: the old path is where the authority ended, not where to go back to).
    reanchor: bool,
    /// Joystick mode re-entered mid-move (a fault, a SHADOW or OFF hand-over): once the
    /// operator is at rest, a trolley still off the path is taken to the operator's end
    /// point by a plan from its measured state (`plan_return`).
    returning: bool,
    /// The running plan is such a return (joystick mode), not a positioning move.
    return_plan: bool,
    /// Time until the return is tried again after the planner found no way [s].
    return_wait: f64,
    /// Time left before a target refused at rest is planned again [s].
    refused_wait: f64,
    /// Saturation of the sway error e [rad] (`controller.observer.max_sensor_angle`).
    max_sway: f64,
    /// What the operator's path needs to run on through a cycle without a read (FAULT):
    /// the last cycle's mode, forecast and slowest frequency.
    path_context: Option<PathContext>,
}

/// The sway model the operator's path was last advanced with.
#[derive(Debug, Clone, Copy)]
struct PathContext {
    mode: SwayMode,
    forecast: SwayForecast,
    slowest_omega: f64,
}

/// One cycle of the operator's path (the joystick feedforward and its reference).
#[derive(Clone, Copy)]
struct PathStep {
    demand: f64,
    operator_speed: Option<f64>,
    dt: f64,
    slowest_omega: f64,
    forecast: SwayForecast,
}

/// The positioning planner of `settings` (the target-mode moves; path mode plans its
/// trolley with the same one, so its predictions are the moves the controller runs).
pub fn positioning_planner(settings: &ControllerSettings) -> Result<Planner, SettingError> {
    let s = settings;
    Planner::new(
        PlannerSettings {
            feedforward_fraction: 1.0,
            drive_lag: s.drive_lag,
            step: PLAN_STEP,
            travel_min: Some(s.positioning.travel_min),
            travel_max: Some(s.positioning.travel_max),
            frequency_robustness: s.positioning.frequency_robustness,
        },
        PlanLimits {
            max_acceleration: s.positioning.acceleration,
            max_jerk: s.limits.max_jerk,
            max_speed: s.positioning.speed,
        },
    )
}

impl TwoDof {
    /// Builds the law; `longest_period` [s] sizes the shaper and delay histories.
    pub fn new(
        settings: &ControllerSettings,
        longest_period: f64,
        cycle_period: f64,
    ) -> Result<Self, LawError> {
        let s = settings;
        let (lqr, lqr_positioning, lqr_hold) = if s.feedback_law == FeedbackLaw::Lqr {
            let positioning = LqrWeights {
                q_position: s.lqr.q_position_positioning,
                ..s.lqr
            };
            let hold = LqrWeights {
                q_position: HOLD_Q_POSITION,
                ..s.lqr
            };
            (
                Some(GainTable::new(s.lqr)?),
                Some(GainTable::new(positioning)?),
                Some(GainTable::new(hold)?),
            )
        } else {
            (None, None, None)
        };
        let planner = positioning_planner(s).map_err(LawError::Planner)?;
        Ok(Self {
            lqr,
            lqr_positioning,
            lqr_hold,
            planner,
            plan: None,
            planned_for: None,
            target_refused: false,
            travel: (s.positioning.travel_min, s.positioning.travel_max),
            authority: s.authority,
            was_engaged: false,
            reanchor: false,
            returning: false,
            return_plan: false,
            return_wait: 0.0,
            refused_wait: 0.0,
            max_sway: s.observer.max_sensor_angle,
            path_context: None,
            law: s.feedback_law,
            frequency_model: s.frequency_model,
            rope_range: (s.cable_length_min, s.cable_length_max),
            drive_lag: s.drive_lag,
            fade_time: s.error_fade_time,
            gain: s.gain,
            delay_fraction: s.delay_fraction,
            max_correction: s.limits.max_correction,
            max_speed: s.limits.max_speed,
            max_acceleration: s.limits.max_acceleration,
            rest_speed: s.operator_rest_speed,
            max_jerk: s.limits.max_jerk,
            gains: ObserverGains {
                bandwidth_ratio: s.observer.two_dof_bandwidth_ratio,
                damping: s.observer.damping,
            },
            notch_q: s.observer.rotation_notch_q,
            sensor_delay: s.observer.sensor_delay,
            tone_notch: ToneNotch::new(s.observer.tone_notch_q),
            tracking: Tracking::new(s.tracking.bandwidth, s.tracking.damping),
            observer: ModalObserver::default(),
            reference: LaggedTrolley::default(),
            reference_sway: Oscillator::REST,
            reference_mode: None,
            feedforward: 0.0,
            speed_debt: 0.0,
            shaper: PhaseShaper::new(s.shaper, longest_period * 1.05, cycle_period),
            gap_pulse: GapPulse::default(),
            hold_on_path: false,
            scratch: PhaseShaper::new(s.shaper, longest_period * 1.05, cycle_period),
            demand_was_at_rest: true,
            hoisted: false,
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
            observer_restart: false,
            saturation: swing_authority::SaturationHold::default(),
        })
    }

    /// Back to the power-on state: the next cycle starts the operator's path at the
    /// trolley.
    pub fn reset(&mut self) {
        self.observer.reset();
        self.tone_notch.reset();
        self.started = false;
        self.path_context = None;
    }

    /// An interruption (an I/O gap the path and the observer were carried through with
    /// [`TwoDof::advance_path`]): nothing to drop; the feedback's error history restarts.
    pub fn interrupt(&mut self) {
        self.errors.fill([0.0; 3]);
    }

    /// The position reading's coordinates moved by `offset` [m] without the trolley moving
    /// (a step the velocity does not explain: a re-homed encoder, or a lie and its
    /// release): the operator's path and the reference move with them, so that the path
    /// stays where it was on the crane. Not while a planned move runs (its target is the
    /// PLC's or the return's, in the old coordinates; the daemon holds the fault while a
    /// positioning target's coordinates have moved, `daemon::target_frame`); a move that
    /// has ended at rest is the path at rest: it moves, and the finished plan with it, so
    /// that the same target is not planned again in the new coordinates (a re-homed
    /// encoder at rest on the target drove the true trolley 42 m, before).
    pub fn shift_coordinates(&mut self, offset: f64) {
        if !self.planned_move_running() && offset.is_finite() && self.started {
            self.reference.x += offset;
            self.operator.position += offset;
        }
    }

    /// Whether a planned move is under way: a plan that has not reached its end, or whose
    /// reference still moves.
    pub fn planned_move_running(&self) -> bool {
        self.plan
            .is_some_and(|p| p.t < p.plan.duration() || self.reference.v.abs() > REST_SPEED)
    }

    /// The observer restarts from the next cycle's measurements (its carried state is not
    /// to be trusted), while the path goes on.
    pub fn restart_observer(&mut self) {
        self.observer_restart = true;
    }

    /// The envelope was left: the next entry into ACTIVE starts the path at the trolley
    /// (joystick mode) or replans from it (positioning mode), whatever the rejoin distance.
    pub fn reanchor(&mut self) {
        self.reanchor = true;
    }

    /// Advances the operator's path by one cycle without a read (the daemon's FAULT cycles):
    /// the PLC drives meanwhile, so nothing here reaches the drive, but the path must keep
    /// its time so that the return to ACTIVE converges on where the operator's own motion
    /// goes. `demand` and `operator_speed` as in [`LawInputs`].
    ///
    /// The observer is carried too, on `trolley_speed` and `measurement` (what the read
    /// still had, or the PLC's ramp), so the return starts from a sway state that has
    /// kept its phase rather than from one reading.
    pub fn advance_path(
        &mut self,
        demand: f64,
        operator_speed: Option<f64>,
        (trolley_speed, measurement): (f64, Option<f64>),
        dt: f64,
    ) {
        let Some(c) = self.path_context else {
            return;
        };
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        if self.observer.is_started() && trolley_speed.is_finite() {
            let measurement = measurement.filter(|m| m.is_finite());
            self.observer.update(
                trolley_speed,
                c.mode,
                dt,
                measurement,
                self.sensor_delay,
                self.gains,
                None,
            );
        }
        if self.plan.is_some() {
            self.carry_plan(dt, &c.mode);
            return;
        }
        let step = PathStep {
            demand,
            operator_speed,
            dt,
            slowest_omega: c.slowest_omega,
            forecast: c.forecast,
        };
        self.path_step(&step, &c.mode);
        self.was_engaged = false;
    }

    /// The observer's sway angle [rad] (NaN before it started): with the sensor rejected,
    /// the sensorless estimate.
    pub fn sway_estimate(&self) -> f64 {
        if self.observer.is_started() {
            self.observer.sway().phi
        } else {
            f64::NAN
        }
    }

    /// Whether a feedforward move is under way.
    pub fn moving(&self) -> bool {
        self.fade > 0.0
    }

    /// The reference trolley motion and sway (for tests and plots).
    pub fn reference(&self) -> (LaggedTrolley, Oscillator) {
        (self.reference, self.reference_sway)
    }

    fn follow_trolley(&mut self, i: &LawInputs, mode: &SwayMode) {
        // A trolley at rest is not accelerating: the observer's estimate, from velocity
        // differences, is what a lying velocity reading made of it (a reference seeded with
        // it coasts on at a speed the crane never had).
        let a = if i.v.abs() < AT_REST_SPEED {
            0.0
        } else {
            self.observer.trolley_acceleration()
        };
        self.reference = LaggedTrolley {
            x: i.x,
            v: i.v,
            a: if a.is_finite() { a } else { 0.0 },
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
        self.clear_shaper();
        self.hoisted = false;
        self.fade = 0.0;
        self.plan = None;
        self.planned_for = None;
        self.returning = false;
        self.return_plan = false;
    }

    /// One cycle.
    pub fn step(&mut self, i: &LawInputs) -> LawOutputs {
        let mode = i.mode;
        let dt = i.dt;
        let carried = self.started && self.observer.is_started() && self.path_context.is_some();
        if carried && std::mem::take(&mut self.observer_restart) {
            self.observer.start(i.measurement.unwrap_or(0.0), i.v, mode);
            self.errors.fill([0.0; 3]);
        } else if !carried {
            self.observer.start(i.measurement.unwrap_or(0.0), i.v, mode);
            self.errors.fill([0.0; 3]);
            // The first start (or one after a reset): the path starts at the trolley. A
            // return after a fault does not come here: the observer and the operator's path
            // were carried through it (`advance_path`), and the path knows where the
            // operator's own motion goes, which the trolley's state after a bypass does not.
            self.follow_trolley(i, &mode);
            self.started = true;
        } else {
            let notch =
                (self.notch_q > 0.0 && i.rotation_omega.is_finite()).then_some(RotationNotch {
                    omega: i.rotation_omega,
                    q: self.notch_q,
                });
            let quiet = self.quiet_for_tone_notch(i, &mode);
            let measurement = self.tone_notch.filter(
                i.measurement,
                i.rotation_omega,
                i.bounce_omega,
                mode.omega,
                quiet,
                dt,
            );
            self.observer.update(
                i.v,
                mode,
                dt,
                measurement,
                self.sensor_delay,
                self.gains,
                notch,
            );
        }
        self.path_context = Some(PathContext {
            mode,
            forecast: i.forecast,
            slowest_omega: i.slowest_omega,
        });
        if !i.engaged {
            // Not driving (OFF, SHADOW, the bumpless entry, a restart): the operator's path
            // runs on in joystick mode so that the return converges on it; at rest, or in
            // positioning mode (the PLC drives its own move, the plan is remade from the
            // measured state on return), the reference follows the trolley.
            let at_rest = self.all_at_rest(i);
            if self.return_plan && i.operator_moves {
                // The operator takes the joystick while a return was under way: the return
                // is dropped and the operator's motion starts where its reference is.
                self.drop_return();
            }
            if (i.positioning || self.return_plan) && self.plan.is_some() {
                // A planned move interrupted (a fault): the plan keeps its time, and the
                // return replans from the measured state with it in hand (`rejoin`).
                self.carry_plan(i.dt, &mode);
            } else if i.positioning || self.plan.is_some() || at_rest {
                self.follow_trolley(i, &mode);
                self.target_refused = false;
            } else {
                self.feedforward_step(i, &mode);
                self.target_refused = false;
            }
        } else {
            if !self.was_engaged {
                self.rejoin(i, &mode);
            }
            if !i.positioning {
                self.plan_return(i);
            }
            if !self.positioning_step(i, &mode) {
                self.feedforward_step(i, &mode);
            }
        }
        self.was_engaged = i.engaged;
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
                    i.effective_length,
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
                // Every term saturates: a position or speed reading far from the reference
                // (a lie, a re-homed encoder, a long bypass) asks for a bounded correction.
                let (pe, ve) = (self.authority.position_error, self.authority.speed_error);
                let (se, re) = (self.max_sway, self.max_sway * mode.omega);
                let xi = [
                    (i.x - self.reference.x).clamp(-pe, pe),
                    (i.v - self.reference.v).clamp(-ve, ve),
                    e.clamp(-se, se) / b,
                    e_rate.clamp(-re, re) / b,
                ];
                // (the hold ends with the swing damped, or with the move: at rest the
                // return after the stop is what takes a trolley still off the path back)
                if self.hold_on_path
                    && !self.gap_pulse.active()
                    && (self.swing(&mode) <= HOLD_SWING || !self.moving())
                {
                    self.hold_on_path = false;
                }
                let table = if self.plan.is_some() {
                    self.lqr_positioning.as_ref()
                } else if self.hold_on_path {
                    self.lqr_hold.as_ref()
                } else {
                    self.lqr.as_ref()
                };
                // (with the operator at rest: while the joystick drives, the trolley
                // follows its speed and the full gain damps the swing that costs)
                let at_rest = self.operator_at_rest(i);
                // (while the joystick drives: after a sustained saturation, until the
                // swing is small)
                let held = self
                    .saturation
                    .held(at_rest, self.swing(&mode), mode.period);
                let a = table.map_or(0.0, |t| {
                    let k = t.gain(mode.omega);
                    let xi = if at_rest || held {
                        swing_authority::swing_within_authority(
                            &k,
                            mode.omega,
                            xi,
                            self.max_acceleration,
                        )
                    } else {
                        xi
                    };
                    feedback_with(&k, &xi)
                });
                // the lead the feedback acts on (saturated), within the correction limit
                let m = self.max_correction;
                (a, 0.0, (-xi[0]).clamp(-m, m))
            }
            FeedbackLaw::None | FeedbackLaw::Lqr => {
                let a = self
                    .tracking
                    .command(self.reference.x, self.reference.v, 0.0, i.x, i.v);
                let m = self.max_correction;
                (a, 0.0, (self.reference.x - i.x).clamp(-m, m))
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
        self.saturation
            .note(acceleration, self.max_acceleration, i.engaged, dt);
        LawOutputs {
            deviation: Deviation::from_paths(
                i.x,
                i.v,
                &self.reference,
                (self.operator.position, self.operator.velocity),
            ),
            feedback: if a_fb.is_finite() { a_fb } else { f64::NAN },
            acceleration: if acceleration.is_finite() {
                acceleration
            } else {
                0.0
            },
            sway_angle: obs.phi,
            sway_rate: obs.rate,
            error: e,
            delay,
            correction: corr,
            moving: self.moving(),
            positioning: !self.return_plan && self.plan.is_some_and(|p| p.t < p.plan.duration()),
            target_refused: self.target_refused,
        }
    }

    /// The trolley, the operator and the reference path are at rest: nothing the path
    /// still has to do (a shaped stop's last impulse, integration residue) is worth a
    /// parked trolley's motion.
    fn all_at_rest(&self, i: &LawInputs) -> bool {
        let still = AT_REST_SPEED;
        i.v.abs() < still && self.operator_at_rest(i) && self.reference.v.abs() < still
    }

    /// The operator is at rest: no speed and no demand.
    fn operator_at_rest(&self, i: &LawInputs) -> bool {
        let still = AT_REST_SPEED;
        self.operator.velocity.abs() < still
            && i.operator_speed.is_none_or(|v| v.abs() < still)
            && i.demand.abs() <= REST_DEMAND_DEADBAND
    }

    /// The feedforward and the reference for one cycle of joystick mode.
    fn feedforward_step(&mut self, i: &LawInputs, mode: &SwayMode) {
        let step = PathStep {
            demand: i.demand,
            operator_speed: i.operator_speed,
            dt: i.dt,
            slowest_omega: i.slowest_omega,
            forecast: i.forecast,
        };
        self.path_step(&step, mode);
        self.residual_step(i, mode);
    }

    /// The operator's own motion, the shaper on it and the reference, one cycle.
    fn path_step(&mut self, i: &PathStep, mode: &SwayMode) {
        let dt = i.dt;
        let before = self.operator.velocity;
        match i.operator_speed {
            Some(v) if v.is_finite() => {
                // The PLC's ramp says exactly where the operator's speed is.
                self.operator.position += 0.5 * (before + v) * dt;
                self.operator.velocity = v;
            }
            _ => {
                self.operator
                    .advance(self.previous_demand, dt, self.max_speed);
                self.operator
                    .bleed_residue(self.previous_demand, dt, self.rest_speed);
                if self.operator.velocity.abs() < SPEED_SNAP
                    && i.demand.abs() <= REST_DEMAND_DEADBAND
                {
                    // The bleed decays for ever; below this it is over.
                    self.operator.velocity = 0.0;
                }
            }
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
        let mut dv = self.operator.velocity - before;
        if self.operator.velocity == 0.0 && dv == 0.0 && i.demand.abs() <= REST_DEMAND_DEADBAND {
            // The operator is at rest, yet the reference would not come to rest: the speed
            // it ends with (now, plus the drive lag's share, the impulses still pending and
            // the jerk limit's debt) is not zero. That happens when the path was restarted
            // at a creeping trolley whose operator speed then stepped to zero without a
            // change the shaper saw (a bypass's end). The difference is shaped to rest like
            // any speed change: a released joystick brings the path to rest, always.
            // (the gap pulse's speed is its own, brought to rest by the pulse)
            let coast = self.reference.v
                + self.reference.a * self.drive_lag
                + self.shaper.pending_speed()
                + self.speed_debt
                - self.gap_pulse.speed();
            if coast.is_finite() && coast.abs() > REST_SPEED {
                dv = -coast;
            }
        }
        dv += self.gap_pulse.step(dt);
        let shaped = self
            .shaper
            .step(dv, dt, mode.omega, &i.forecast, self.mean_delay);
        // Jerk-limit the feedforward as the command limiter will, keeping the speed the limit
        // held back as a debt paid back as soon as the jerk allows: the reference still
        // reaches exactly the shaped (= the operator's) speeds.
        let (u, debt) =
            limit_feedforward(shaped, self.feedforward, self.speed_debt, self.max_jerk, dt);
        self.speed_debt = debt;
        self.advance_reference(u, dt, mode);
        let running = u.abs() > REST_ACCELERATION
            || self.reference.v.abs() > REST_SPEED
            || i.demand.abs() > REST_DEMAND_DEADBAND
            || self.shaper.pending()
            || self.gap_pulse.active()
            || self.speed_debt.abs() > 1e-9;
        self.update_fade(running, dt);
    }

    /// Forgets every speed change not yet shaped out: the operator's and the gap pulse's.
    fn clear_shaper(&mut self) {
        self.shaper.clear();
        self.gap_pulse.clear();
        self.hold_on_path = false;
    }

    fn advance_reference(&mut self, u: f64, dt: f64, mode: &SwayMode) {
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
