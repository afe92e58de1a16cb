//! Path mode in the daemon (control word bit 3): when to plan, running the plan cycle by
//! cycle, and every way out of it. Sans-IO like [`super::core`]: the planner runs off the
//! cycle thread, so this state machine hands out a [`PathJob`] and takes its answer back
//! ([`PathMode::planned`]) whenever it comes; the cycle never waits for it.
//!
//! The life of a request (the pair of registers 14 and 16 with bit 3 set):
//! 1. **Waiting** until the crane is at rest (trolley within [`REST_SPEED`], rope within
//!    [`REST_HOIST_RATE`], the load within [`REST_SWAY`] of below the trolley), the daemon drives it (trusted, ACTIVE on the last write) and a
//!    fresh profile is at hand (status bit 15 while it is missing or stale). Meanwhile the
//!    operator's inputs pass through as read.
//! 2. **Planning:** the job is out; the trolley is held where it is.
//! 3. **Running:** [`PathExecutor`] gives the controller its inputs and the hoist its speed;
//!    status bit 14 tells the PLC to forward the hoist speed command.
//! 4. **Done:** both axes at rest on the target; the trolley held there, bit 14 clear.
//!
//! Ways out, each with a controlled stop of both axes, never a continued move:
//! - the clearance monitor predicts a violation: stopped, then refused (bit 15, reason
//!   `monitor_stop`) until the request changes;
//! - the profile goes stale mid-move: stopped, then refused (`profile_stale`);
//! - the rope leaves the hoist's authority envelope (`path.hoist_envelope_length`,
//!   `hoist_envelope_speed`: a slow, stuck or runaway hoist, a rope reading that stops
//!   following the rope): that command is not written, bit 14 clear on that very write, the
//!   daemon FAULT `authority_exceeded` (the PLC has both axes), then refused
//!   (`hoist_authority`) until the request changes: the trolley stopped as in a controlled
//!   stop once the daemon drives again, the hoist left on the PLC, never planned again on
//!   that hoist;
//! - the target changes mid-move: stopped, then planned anew from rest;
//! - the operator moves the joystick: the path is dropped at once and the joystick drives
//!   (`operator_override`), the hoist back on the PLC's own control (bit 14 clear);
//! - a fault, or anything that makes the daemon stop driving: the PLC has both axes
//!   (ACTIVE clear); once trusted again at rest, the move is planned anew from there.

use std::fmt;

use crate::control::feedforward::planner::{HoistForecast, Plan};
use crate::control::path::hoist_authority::{HoistAuthority, HoistDeviation};
use crate::control::path::{
    PathExecutor, PathPhase, PathPlan, PathRefusal, PathRequest, PathSettings, Profile,
    ProfileSource,
};
use crate::control::ControllerInputs;
use crate::model::CraneParams;

/// Trolley speed below which a path move may start [m/s].
pub const REST_SPEED: f64 = 0.02;
/// Rope speed below which a path move may start [m/s].
pub const REST_HOIST_RATE: f64 = 0.02;
/// Time over which the rope speed is measured [s] (one rate every this long).
pub const RATE_BASELINE: f64 = 0.25;
/// Payload offset (rope length x sway in use) below which a path move may start [m].
pub const REST_SWAY: f64 = 0.1;
/// An operator speed reference beyond this drops a running path [m/s].
pub const OVERRIDE_SPEED: f64 = 0.05;
/// An operator acceleration demand beyond this drops a running path [m/s^2].
pub const OVERRIDE_ACCELERATION: f64 = 0.05;
/// A target pair that moved by more than this is a new request [m].
pub const TARGET_CHANGE: f64 = 0.01;

/// Why path mode is not running (status bit 15, the `reason` label).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PathReason {
    /// Bit 3 without a finite trolley target and hoist target length.
    NoTarget,
    /// No profile has been read (or the fixed one is missing).
    ProfileMissing,
    /// The last profile is older than `path.profile_ttl_ms`.
    ProfileStale,
    /// The planner refused: the profile has a bin without data or is malformed.
    ProfileInvalid,
    /// The planner refused: the target lies outside the profile, below it, or a request
    /// value is unusable.
    Unreachable,
    /// The planner refused: the load cannot be raised clear of the profile.
    NotClearable,
    /// The planner found no clear, sway-free schedule (or no trolley move).
    NoClearPath,
    /// The clearance monitor stopped a running move.
    MonitorStop,
    /// The operator moved the joystick during the move.
    OperatorOverride,
    /// The rope left the hoist's authority envelope (FAULT `authority_exceeded`).
    HoistAuthority,
}

impl PathReason {
    /// Every reason, for the metric's labels.
    pub const ALL: [PathReason; 10] = [
        PathReason::NoTarget,
        PathReason::ProfileMissing,
        PathReason::ProfileStale,
        PathReason::ProfileInvalid,
        PathReason::Unreachable,
        PathReason::NotClearable,
        PathReason::NoClearPath,
        PathReason::MonitorStop,
        PathReason::OperatorOverride,
        PathReason::HoistAuthority,
    ];

    /// The log and metric label.
    pub fn name(self) -> &'static str {
        match self {
            PathReason::NoTarget => "no_target",
            PathReason::ProfileMissing => "profile_missing",
            PathReason::ProfileStale => "profile_stale",
            PathReason::ProfileInvalid => "profile_invalid",
            PathReason::Unreachable => "unreachable_target",
            PathReason::NotClearable => "not_clearable",
            PathReason::NoClearPath => "no_clear_path",
            PathReason::MonitorStop => "monitor_stop",
            PathReason::OperatorOverride => "operator_override",
            PathReason::HoistAuthority => "hoist_authority",
        }
    }

    fn of(refusal: &PathRefusal) -> Self {
        match refusal {
            PathRefusal::Profile(_) => PathReason::ProfileInvalid,
            PathRefusal::InvalidInput { .. }
            | PathRefusal::TargetBelowProfile { .. }
            | PathRefusal::OutsideProfile { .. } => PathReason::Unreachable,
            PathRefusal::NotClearable { .. } => PathReason::NotClearable,
            PathRefusal::NoClearPath(_) | PathRefusal::Trolley(_) => PathReason::NoClearPath,
        }
    }
}

impl fmt::Display for PathReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where path mode is (the `antisway_path_state` gauge).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PathState {
    /// Bit 3 clear.
    #[default]
    Off,
    /// Waiting for rest, a fresh profile or the daemon's drive.
    Waiting,
    /// The plan is being computed.
    Planning,
    /// The move is running (bit 14).
    Running,
    /// A controlled stop of both axes.
    Stopping,
    /// At rest on the target.
    Done,
    /// Refused or dropped until the request changes (bit 15 with a reason).
    Held,
}

impl PathState {
    /// The gauge's value.
    pub fn code(self) -> u8 {
        match self {
            PathState::Off => 0,
            PathState::Waiting => 1,
            PathState::Planning => 2,
            PathState::Running => 3,
            PathState::Stopping => 4,
            PathState::Done => 5,
            PathState::Held => 6,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            PathState::Off => "off",
            PathState::Waiting => "waiting",
            PathState::Planning => "planning",
            PathState::Running => "running",
            PathState::Stopping => "stopping",
            PathState::Done => "done",
            PathState::Held => "held",
        }
    }
}

/// A plan to compute off the cycle thread.
#[derive(Debug, Clone, PartialEq)]
pub struct PathJob {
    pub id: u64,
    pub request: PathRequest,
    pub profile: Profile,
}

/// What path mode did this cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct PathStep {
    /// The controller's inputs (the read's, or the plan's requests).
    pub inputs: ControllerInputs,
    /// The running move's hoist motion for the controller's plans
    /// (`Controller::schedule_hoist`).
    pub hoist_schedule: Option<HoistForecast>,
    /// The running move's checked trolley plan (`Controller::schedule_plan`).
    pub trolley_plan: Option<Plan>,
    /// The hoist speed command [m/s, + = lowering]; 0 unless `active`.
    pub hoist_speed: f64,
    /// Status bit 14: the PLC forwards the hoist speed command.
    pub active: bool,
    pub state: PathState,
    /// Status bit 15 and its reason.
    pub reason: Option<PathReason>,
    /// A refusal or stop that started this cycle, with its message (log and count once).
    pub event: Option<(PathReason, String)>,
    /// The clearance monitor's margin [m] (NaN when no move runs).
    pub margin: f64,
    /// The rope's deviation from the plan, on a cycle the hoist's envelope checked.
    pub hoist_deviation: Option<HoistDeviation>,
    /// The hoist's envelope refused this cycle's command (the core's FAULT
    /// `authority_exceeded`); bit 14 is clear and the hoist command 0.
    pub hoist_refused: bool,
}

/// What a controlled stop leads to once the crane is at rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum After {
    Replan,
    Hold(PathReason),
}

#[derive(Debug, Clone)]
enum Inner {
    Off,
    Waiting,
    Planning {
        id: u64,
        hold: f64,
    },
    Running {
        exec: Box<PathExecutor>,
        t0: f64,
    },
    Stopping {
        exec: Box<PathExecutor>,
        t0: f64,
        then: After,
    },
    Done {
        exec: Box<PathExecutor>,
        t0: f64,
    },
    /// A stopped move at rest: the trolley held where its stop ended, until the request
    /// changes or the operator takes the joystick.
    Stopped {
        exec: Box<PathExecutor>,
        t0: f64,
        reason: PathReason,
    },
    Held(Option<PathReason>),
    /// The hoist's envelope refused the move: the hoist is the PLC's for good (bit 14 never
    /// again), the trolley stopped as in a controlled stop (the executor's withdrawn
    /// positioning request) once the daemon drives again after the FAULT, until the
    /// request changes or the operator takes the joystick.
    Cut {
        exec: Box<PathExecutor>,
        t0: f64,
    },
}

/// Path mode's state between cycles.
#[derive(Debug, Clone)]
pub struct PathMode {
    settings: PathSettings,
    params: CraneParams,
    inner: Inner,
    /// The request being served: (trolley target, hoist target length).
    key: Option<(f64, f64)>,
    profile: Option<Profile>,
    /// Wall time of the last good profile read [s] (fixed profile: never stale).
    profile_at: f64,
    last_profile_try: Option<f64>,
    next_id: u64,
    outbox: Option<PathJob>,
    /// (crane time, rope length) the hoist rate is measured from: at least
    /// [`RATE_BASELINE`] old, so a rope encoder's resolution (1 mm in 10 ms reads as
    /// 0.1 m/s) does not keep the crane from ever being at rest.
    last_length: Option<(f64, f64)>,
    hoist_rate: f64,
    /// The sway in use at the last controller step [rad].
    sway: f64,
    /// And its rate [rad/s].
    sway_rate: f64,
    /// Bit 3 in the last read.
    requested: bool,
    /// Wall time bit 3 was last set [s]: the first profile read gets one TTL to arrive.
    requested_since: Option<f64>,
    event: Option<(PathReason, String)>,
    last_reason: Option<PathReason>,
    /// The hoist's authority envelope over the running move.
    hoist: HoistAuthority,
}

fn finite_pair(i: &ControllerInputs) -> Option<(f64, f64)> {
    match (i.target_position, i.hoist_target) {
        (Some(x), Some(l)) if x.is_finite() && l.is_finite() => Some((x, l)),
        _ => None,
    }
}

impl PathMode {
    pub fn new(settings: PathSettings, params: CraneParams) -> Self {
        let fixed = settings.profile_source == ProfileSource::Fixed;
        let settings_envelope = settings.hoist_envelope();
        let profile = fixed
            .then(|| {
                Profile::new(
                    settings.profile_start,
                    settings.bin_width,
                    settings.fixed_profile.clone(),
                )
                .ok()
            })
            .flatten();
        Self {
            settings,
            params,
            inner: Inner::Off,
            key: None,
            profile,
            profile_at: f64::INFINITY,
            last_profile_try: None,
            next_id: 0,
            outbox: None,
            last_length: None,
            hoist_rate: 0.0,
            sway: 0.0,
            sway_rate: 0.0,
            requested: false,
            requested_since: None,
            event: None,
            last_reason: None,
            hoist: HoistAuthority::new(settings_envelope),
        }
    }

    pub fn settings(&self) -> &PathSettings {
        &self.settings
    }

    /// Bit 3 in the last read.
    pub fn requested(&self) -> bool {
        self.requested
    }

    /// Where path mode is.
    pub fn state(&self) -> PathState {
        match &self.inner {
            Inner::Off => PathState::Off,
            Inner::Waiting => PathState::Waiting,
            Inner::Planning { .. } => PathState::Planning,
            Inner::Running { .. } => PathState::Running,
            Inner::Stopping { .. } => PathState::Stopping,
            Inner::Done { .. } => PathState::Done,
            Inner::Stopped { .. } | Inner::Held(_) | Inner::Cut { .. } => PathState::Held,
        }
    }

    /// Whether a PLC profile read is due at wall time `now` [s]: path mode requested, the
    /// profile from the PLC, and `path.profile_period_ms` since the last try.
    pub fn profile_due(&self, now: f64) -> bool {
        self.requested
            && self.settings.profile_source == ProfileSource::Plc
            && self
                .last_profile_try
                .is_none_or(|t| now - t >= self.settings.profile_period_ms / 1000.0 - 1e-9)
    }

    /// The result of a profile read tried at wall time `at` [s]: the bins, or `None` when
    /// the read failed (the profile then ages).
    pub fn profile_read(&mut self, bins: Option<Vec<f64>>, at: f64) {
        self.last_profile_try = Some(at);
        let Some(bins) = bins else {
            return;
        };
        // A malformed profile (wrong length, negative widths) is as good as none; the
        // planner refuses bins without data itself.
        if let Ok(p) = Profile::new(self.settings.profile_start, self.settings.bin_width, bins) {
            // A running move's monitor checks against what the PLC sees now.
            match &mut self.inner {
                Inner::Running { exec, .. }
                | Inner::Stopping { exec, .. }
                | Inner::Stopped { exec, .. }
                | Inner::Cut { exec, .. }
                | Inner::Done { exec, .. } => exec.set_profile(p.clone()),
                _ => {}
            }
            self.profile = Some(p);
            self.profile_at = at;
        }
    }

    fn profile_fresh(&self, now: f64) -> Option<PathReason> {
        let ttl = self.settings.profile_ttl_ms / 1000.0;
        let waited = self.requested_since.is_none_or(|t| now - t > ttl);
        match &self.profile {
            // The first read is still on its way.
            None if !waited => None,
            None => Some(PathReason::ProfileMissing),
            Some(_) if self.settings.profile_source == ProfileSource::Fixed => None,
            Some(_) if now - self.profile_at > self.settings.profile_ttl_ms / 1000.0 => {
                Some(PathReason::ProfileStale)
            }
            Some(_) => None,
        }
    }

    /// The job to hand to the planner, once.
    pub fn take_job(&mut self) -> Option<PathJob> {
        self.outbox.take()
    }

    /// The planner's answer to job `id`, arriving at crane time `t` [s]. An answer to a
    /// job no longer waited for is dropped.
    pub fn planned(&mut self, id: u64, result: Result<PathPlan, PathRefusal>, t: f64) {
        let Inner::Planning { id: waiting, .. } = self.inner else {
            return;
        };
        if waiting != id {
            return;
        }
        match result {
            Ok(plan) => {
                let Some(profile) = self.profile.clone() else {
                    self.inner = Inner::Waiting;
                    return;
                };
                let exec = PathExecutor::new(plan, profile, self.settings.clone(), &self.params);
                self.hoist = HoistAuthority::new(self.settings.hoist_envelope());
                self.inner = Inner::Running {
                    exec: Box::new(exec),
                    t0: t,
                };
            }
            Err(refusal) => {
                let reason = PathReason::of(&refusal);
                self.event = Some((reason, refusal.to_string()));
                self.inner = Inner::Held(Some(reason));
            }
        }
    }

    /// The sway in use at the last controller step [rad] (the executor's monitor uses it).
    /// With it, the observer's sway rate [rad/s] (the landing's forecast of the swing).
    pub fn note_sway(&mut self, sway: f64, rate: f64) {
        if sway.is_finite() {
            self.sway = sway;
        }
        self.sway_rate = if rate.is_finite() { rate } else { 0.0 };
    }

    /// The crane is out of the daemon's hands (a fault, a missing read): a running move is
    /// over; it is planned anew from rest once the daemon drives again.
    pub fn interrupt(&mut self) {
        if matches!(
            self.inner,
            Inner::Planning { .. } | Inner::Running { .. } | Inner::Stopping { .. }
        ) {
            self.inner = Inner::Waiting;
        }
        self.last_length = None;
    }

    /// One cycle on the validated `inputs` at crane time `t` and wall time `now` [s].
    /// `requested`: bit 3; `drives`: the daemon is trusted, asked to drive (enable, not
    /// shadow) and its last write was ACTIVE; `measured`: the inputs were read, not
    /// predicted (a coast's rope is the last read's: the hoist's envelope judges only reads).
    pub fn cycle(
        &mut self,
        inputs: &ControllerInputs,
        requested: bool,
        drives: bool,
        measured: bool,
        t: f64,
        now: f64,
    ) -> PathStep {
        self.requested = requested;
        if !requested {
            self.requested_since = None;
        } else if self.requested_since.is_none() {
            self.requested_since = Some(now);
        }
        match self.last_length {
            Some((t_last, l_last)) if t - t_last >= RATE_BASELINE => {
                self.hoist_rate = (inputs.cable_length - l_last) / (t - t_last);
                self.last_length = Some((t, inputs.cable_length));
            }
            Some((t_last, _)) if t >= t_last => {}
            // The first read, or time went back: start again (a rate unknown is a moving rope).
            _ => {
                self.hoist_rate = f64::INFINITY;
                self.last_length = Some((t, inputs.cable_length));
            }
        }
        let mut step = PathStep {
            inputs: *inputs,
            hoist_schedule: None,
            trolley_plan: None,
            hoist_speed: 0.0,
            active: false,
            state: PathState::Off,
            reason: None,
            event: None,
            margin: f64::NAN,
            hoist_deviation: None,
            hoist_refused: false,
        };
        if !requested {
            self.inner = Inner::Off;
            self.key = None;
            self.last_reason = None;
            return step;
        }
        let key = finite_pair(inputs);
        let changed = match (key, self.key) {
            (Some(a), Some(b)) => {
                (a.0 - b.0).abs() > TARGET_CHANGE || (a.1 - b.1).abs() > TARGET_CHANGE
            }
            (a, b) => a.is_some() != b.is_some(),
        };
        self.key = key;
        let overriding = inputs
            .operator_speed_reference
            .is_some_and(|r| r.abs() > OVERRIDE_SPEED)
            || inputs.operator_acceleration.abs() > OVERRIDE_ACCELERATION;
        let stale = self.profile_fresh(now);
        let at_rest = inputs.trolley_velocity.abs() <= REST_SPEED
            && self.hoist_rate.abs() <= REST_HOIST_RATE
            && (self.sway * inputs.cable_length).abs() <= REST_SWAY
            && inputs.mass.is_finite();
        let Some((target, target_length)) = key else {
            self.inner = Inner::Waiting;
            step.state = PathState::Waiting;
            return self.finish(step, Some(PathReason::NoTarget));
        };
        let inner = std::mem::replace(&mut self.inner, Inner::Off);
        let (inner, reason) = match inner {
            Inner::Off | Inner::Waiting => {
                if let Some(r) = stale {
                    (Inner::Waiting, Some(r))
                } else if drives && at_rest && !overriding {
                    match &self.profile {
                        Some(profile) => {
                            let id = self.next_id;
                            self.next_id += 1;
                            self.outbox = Some(PathJob {
                                id,
                                request: PathRequest {
                                    start: inputs.trolley_position,
                                    start_length: inputs.cable_length,
                                    target,
                                    target_length,
                                    mass: inputs.mass,
                                    sway_sensor: inputs.sway_angle.is_some(),
                                },
                                profile: profile.clone(),
                            });
                            hold(&mut step, inputs.trolley_position);
                            (
                                Inner::Planning {
                                    id,
                                    hold: inputs.trolley_position,
                                },
                                None,
                            )
                        }
                        // The first profile read is still on its way.
                        None => (Inner::Waiting, None),
                    }
                } else {
                    (Inner::Waiting, None)
                }
            }
            Inner::Planning { id, hold: x } => {
                if overriding {
                    self.dropped(
                        PathReason::OperatorOverride,
                        "the joystick moved while planning",
                    )
                } else if changed || !drives {
                    (Inner::Waiting, None)
                } else {
                    hold(&mut step, x);
                    (Inner::Planning { id, hold: x }, stale)
                }
            }
            Inner::Running { mut exec, t0 } => {
                if overriding {
                    self.dropped(
                        PathReason::OperatorOverride,
                        "the joystick moved during the path move; the operator drives",
                    )
                } else if !drives {
                    (Inner::Waiting, None)
                } else {
                    let then = if changed {
                        Some(After::Replan)
                    } else {
                        stale.map(After::Hold)
                    };
                    if let Some(then) = then {
                        if let After::Hold(r) = then {
                            self.event = Some((
                                r,
                                "the obstacle profile went stale during the move: controlled stop"
                                    .to_owned(),
                            ));
                        }
                        exec.stop();
                        self.run(&mut step, &mut exec, t - t0, true);
                        (Inner::Stopping { exec, t0, then }, stale)
                    } else {
                        let (phase, plan_length) = self.run(&mut step, &mut exec, t - t0, true);
                        let refused = if measured && step.active {
                            self.judge_hoist(&mut step, t, inputs.cable_length, plan_length)
                        } else {
                            false
                        };
                        match phase {
                            _ if refused => {
                                exec.stop();
                                (Inner::Cut { exec, t0 }, Some(PathReason::HoistAuthority))
                            }
                            PathPhase::Stopped => match exec.blocked_ahead() {
                                // A new profile blocks the rest of the move: stop now and
                                // plan again from rest on it.
                                Some(at) => {
                                    self.event = Some((
                                        PathReason::MonitorStop,
                                        format!(
                                            "the new obstacle profile blocks the move {:.1} s ahead: controlled stop, planned again from rest",
                                            at - (t - t0)
                                        ),
                                    ));
                                    (
                                        Inner::Stopping {
                                            exec,
                                            t0,
                                            then: After::Replan,
                                        },
                                        None,
                                    )
                                }
                                None => {
                                    self.event = Some((
                                        PathReason::MonitorStop,
                                        format!(
                                            "the clearance monitor predicts the load {:.2} m into the clearance: controlled stop",
                                            -step.margin
                                        ),
                                    ));
                                    (
                                        Inner::Stopping {
                                            exec,
                                            t0,
                                            then: After::Hold(PathReason::MonitorStop),
                                        },
                                        Some(PathReason::MonitorStop),
                                    )
                                }
                            },
                            PathPhase::Done if !step.active => (Inner::Done { exec, t0 }, None),
                            _ => (Inner::Running { exec, t0 }, None),
                        }
                    }
                }
            }
            Inner::Stopping { mut exec, t0, then } => {
                if overriding {
                    self.dropped(
                        PathReason::OperatorOverride,
                        "the joystick moved during a stop",
                    )
                } else {
                    self.run(&mut step, &mut exec, t - t0, true);
                    let reason = match then {
                        After::Hold(r) => Some(r),
                        After::Replan => None,
                    };
                    if !drives {
                        (Inner::Held(reason), reason)
                    } else if at_rest && !step.active {
                        let next = match then {
                            After::Replan => Inner::Waiting,
                            After::Hold(reason) => Inner::Stopped { exec, t0, reason },
                        };
                        (next, reason)
                    } else {
                        (Inner::Stopping { exec, t0, then }, reason)
                    }
                }
            }
            Inner::Done { mut exec, t0 } => {
                if changed {
                    (Inner::Waiting, None)
                } else if overriding || !drives {
                    (Inner::Held(None), None)
                } else {
                    self.run(&mut step, &mut exec, t - t0, false);
                    (Inner::Done { exec, t0 }, None)
                }
            }
            Inner::Stopped {
                mut exec,
                t0,
                reason,
            } => {
                if changed {
                    (Inner::Waiting, None)
                } else if overriding || !drives {
                    (Inner::Held(Some(reason)), Some(reason))
                } else {
                    self.run(&mut step, &mut exec, t - t0, true);
                    (Inner::Stopped { exec, t0, reason }, Some(reason))
                }
            }
            Inner::Cut { mut exec, t0 } => {
                if changed {
                    (Inner::Waiting, None)
                } else if overriding {
                    self.dropped(
                        PathReason::OperatorOverride,
                        "the joystick moved after the hoist's envelope refused the move",
                    )
                } else {
                    // The trolley's stop; the hoist stays on the PLC (bit 14 never set).
                    self.run(&mut step, &mut exec, t - t0, false);
                    (Inner::Cut { exec, t0 }, Some(PathReason::HoistAuthority))
                }
            }
            Inner::Held(r) => {
                if changed {
                    (Inner::Waiting, None)
                } else {
                    (Inner::Held(r), r)
                }
            }
        };
        self.inner = inner;
        step.state = self.state();
        self.finish(step, reason)
    }

    /// The hoist's envelope on this cycle's rope `lo` against the plan's `plan_length`
    /// [m] at crane time `t` [s]; `true`: refused (the command is withdrawn from `step`, the
    /// event set).
    fn judge_hoist(&mut self, step: &mut PathStep, t: f64, lo: f64, plan_length: f64) -> bool {
        match self.hoist.check(t, lo, plan_length) {
            Ok(d) => {
                step.hoist_deviation = Some(d);
                false
            }
            Err(d) => {
                step.hoist_deviation = Some(d);
                step.hoist_refused = true;
                step.active = false;
                step.hoist_speed = 0.0;
                let e = self.settings.hoist_envelope();
                self.event = Some((
                    PathReason::HoistAuthority,
                    format!(
                        "the rope is {:+.3} m from the plan's {plan_length:.2} m, its deviation changing at {:+.3} m/s (envelope {} m, {} m/s): FAULT authority_exceeded, the hoist back on the PLC",
                        d.length, d.speed, e.length, e.speed
                    ),
                ));
                true
            }
        }
    }

    /// Steps the executor: its inputs for the controller, and (when `drive_hoist`) its
    /// hoist speed with bit 14. Returns the phase and the plan's rope length [m].
    fn run(
        &self,
        step: &mut PathStep,
        exec: &mut PathExecutor,
        t: f64,
        drive_hoist: bool,
    ) -> (PathPhase, f64) {
        let c = exec.cycle(t, &step.inputs, self.sway, self.sway_rate);
        step.inputs = c.inputs;
        step.hoist_schedule = c.hoist_schedule;
        step.trolley_plan = c.trolley_plan;
        step.margin = c.margin;
        // The plan's end is a time; the move ends when the hoist is on its target too
        // (the executor stops the hoist within 5 mm of it).
        let moving = match c.phase {
            PathPhase::Raising | PathPhase::Travelling | PathPhase::Landing => true,
            // The end of the plan is a time; the hoist may still be on its way (5 mm), and
            // a stop may still be finishing a raise to the clear length.
            PathPhase::Done | PathPhase::Stopped => c.hoist_speed != 0.0,
        };
        step.active = drive_hoist && moving;
        let limit = self.settings.hoist_speed_empty;
        step.hoist_speed = if step.active && c.hoist_speed.is_finite() {
            c.hoist_speed.clamp(-limit, limit)
        } else {
            0.0
        };
        (c.phase, c.plan_length)
    }

    fn dropped(&mut self, reason: PathReason, why: &str) -> (Inner, Option<PathReason>) {
        self.event = Some((reason, why.to_owned()));
        (Inner::Held(Some(reason)), Some(reason))
    }

    fn finish(&mut self, mut step: PathStep, reason: Option<PathReason>) -> PathStep {
        step.reason = reason;
        // A refusal is an event once per episode: the planner's or a stop's own message,
        // else the first cycle a waiting reason shows.
        step.event = self.event.take().or_else(|| match reason {
            Some(r) if self.last_reason != Some(r) => Some((r, waiting_message(r))),
            _ => None,
        });
        self.last_reason = reason;
        step
    }
}

fn waiting_message(r: PathReason) -> String {
    match r {
        PathReason::NoTarget => {
            "path mode requested without a finite trolley target (14) and hoist target (16)"
                .to_owned()
        }
        PathReason::ProfileMissing => {
            "path mode requested but no obstacle profile has been read".to_owned()
        }
        PathReason::ProfileStale => {
            "the obstacle profile is older than path.profile_ttl_ms".to_owned()
        }
        other => other.name().to_owned(),
    }
}

/// Holds the trolley at `x` (positioning on its own position), the hoist still.
fn hold(step: &mut PathStep, x: f64) {
    let i = &mut step.inputs;
    i.positioning = true;
    i.target_position = Some(x);
    i.operator_acceleration = 0.0;
    i.operator_speed_reference = Some(0.0);
    i.hoist_target = None;
    i.hoist_speed = None;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mode() -> PathMode {
        let settings = PathSettings {
            profile_source: ProfileSource::Fixed,
            fixed_profile: vec![30.0; 40],
            ..PathSettings::default()
        };
        PathMode::new(settings, CraneParams::default())
    }

    fn read(rope: f64) -> ControllerInputs {
        ControllerInputs {
            trolley_position: 0.0,
            trolley_velocity: 0.0,
            cable_length: rope,
            mass: 30_000.0,
            sway_angle: Some(0.0),
            operator_acceleration: 0.0,
            operator_speed_reference: Some(0.0),
            enable: true,
            shadow: false,
            positioning: false,
            target_position: Some(20.0),
            hoist_target: Some(20.0),
            hoist_speed: None,
        }
    }

    /// Cycles at 10 ms with the rope reading `rope(k)`; when the first job was handed out.
    fn first_job(rope: impl Fn(u32) -> f64) -> Option<f64> {
        let mut m = mode();
        for k in 0..200 {
            let t = f64::from(k) * 0.01;
            m.cycle(&read(rope(k)), true, true, true, t, t);
            if m.take_job().is_some() {
                return Some(t);
            }
        }
        None
    }

    #[test]
    fn a_rope_encoders_resolution_is_rest_and_a_moving_rope_is_not() {
        // A still rope on a 1 mm encoder flickering between two counts: at rest.
        let t = first_job(|k| 20.0 + 0.001 * f64::from(k % 2)).expect("never at rest");
        assert!(t <= 0.3, "{t}");
        // A rope paying out at 0.05 m/s: never at rest.
        assert_eq!(first_job(|k| 20.0 + 0.0005 * f64::from(k)), None);
    }

    #[test]
    fn without_bit_3_nothing_is_planned_and_nothing_is_refused() {
        let mut m = mode();
        for k in 0..100 {
            let t = f64::from(k) * 0.01;
            let s = m.cycle(&read(20.0), false, true, true, t, t);
            assert!(s.reason.is_none() && !s.active && s.hoist_speed == 0.0);
            assert_eq!(s.inputs, read(20.0));
        }
        assert!(m.take_job().is_none());
    }
}
