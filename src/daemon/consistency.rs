//! Analytical redundancy: the crane's signals checked against each other and against what
//! the drive can physically do. Each value may be plausible alone and still be a lie: a
//! trolley-position register that steps +50 m on a parked crane is within every bound, but
//! the velocity says the trolley did not move. Pure: the caller passes the time (crane
//! seconds on a monotonic clock); no clock, no I/O.
//!
//! Residuals (one per signal), each a leaky sum `e <- lambda e + r` with
//! `lambda = exp(-dt / RESIDUAL_TAU)`: a one-read glitch of the sampling (a read that saw a
//! PLC scan one scan older than the previous one) gives `+r` then `-r` and cancels, a step
//! stays in the sum and decays with `RESIDUAL_TAU`, so a lasting offset (a re-homed
//! encoder) is a fault episode that clears by itself once the increments agree again.
//! - **position**: `r = (x_k - x_{k-1}) - (v_k + v_{k-1}) dt / 2` (the trapezoid of the two
//!   velocity readings: exact for a linear velocity, so a jerk-limited move leaves
//!   millimetres). Signed sum: sampling skew cancels.
//! - **position, slowly**: the same `r` summed with [`DRIFT_TAU`]: a position that drifts
//!   away from what the velocity says (an encoder that slips or drifts, and a daemon
//!   that would otherwise drive the trolley after it) builds up `DRIFT_TAU x` the drift
//!   rate; the threshold [`DRIFT_TOLERANCE`] plus [`SCALE_TOLERANCE`] of the distance
//!   travelled meanwhile (a velocity signal a few per cent off the encoder's scale). A
//!   step is the fast residual's: when a fast episode ends (the step has been judged, a
//!   re-homed encoder accepted), the slow sum starts afresh, so it never holds a fault
//!   for a step longer than the fast one does; noise telescopes in both sums.
//!   A slow episode also ends once the readings **agree again**: the position change
//!   over the last `AGREE_WINDOW` (2 s) less the velocity integral over it stays within
//!   `AGREE_FLOOR` plus the scale share of that distance and the read's skew, for
//!   [`AGREE_CONFIRM`] (module `agreement`). Left to decay, the slow sum of a 10 s velocity lie (a few metres)
//!   held the fault 43-60 s after the signals agreed again. The return to ACTIVE then
//!   rejoins the operator's path as after any fault (within the rejoin distance, never
//!   toward a path left elsewhere with the operator at rest): right when the velocity
//!   lied. When the position lied (an encoder that slipped and counts true again from
//!   an offset), the drive says so: see "Which signal lied" below.
//! - **velocity**: `r = max(0, |v_k - v_{k-1}| - a_max dt)` with `a_max` =
//!   [`ACCELERATION_FACTOR`] x `controller.limits.max_acceleration` (the drive cannot
//!   accelerate faster; the factor covers an emergency stop and the drive lag, whose true
//!   value may be 0.025-0.2 s). Sum of the excess: an alternating velocity cannot cancel.
//! - **velocity against the drive** (while the PLC forwards the daemon's command): `r =
//!   (v_k - v_{k-1}) - a_d dt`, `a_d` the written command through the nominal drive lag
//!   (`controller.drive_lag`), summed with the slower [`DRIVE_TAU`]: a velocity that moves
//!   without a command (a drifting or wrongly scaled signal, a trolley pushed, a drive
//!   that does not follow) builds up `tau x` the unexplained acceleration. A true lag of
//!   0.025-0.2 s against the nominal 0.05 s leaves at most `max_acceleration x 0.15 s`.
//! - **cable length**: `r = max(0, |L_k - L_{k-1}| - HOIST_SPEED dt)`: no hoist moves the
//!   rope faster.
//! - **mass**: `r = max(0, |m_k - m_{k-1}| - (MASS_RATE dt + MASS_NOISE))`: a load is
//!   taken up or set down through the ropes' stretch and the PLC's load-cell filter (the
//!   simulator spreads a pick-up over `sim::plant::sensor::LOAD_TRANSFER_TIME`), never in one
//!   read; [`MASS_NOISE`] is the per-read allowance for load-cell noise. While the hoist
//!   moves (a lift-off or a landing, where the load transfers at hoist speed) the rate
//!   bound is [`MASS_RATE_HOISTING`].
//!
//! Every threshold is widened by what its signal can change within the read's skew
//! ([`Reading::skew`]: a cycle that ran late got newer data than its time stamp says; the
//! validator bounds the skew by the read's time to live), so a loaded host or a
//! time-scaled simulator (`cycle.time_scale`) is no false alarm.
//!
//! **Which signal lied.** A position episode that opens without a step has the same
//! residual whether the position drifted or the velocity lied. The drive is the third
//! signal ([`ConsistencyMonitor::blames_position`]): while the PLC forwards the daemon's
//! command, the velocity's change less what the command explains through the drive lag,
//! summed since the forwarding began, is a lying velocity's error, and a slipping
//! encoder's lag mismatch. Blamed, the position is dead-reckoned from where the velocity
//! put the trolley (the reading less the agreement window's residual), and the reading's
//! offset from that at the episode's end is a coordinate change (`take_coordinate_shift`).
//!
//! A residual past its threshold for [`CONFIRM_CYCLES`] consecutive reads, or past
//! [`GROSS_FACTOR`] times it on one read, names the signal ([`ConsistencyMonitor::check`]);
//! it stays named while the residual is past the threshold. The sway sensor against the model is `control::sense::sway_monitor`'s job: the
//! daemon reports its rejection under the same `sway_angle` label (no FAULT: the
//! sensorless estimate takes over).

mod agreement;

use crate::plc::Signal;
use agreement::{AgreementWindow, AGREE_FLOOR, AGREE_WINDOW};

/// Time constant of every residual's leaky sum [s].
pub const RESIDUAL_TAU: f64 = 0.2;
/// Consecutive reads a residual must stay past its threshold before the signal is named
/// (30 ms at the 10 ms cycle: well inside the 100 ms goal, and a one-read glitch never
/// trips it).
pub const CONFIRM_CYCLES: u32 = 3;
/// A residual past this many times its threshold is named at once, without waiting for
/// the confirmation: a sampling glitch is a fraction of the threshold, a lie this large is
/// never acted on even for one cycle.
pub const GROSS_FACTOR: f64 = 3.0;
/// A gap between two reads longer than this [s] restarts the residuals (the trapezoid no
/// longer describes the motion in between).
pub const MAX_GAP: f64 = 0.25;

/// Position residual threshold [m]: encoder resolution (1 mm), f32 at 1000 m (61 um) and
/// the sampling skew of a read, with margin.
pub const POSITION_TOLERANCE: f64 = 0.1;
/// Extra position tolerance per m/s of trolley speed [s]: a read whose PLC data is up to
/// this much older or newer than the previous one's (scan period, request latency, host
/// jitter) shifts the increment by `|v|` times it until the next read takes it back.
pub const POSITION_SKEW: f64 = 0.05;
/// Time constant of the slow position residual [s].
pub const DRIFT_TAU: f64 = 10.0;
/// Slow position residual threshold at rest [m]: a drift of 5 mm/s is named after about
/// 12 s, one of 5 cm/s after 1 s (the trolley driven after it moves as far, 50 mm).
pub const DRIFT_TOLERANCE: f64 = 0.05;
/// How long the window's residual must stay within its threshold before a slow position
/// episode ends [s] (the release's hysteresis, on top of the window itself).
pub const AGREE_CONFIRM: f64 = 1.0;
/// Scale difference allowed between the velocity signal and the position encoder (wheel
/// wear, slip, a speed feedback from the motor side): 3 %.
pub const SCALE_TOLERANCE: f64 = 0.03;
/// `a_max` of the velocity residual, in multiples of `controller.limits.max_acceleration`.
pub const ACCELERATION_FACTOR: f64 = 3.0;
/// Velocity residual threshold [m/s]: sum of the excess over `a_max dt` (velocity
/// resolution 1 mm/s; a read skewed by 50 ms at 1 m/s^2 is 0.05 m/s, twice).
pub const VELOCITY_TOLERANCE: f64 = 0.3;
/// The share of the position residual's mean velocity error over the window that the
/// velocity's own residual against the drive may have when the position reading is blamed
/// for an episode ([`ConsistencyMonitor::check`]).
pub const BLAME_SHARE: f64 = 0.25;
/// Time constant of the velocity-against-the-drive residual [s]: long enough that a drift
/// of 0.15 m/s^2 unexplained by the command reaches [`DRIVE_TOLERANCE`].
pub const DRIVE_TAU: f64 = 2.0;
/// Velocity-against-the-drive threshold [m/s]: twice the worst lag mismatch at the
/// acceleration limit (1 m/s^2 x 0.15 s).
pub const DRIVE_TOLERANCE: f64 = 0.3;

/// Velocity-against-the-drive threshold of the fast sum ([`RESIDUAL_TAU`]) [m/s]: within
/// 0.2 s the lag mismatch changes the velocity by at most 0.15 s x the command's change in
/// 0.2 s at the jerk limit (4 m/s^3: 0.8 m/s^2), 0.12 m/s. A velocity step of 0.2 m/s with
/// no command is named within 30 ms.
pub const DRIVE_FAST_TOLERANCE: f64 = 0.2;

/// Fastest rope speed of any hoist [m/s] (quay cranes hoist an empty spreader at up to
/// 3-3.5 m/s).
pub const HOIST_SPEED: f64 = 5.0;
/// Cable-length residual threshold [m] (encoder resolution 1 mm, skew at 2 m/s x 50 ms).
pub const CABLE_LENGTH_TOLERANCE: f64 = 0.3;
/// Fastest load transfer while the hoist stands [kg/s]: a 30 t container taken up in 0.5 s.
pub const MASS_RATE: f64 = 60_000.0;
/// Fastest load transfer while the hoist moves [kg/s] (a lift-off at hoist speed).
pub const MASS_RATE_HOISTING: f64 = 300_000.0;
/// Rope speed above which the hoist counts as moving for the mass check [m/s].
pub const HOIST_MOVING: f64 = 0.05;
/// Per-read allowance for load-cell noise [kg] (5 sigma of a 400 kg-noise load cell).
pub const MASS_NOISE: f64 = 2_000.0;
/// Mass residual threshold [kg].
pub const MASS_TOLERANCE: f64 = 8_000.0;

/// One validated read, as the residuals need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Trolley position [m].
    pub position: f64,
    /// Trolley velocity [m/s].
    pub velocity: f64,
    /// Hoist (unstretched cable) length [m].
    pub cable_length: f64,
    /// Load-cell mass [kg]; NaN while the controller holds the last good one.
    pub mass: f64,
    /// How far the PLC's sampling of this read may lie from its time stamp [s of crane
    /// time]: the time from the scheduled read to the write (a late cycle sends its request
    /// late and gets newer data than its stamp says). Widens every threshold by what the
    /// signal can change in that time.
    pub skew: f64,
    /// The acceleration command [m/s^2] the drive had since the previous read, when the
    /// PLC forwards the daemon's (status ACTIVE); `None` in bypass (the PLC's own ramp,
    /// not modelled here).
    pub commanded: Option<f64>,
}

/// One residual: its leaky sum and how many reads in a row it has been past its threshold.
#[derive(Debug, Clone, Copy, Default)]
struct Residual {
    sum: f64,
    over: u32,
}

impl Residual {
    /// Adds `r` (after decaying by `lambda`); whether the sum is past `tolerance` for
    /// [`CONFIRM_CYCLES`] reads in a row, or past [`GROSS_FACTOR`] times it. A non-finite
    /// `r` counts as past.
    fn feed(&mut self, r: f64, lambda: f64, tolerance: f64) -> bool {
        self.sum = lambda * self.sum + r;
        if !self.sum.is_finite() {
            self.sum = f64::INFINITY;
        }
        if self.sum.abs() > tolerance {
            self.over = self.over.saturating_add(1);
        } else {
            self.over = 0;
        }
        self.over >= CONFIRM_CYCLES || self.sum.abs() > GROSS_FACTOR * tolerance
    }

    /// As [`Residual::feed`] without the gross test: a slow sum judges drifts, and a step
    /// (the fast sum's to judge) must not name the signal at once through it.
    fn feed_slow(&mut self, r: f64, lambda: f64, tolerance: f64) -> bool {
        let _ = self.feed(r, lambda, tolerance);
        self.over >= CONFIRM_CYCLES
    }

    fn value(&self) -> f64 {
        self.sum
    }
}

/// The residuals' values after the last read (for tests, logs and the docs' tables).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Residuals {
    /// Position [m].
    pub position: f64,
    /// Position, slowly (drift) [m].
    pub drift: f64,
    /// Velocity [m/s].
    pub velocity: f64,
    /// Cable length [m].
    pub cable_length: f64,
    /// Mass [kg].
    pub mass: f64,
    /// Velocity against the drive's command [m/s].
    pub drive: f64,
}

/// See the module docs.
#[derive(Debug, Clone)]
pub struct ConsistencyMonitor {
    /// `a_max` of the velocity residual [m/s^2].
    max_acceleration: f64,
    previous: Option<(f64, Reading)>,
    /// The last finite mass and its time (a held mass is skipped, not compared).
    previous_mass: Option<f64>,
    position: Residual,
    drift: Residual,
    /// Distance travelled, summed like `drift` [m] (its threshold's scale share).
    travelled: f64,
    /// The readings over the last window, and how long they have agreed during a slow
    /// episode [s].
    agree: AgreementWindow,
    agreed_for: f64,
    velocity: Residual,
    cable_length: Residual,
    mass: Residual,
    drive: Residual,
    /// The velocity against the drive with [`RESIDUAL_TAU`]: a velocity step.
    drive_fast: Residual,
    /// The fast position and velocity residuals were past their thresholds on the last read
    /// (when such an episode ends, the slow sums restart).
    fast_flagged: (bool, bool),
    /// The trolley's position dead-reckoned on the velocity through a position episode
    /// (`None` outside one) [m] with the step that opened it (NaN: it opened without one)
    /// and whether the drive blamed the position reading ([`ConsistencyMonitor::blames_position`]),
    /// and the coordinate shift found when one ended.
    reckoned: Option<(f64, f64, bool)>,
    /// The distance dead-reckoned through the episode [m] (the reckoning's scale share).
    reckoned_distance: f64,
    coordinate_shift: f64,
    /// The agreement window's last (residual, distance) [m].
    window: Option<(f64, f64)>,
    /// How long the PLC has forwarded the daemon's command without a break [s], and the
    /// velocity change unexplained by it over that time (the drive residual, not leaky)
    /// [m/s].
    forwarded_for: f64,
    drive_total: f64,
    /// When the velocity was last named [s] (a velocity lie also moves the position
    /// residual: it is never blamed on the position within a window of it).
    velocity_named_at: f64,
    /// The nominal drive lag [s] and the modelled drive acceleration (`None`: not
    /// forwarding, seeded on the next forwarded read).
    drive_lag: f64,
    drive_acceleration: Option<f64>,
}

impl ConsistencyMonitor {
    /// `max_acceleration`: `controller.limits.max_acceleration` [m/s^2].
    pub fn new(max_acceleration: f64) -> Self {
        let a = if max_acceleration.is_finite() && max_acceleration > 0.0 {
            max_acceleration
        } else {
            1.0
        };
        Self {
            max_acceleration: ACCELERATION_FACTOR * a,
            previous: None,
            previous_mass: None,
            position: Residual::default(),
            drift: Residual::default(),
            travelled: 0.0,
            agree: AgreementWindow::default(),
            agreed_for: 0.0,
            velocity: Residual::default(),
            cable_length: Residual::default(),
            mass: Residual::default(),
            drive: Residual::default(),
            drive_fast: Residual::default(),
            fast_flagged: (false, false),
            reckoned: None,
            reckoned_distance: 0.0,
            coordinate_shift: 0.0,
            window: None,
            forwarded_for: 0.0,
            drive_total: 0.0,
            velocity_named_at: f64::NEG_INFINITY,
            drive_lag: 0.0,
            drive_acceleration: None,
        }
    }

    /// The nominal drive lag [s] (`controller.drive_lag`) for the residual against the
    /// command.
    pub fn with_drive_lag(mut self, lag: f64) -> Self {
        self.drive_lag = if lag.is_finite() && lag > 0.0 {
            lag
        } else {
            0.0
        };
        self
    }

    /// Forgets the history (the next read starts the residuals afresh).
    pub fn reset(&mut self) {
        *self =
            Self::new(self.max_acceleration / ACCELERATION_FACTOR).with_drive_lag(self.drive_lag);
    }

    /// How far the position reading's coordinates moved [m] during a position episode that
    /// just ended (0 otherwise; taken once): the reading at the end of the episode less
    /// the trolley dead-reckoned on the velocity from the last consistent reading, when
    /// the episode opened with a step of the reading that this offset repeats (a re-homed
    /// encoder: its offset; a lie and its release: the lie, then its negative). An episode
    /// that opened without a step (a reading that drifted or stuck, or a velocity that
    /// lied, named once the residual had built up) has no such start: the reading was
    /// already off when the reckoning began, so its offset at the end is the corruption
    /// at detection, not a move of the coordinates, and it is 0. (Taken as a shift, a
    /// drifting reading released mid-move moved the operator's path by 0.44 m, a stuck one
    /// by 0.31 m, and the trolley ended that far from where the operator stopped.) Unless
    /// the drive blamed the position ([`ConsistencyMonitor::blames_position`]): then the
    /// reckoning starts from where the velocity says the trolley was, and an offset at the
    /// end beyond the reckoning's uncertainty is the reading's slip.
    pub fn take_coordinate_shift(&mut self) -> f64 {
        std::mem::take(&mut self.coordinate_shift)
    }

    /// The residuals after the last read.
    pub fn residuals(&self) -> Residuals {
        Residuals {
            position: self.position.value(),
            drift: self.drift.value(),
            velocity: self.velocity.value(),
            cable_length: self.cable_length.value(),
            mass: self.mass.value(),
            drive: self.drive.value(),
        }
    }

    /// Judges the read `r` taken at `t` [s of crane time]; returns the first signal whose
    /// residual is confirmed past its threshold (position, velocity, cable length, mass),
    /// or `None` when they agree. A read not later than the previous one, or after a gap
    /// longer than [`MAX_GAP`], restarts the residuals.
    pub fn check(&mut self, r: &Reading, t: f64) -> Option<Signal> {
        let Some((t0, p)) = self.previous else {
            self.previous = Some((t, *r));
            self.previous_mass = r.mass.is_finite().then_some(r.mass);
            return None;
        };
        let dt = t - t0;
        if !(dt.is_finite() && dt > 0.0) {
            // The same read twice (or time going backwards): nothing to compare.
            return None;
        }
        if dt > MAX_GAP {
            self.reset();
            self.previous = Some((t, *r));
            self.previous_mass = r.mass.is_finite().then_some(r.mass);
            return None;
        }
        self.previous = Some((t, *r));
        let lambda = (-dt / RESIDUAL_TAU).exp();
        // The sampling of both reads may be off their stamps.
        let skew = finite_or_zero(r.skew).max(finite_or_zero(p.skew));
        let increment = (r.position - p.position) - 0.5 * (r.velocity + p.velocity) * dt;
        let speed = r.velocity.abs().max(p.velocity.abs());
        let step_tolerance = POSITION_TOLERANCE + (POSITION_SKEW + 2.0 * skew) * speed;
        let position = self.position.feed(increment, lambda, step_tolerance);
        let slow = (-dt / DRIFT_TAU).exp();
        let step = 0.5 * (r.velocity.abs() + p.velocity.abs()) * dt;
        self.travelled = slow * self.travelled + if step.is_finite() { step } else { 0.0 };
        let drift = self.drift.feed_slow(
            increment,
            slow,
            DRIFT_TOLERANCE
                + SCALE_TOLERANCE * self.travelled
                + (POSITION_SKEW + 2.0 * skew) * speed,
        );
        let moved = 0.5 * (r.velocity + p.velocity) * dt;
        self.window = self.agree.feed(t, r.position, moved);
        let drift = drift && !self.agreed(dt, (skew, speed));
        let velocity = self.velocity.feed(
            excess(r.velocity - p.velocity, self.max_acceleration * dt),
            lambda,
            VELOCITY_TOLERANCE + 2.0 * skew * self.max_acceleration,
        );
        let rope = r.cable_length - p.cable_length;
        let cable_length = self.cable_length.feed(
            excess(rope, HOIST_SPEED * dt),
            lambda,
            CABLE_LENGTH_TOLERANCE + 2.0 * skew * HOIST_SPEED,
        );
        let mass = match (self.previous_mass, r.mass.is_finite()) {
            (Some(m0), true) => {
                let rate = if rope.abs() > HOIST_MOVING * dt {
                    MASS_RATE_HOISTING
                } else {
                    MASS_RATE
                };
                self.mass.feed(
                    excess(r.mass - m0, rate * dt + MASS_NOISE),
                    lambda,
                    MASS_TOLERANCE + 2.0 * skew * rate,
                )
            }
            // A held (NaN) mass: the residual decays, nothing is compared.
            _ => self.mass.feed(0.0, lambda, MASS_TOLERANCE),
        };
        if r.mass.is_finite() {
            self.previous_mass = Some(r.mass);
        }
        let drive = self.drive_residual(r, &p, dt, skew);
        // A step judged by a fast residual (its episode over): the slow sums restart.
        let (was_position, was_velocity) = self.fast_flagged;
        let fast_velocity = velocity || self.drive_fast.over > 0;
        if was_position && !position {
            // (the step's episode is over: see `position_ended` below)
            self.drift = Residual::default();
            self.travelled = 0.0;
        }
        if was_velocity && !fast_velocity {
            self.drive = Residual::default();
        }
        self.fast_flagged = (position, fast_velocity);
        let (position_ended, velocity_ended) =
            (was_position && !position, was_velocity && !fast_velocity);
        let drift = drift && !position_ended;
        let drive = drive && !velocity_ended;
        let named = position || drift;
        // The coordinates through a position episode: dead-reckoned from the read before
        // the fast residual went past its threshold (the last consistent reading); when it
        // ends, the offset is the reading's coordinate change if the episode opened with a
        // step that the offset repeats (`take_coordinate_shift`).
        let tracking = named || self.position.over > 0;
        let velocity_named = velocity || drive;
        if velocity_named {
            self.velocity_named_at = t;
        }
        self.reckoned = match (self.reckoned, tracking) {
            (None, true) => {
                // the opening read: a step if its own increment is past the threshold
                let step = if self.position.over == 1 && increment.abs() > step_tolerance {
                    increment
                } else {
                    f64::NAN
                };
                self.reckoned_distance = moved.abs();
                match self.blames_position(step, t) {
                    // the reading had drifted by the window's residual before it was named
                    Some(residual) => Some((r.position - residual, step, true)),
                    None => Some((p.position + moved, step, false)),
                }
            }
            (Some((x, step, blamed)), true) => {
                self.reckoned_distance += moved.abs();
                Some((x + moved, step, blamed && !velocity_named))
            }
            (Some((x, step, blamed)), false) => {
                let shift = r.position - (x + moved);
                let distance = self.reckoned_distance + moved.abs();
                let moved_by = if blamed {
                    // the reading's coordinates moved by what it slipped, when that is
                    // more than the reckoning's own uncertainty
                    shift.abs() > POSITION_TOLERANCE + SCALE_TOLERANCE * distance
                } else {
                    // (a NaN step compares false: no step, no shift)
                    (shift - step).abs() <= step_tolerance
                };
                if shift.is_finite() && moved_by {
                    self.coordinate_shift += shift;
                }
                None
            }
            (None, false) => None,
        };
        [
            (position || drift, Signal::TrolleyPosition),
            (velocity_named, Signal::TrolleyVelocity),
            (cable_length, Signal::CableLength),
            (mass, Signal::Mass),
        ]
        .into_iter()
        .find_map(|(bad, s)| bad.then_some(s))
    }
}

impl ConsistencyMonitor {
    /// During a slow episode (the slow sum past its threshold, no step being judged by the
    /// fast sum), whether the readings have agreed over the window (fed with this read)
    /// for [`AGREE_CONFIRM`]: then the episode is over and the slow sums restart.
    fn agreed(&mut self, dt: f64, (skew, speed): (f64, f64)) -> bool {
        let window = self.window;
        let episode = self.drift.over > 0 && self.position.over == 0;
        if !episode {
            self.agreed_for = 0.0;
            return false;
        }
        // The read's own skew at both ends of the window; the scan's share
        // (`POSITION_SKEW`) is not allowed here: at speed it would let a lie of 0.1 m/s
        // pass for agreement, and a release waits for the trolley to slow rather.
        let agrees = window.is_some_and(|(residual, distance)| {
            residual.abs() <= AGREE_FLOOR + SCALE_TOLERANCE * distance.abs() + 4.0 * skew * speed
        });
        if agrees {
            self.agreed_for += dt;
        } else {
            self.agreed_for = 0.0;
        }
        if self.agreed_for < AGREE_CONFIRM {
            return false;
        }
        self.drift = Residual::default();
        self.travelled = 0.0;
        self.agreed_for = 0.0;
        true
    }

    /// Whether a position episode opening now without a step (`step` NaN) is the position
    /// reading's (an encoder that slipped or drifted) rather than the velocity's: the PLC
    /// has forwarded the daemon's command for a whole window, the velocity has not been
    /// named within it, and it followed the command through the drive model
    /// (`drive_total`) to within [`BLAME_SHARE`] of the mean velocity error that the
    /// position residual implies over the window. A lying velocity leaves both the same
    /// (its error is that mean), a slipping encoder leaves the drive residual at the lag
    /// mismatch. Returns the window's residual (how far the reading has gone from the
    /// velocity integral) when it blames the position.
    fn blames_position(&self, step: f64, t: f64) -> Option<f64> {
        let (residual, _) = self.window?;
        let blamed = step.is_nan()
            && self.forwarded_for >= AGREE_WINDOW
            && t - self.velocity_named_at > AGREE_WINDOW
            && residual.is_finite()
            && self.drive_total.abs() <= BLAME_SHARE * residual.abs() / AGREE_WINDOW;
        blamed.then_some(residual)
    }

    /// The velocity change since `p` against what the forwarded command explains.
    fn drive_residual(&mut self, r: &Reading, p: &Reading, dt: f64, skew: f64) -> bool {
        let lambda = (-dt / DRIVE_TAU).exp();
        let amax = self.max_acceleration / ACCELERATION_FACTOR;
        let dv = r.velocity - p.velocity;
        let fast = (-dt / RESIDUAL_TAU).exp();
        let Some(u) = r.commanded.filter(|u| u.is_finite()) else {
            self.drive_acceleration = None;
            self.forwarded_for = 0.0;
            self.drive_total = 0.0;
            self.drive_fast.feed(0.0, fast, DRIVE_FAST_TOLERANCE);
            return self.drive.feed(0.0, lambda, DRIVE_TOLERANCE);
        };
        let Some(a0) = self.drive_acceleration else {
            // The first forwarded interval: the drive's acceleration is whatever the PLC's
            // ramp left, seen in this increment.
            let seen = if dv.is_finite() { dv / dt } else { 0.0 };
            self.drive_acceleration = Some(seen.clamp(-amax, amax));
            self.forwarded_for = 0.0;
            self.drive_total = 0.0;
            self.drive_fast.feed(0.0, fast, DRIVE_FAST_TOLERANCE);
            return self.drive.feed(0.0, lambda, DRIVE_TOLERANCE);
        };
        let a1 = if self.drive_lag > 0.0 {
            a0 + (u - a0) * (1.0 - (-dt / self.drive_lag).exp())
        } else {
            u
        };
        self.drive_acceleration = Some(a1);
        let r = dv - 0.5 * (a0 + a1) * dt;
        self.forwarded_for += dt;
        self.drive_total = if r.is_finite() {
            self.drive_total + r
        } else {
            f64::INFINITY
        };
        let stepped = self
            .drive_fast
            .feed(r, fast, DRIVE_FAST_TOLERANCE + 2.0 * skew * amax);
        let drifted = self
            .drive
            .feed_slow(r, lambda, DRIVE_TOLERANCE + 2.0 * skew * amax);
        stepped || drifted
    }
}

/// `x`, or 0 when it is not a finite non-negative number.
fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() && x > 0.0 {
        x
    } else {
        0.0
    }
}

/// How far `|change|` exceeds `allowed` (0 within it; infinity for a non-finite change).
fn excess(change: f64, allowed: f64) -> f64 {
    if change.is_finite() {
        (change.abs() - allowed).max(0.0)
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests;
