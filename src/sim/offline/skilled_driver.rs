//! Baseline (b) of path mode: a skilled driver who overlaps the hoist and the trolley by
//! eye, on the simulated crane with today's anti-sway in joystick mode (docs/path.md).
//!
//! The crane is run as the daemon runs it today: the driver's trolley lever is the
//! joystick's speed reference, through the PLC's ramp (`operator.ramp`) and the
//! controller's period-following shaper and feedback; the hoist follows his hoist lever
//! (the plant's hoist speed command). A lever-driven hoist has no target the PLC could
//! announce, so the controller forecasts the rope from its measured rate, as it does today.
//!
//! The driver sees what a driver sees: the load (its corners, its sway), the stacks, the
//! trolley and the rope length, and he knows his crane (the heights his rope lengths put
//! the load at, the hoist's speed with this load, where the anti-sway stop of his lever
//! lands). Every cycle he:
//! - keeps the load [`DriverSettings::height_margin`] (plus the corner dip of the sway he
//!   expects) above everything it still has to pass: every obstacle between the load's
//!   trailing edge, less [`DriverSettings::side_margin`], and the far side of the target
//!   (the stack he lifts from included: he lifts off it by the margin before he travels).
//!   He judges the trailing edge on the load and on the trolley (where the load swings
//!   back to);
//! - raises at the load's full hoist speed and, as soon as the load is that high over the
//!   highest obstacle on the way, pushes the trolley lever to full;
//! - lowers as soon as (and as far as) what is left allows, while the trolley is still
//!   travelling or decelerating (or, where that leaves the load swinging, once his lever's
//!   ramp has stopped); down to just above the landing once the load is wholly over the
//!   target's support;
//! - releases the trolley lever on the cycle whose stop lands nearest his aim: the target
//!   less the release lead he has learnt. The controller's shaped stop ends where his
//!   lever's ramp ends, unless he lowers during it: then it runs long;
//! - once the trolley has stopped off the target with the load still, nudges it there
//!   (counted: corrections; at most [`MAX_NUDGES`], each scaled by how far the last one
//!   moved the trolley);
//! - lands at the landing speed over the last `path.landing_height` once the trolley is
//!   on the target and the load hangs still.
//!
//! What he has learnt is in [`run`]: the release lead, the landing tolerance, whether to
//! lower during the stop, and the margin (a driver whose margin collides is not a skilled driver: he takes the next
//! bigger one until the plant's truth keeps `path.clearance`).

use crate::control::feedforward::operator_ramp::{DriveRamp, RampState};
use crate::control::path::PathSettings;
use crate::control::{Controller, ControllerSettings};
use crate::sim::plant::scenario::{Scenario, ScenarioError};
use crate::sim::plant::ship_profile::PathSection;
use crate::sim::plant::Plant;

use super::closed_loop::LoopController;
use super::inputs::controller_inputs;
use super::judged::Judged;
use super::path_run::{self, Meter, PathRun, PathRunError, PathScore};

/// Time run after the cycle's end [s] (for the plots).
const AFTER: f64 = 5.0;
/// The longest a run may take before it is given up [s].
const GIVE_UP: f64 = 300.0;
/// The hoist is lowered at the landing speed from this far [m] before the landing band,
/// so that the drive's ramp is down to it when the band starts.
const LANDING_LEAD: f64 = 0.05;
/// The driver holds the load this far [m] above the landing band until the trolley is on
/// the target.
const HOVER: f64 = 0.1;
/// Rope lengths this close [m] count as reached (the hoist lever back to zero).
const REACHED: f64 = 0.002;
/// The share of the hoist's acceleration the driver brakes with (the drive's ramp must
/// follow his lever).
const BRAKING_SHARE: f64 = 0.8;
/// The trolley counts as stopped at this speed [m/s] held for a sixth of a sway period and
/// half a second (the shaper's impulses of a short nudge are apart by less than a sixth,
/// with the trolley at rest between them).
const STILL_SPEED: f64 = 0.01;
const STILL_SHARE: f64 = 1.0 / 6.0;
const STILL_EXTRA: f64 = 0.5;
/// At most this many nudges; then he lands where the trolley is.
pub const MAX_NUDGES: u32 = 5;
/// Margins tried, in steps of this [m], before the driver gives up.
const MARGIN_STEP: f64 = 0.5;
const MARGIN_TRIES: usize = 6;
/// The moves a driver has driven before the measured one, learning his release lead.
pub const PRACTICE_RUNS: usize = 3;
/// He stops a landing when the trolley drifts out of this distance [m] from the target
/// (the 20 mm the move must end within) with the load still more than `ABORT_ABOVE` [m]
/// above its support.
const ABORT_DISTANCE: f64 = 0.02;
const ABORT_ABOVE: f64 = 0.1;
/// The trolley's distance from the target [m] within which he lands: each is tried.
const LANDING_TOLERANCES: [f64; 2] = [0.02, 0.01];
/// The load's swing [m] within which he lands: each is tried (where the anti-sway's
/// feedback moves the trolley while it damps a larger one, he waits for less).
const SWING_TOLERANCES: [f64; 2] = [0.05, 0.02];
/// A stop this close to the target [m] teaches him nothing more.
const LEARNT: f64 = 0.01;

/// How the driver drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverSettings {
    /// Height he keeps above what the load still has to pass [m], beyond the corner dip
    /// of the sway he expects (twice the quasi-static angle of his trolley ramp).
    pub height_margin: f64,
    /// Horizontal gap [m] from an obstacle behind the load beyond which he lowers beside
    /// it.
    pub side_margin: f64,
    /// Full trolley lever [m/s]: the speed path mode and the sequential move plan with
    /// (`controller.positioning.speed`).
    pub trolley_speed: f64,
    /// How far short of the target [m] (in the direction of travel) he aims his lever's
    /// stop: what he has learnt from earlier moves of the same kind (the anti-sway stop
    /// runs long when he lowers during it, see [`run`]).
    pub release_lead: f64,
    /// He lowers as soon as what is left allows, during the trolley's stop too (true), or
    /// only once his lever's ramp has stopped (false: the stop's shaping then sees no
    /// hoist; the trolley still runs out its shaped stop).
    pub lower_in_stop: bool,
    /// Least lever speed of a correction nudge [m/s] (a longer one at the speed of a
    /// triangle at the ramp's acceleration).
    pub nudge_speed: f64,
    /// The trolley on the target within this [m], slower than `settle_speed` [m/s], and
    /// the load's swing (its amplitude, from its offset and speed) within `settle_sway`
    /// [m]: he lands. He judges the trolley's position for a nudge only with the swing
    /// that small too (the feedback moves the trolley while it damps a swing). [`run`]
    /// tries 20 mm and 10 mm.
    pub settle_distance: f64,
    pub settle_speed: f64,
    pub settle_sway: f64,
}

impl DriverSettings {
    /// The driver of baseline (b) on a crane whose positioning speed is
    /// `controller.positioning.speed`.
    pub fn new(controller: &ControllerSettings) -> Self {
        Self {
            height_margin: 1.0,
            side_margin: 0.5,
            trolley_speed: controller.positioning.speed,
            release_lead: 0.0,
            lower_in_stop: true,
            nudge_speed: 0.05,
            settle_distance: 0.01,
            settle_speed: 0.02,
            settle_sway: 0.05,
        }
    }
}

/// A driver's run: the plant's measure of it and how it was driven.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverRun {
    pub run: PathRun,
    /// The height margin he drove with [m] (beyond the expected sway).
    pub height_margin: f64,
    /// The nudges he needed to put the trolley on the target.
    pub corrections: u32,
    /// Where the trolley came to rest after his lever's stop, before any nudge, from the
    /// target in the direction of travel [m] (NaN: it never did).
    pub stop_error: f64,
    /// The release lead he drove with [m].
    pub release_lead: f64,
    /// When the trolley first came to rest after his lever's stop, after the request [s],
    /// and the load's swing (amplitude) then [m].
    pub arrived: f64,
    pub arrival_swing: f64,
    /// When he began the landing (the load still over the target), after the request [s].
    pub landing_at: f64,
    /// He lowered during the trolley's stop ([`DriverSettings::lower_in_stop`]).
    pub lower_in_stop: bool,
}

/// What the driver sees in one cycle.
#[derive(Debug, Clone, Copy)]
struct View {
    t: f64,
    trolley: f64,
    speed: f64,
    rope: f64,
    /// The load's horizontal extent [m].
    load: (f64, f64),
    /// The load's offset from the trolley [m].
    sway: f64,
    /// Its rate [m/s].
    sway_rate: f64,
    /// The sway's period now [s].
    period: f64,
}

/// The driver's state.
#[derive(Debug, Clone)]
struct Driver {
    s: DriverSettings,
    sec: PathSection,
    half_width: f64,
    target_support: Vec<usize>,
    /// The target supports' extent [m].
    target_span: (f64, f64),
    direction: f64,
    target_length: f64,
    landing_height: f64,
    landing_speed: f64,
    hoist_speed: f64,
    hoist_braking: f64,
    /// Height margin with the expected sway's corner dip [m].
    margin: f64,
    ramp: DriveRamp,
    /// His lever through the PLC's ramp: where the operator's own motion is.
    own: RampState,
    own_x: f64,
    lever: f64,
    pushed: Option<f64>,
    lowering: Option<f64>,
    clear_length: f64,
    /// Holding the lever (a travel or a nudge) until its stop lands on `aim`.
    holding: bool,
    /// Where his lever's stop must land [m]: the target, or for a nudge, his lever's end
    /// point moved by the trolley's error (the trolley rests where the anti-sway put it).
    aim: f64,
    released: bool,
    corrections: u32,
    /// (trolley position, distance asked) of the last nudge, and the trolley's response
    /// to a nudge (distance moved / asked) learnt from it.
    last_nudge: Option<(f64, f64)>,
    nudge_gain: f64,
    stop_error: f64,
    arrived: f64,
    arrival_swing: f64,
    landing_at: f64,
    still_for: f64,
    over_target: bool,
    landing: bool,
    /// (height, rope length) of the last conversion.
    cache: Option<(f64, f64)>,
}

impl Driver {
    /// The rope length [m] that puts the load's bottom at `height` [m].
    fn length_for(&mut self, plant: &Plant, height: f64) -> f64 {
        if let Some((h, l)) = self.cache {
            if h == height {
                return l;
            }
        }
        let l = self.sec.length_for_bottom(plant.model(), height);
        self.cache = Some((height, l));
        l
    }

    /// Where his lever's ramp stops if the lever goes to `lever` for one cycle `dt`, then
    /// to zero [m].
    fn stop_point(&self, lever: f64, dt: f64) -> f64 {
        let mut r = self.own;
        let mut x = self.own_x;
        let v0 = r.velocity;
        r.step(&self.ramp, lever, dt);
        x += 0.5 * (v0 + r.velocity) * dt;
        for _ in 0..100_000 {
            if r.at_rest() {
                break;
            }
            let v0 = r.velocity;
            r.step(&self.ramp, 0.0, dt);
            x += 0.5 * (v0 + r.velocity) * dt;
        }
        x
    }

    /// The highest top [m] of what the load still has to pass or hangs beside.
    fn floor_top(&mut self, v: &View) -> Option<f64> {
        let hw = self.half_width;
        let (lo, hi) = (v.load.0.min(v.trolley - hw), v.load.1.max(v.trolley + hw));
        let target = self.sec.target;
        let side = self.s.side_margin;
        let (wlo, whi) = if self.direction > 0.0 {
            (lo - side, target + hw + side)
        } else {
            (target - hw - side, hi + side)
        };
        if lo >= self.target_span.0 && hi <= self.target_span.1 {
            self.over_target = true;
        }
        let mut top: Option<f64> = None;
        for (i, o) in self.sec.obstacles.iter().enumerate() {
            let landing = self.over_target && self.target_support.contains(&i);
            if landing || o.from >= whi || o.to <= wlo {
                continue;
            }
            top = Some(top.map_or(o.top, |t: f64| t.max(o.top)));
        }
        top
    }

    /// One cycle: (trolley lever [m/s], hoist lever [m/s, + = lowering]).
    fn cycle(&mut self, plant: &Plant, v: &View, dt: f64) -> (f64, f64) {
        let target = self.sec.target;
        // Where the load may go: above what is left, and the landing.
        let floor = self.floor_top(v);
        let mut deepest = match floor {
            Some(h) => self.length_for(plant, h + self.margin),
            None => f64::INFINITY,
        };
        let band = self.target_length - self.landing_height;
        // The swing he sees: its amplitude, from the load's offset and its speed.
        let swing = v.sway.hypot(v.sway_rate * v.period / std::f64::consts::TAU);
        let on_target =
            (v.trolley - target).abs() <= self.s.settle_distance || self.corrections >= MAX_NUDGES;
        let settled = on_target
            && v.speed.abs() <= self.s.settle_speed
            && swing <= self.s.settle_sway
            && self.released
            && !self.holding;
        if self.over_target && settled && self.lowering.is_some() && !self.landing {
            self.landing = true;
            self.landing_at = v.t;
        }
        // The trolley drifting off the target during the landing (the feedback moves it
        // while it damps a swing), the load still above its support: he stops the
        // landing, hovers, puts the trolley back and lands again.
        let drifted = (v.trolley - target).abs() > ABORT_DISTANCE;
        if self.landing
            && drifted
            && self.corrections < MAX_NUDGES
            && v.rope < self.target_length - ABORT_ABOVE
        {
            self.landing = false;
        }
        deepest = deepest.min(if self.landing {
            self.target_length
        } else {
            band - HOVER
        });
        // The hoist lever: toward the deepest the load may go, braking to stop there, at
        // the landing speed in the landing band.
        let e = deepest - v.rope;
        let mut hoist = if e.abs() < REACHED {
            0.0
        } else {
            e.signum()
                * self
                    .hoist_speed
                    .min((2.0 * self.hoist_braking * e.abs()).sqrt())
        };
        if hoist > 0.0 {
            let before = band - LANDING_LEAD - v.rope;
            let cap = if before <= 0.0 {
                self.landing_speed
            } else {
                (self.landing_speed.powi(2) + 2.0 * self.hoist_braking * before).sqrt()
            };
            hoist = hoist.min(cap);
        }
        let may_lower = self.s.lower_in_stop || (self.released && self.own.at_rest());
        if !may_lower {
            hoist = hoist.min(0.0);
        }
        if self.pushed.is_some() && self.lowering.is_none() && hoist > 0.0 {
            self.lowering = Some(v.t);
        }
        // The trolley lever.
        if self.pushed.is_none() && e >= -0.05 {
            self.pushed = Some(v.t);
            self.clear_length = v.rope;
            self.aim = target - self.direction * self.s.release_lead;
            self.lever = self.direction * self.s.trolley_speed;
            self.holding = true;
        }
        self.still_for = if v.speed.abs() <= STILL_SPEED && self.own.velocity == 0.0 {
            self.still_for + dt
        } else {
            0.0
        };
        if self.released && self.arrived.is_nan() && self.still_for > 0.0 {
            self.arrived = v.t;
            self.arrival_swing = swing;
        }
        if self.released
            && !self.holding
            && !self.landing
            && self.corrections < MAX_NUDGES
            && swing <= self.s.settle_sway
            && self.still_for >= STILL_SHARE * v.period + STILL_EXTRA
            && !on_target
        {
            if self.stop_error.is_nan() {
                self.stop_error = self.direction * (v.trolley - target);
            }
            // A nudge toward the target, scaled by how far the last one moved the trolley
            // against what he asked (a driver learns his crane's response).
            let error = target - v.trolley;
            if let Some((from, asked)) = self.last_nudge {
                let gain = (v.trolley - from) / asked;
                if gain.is_finite() {
                    self.nudge_gain = gain.clamp(0.3, 3.0);
                }
            }
            let ask = error / self.nudge_gain;
            self.last_nudge = Some((v.trolley, ask));
            self.corrections += 1;
            self.aim = self.own_x + ask;
            let speed = (self.ramp.acceleration * ask.abs())
                .sqrt()
                .clamp(self.s.nudge_speed, self.s.trolley_speed);
            self.lever = ask.signum() * speed;
            self.holding = true;
        }
        if self.holding {
            let sign = self.lever.signum();
            let now = self.stop_point(0.0, dt);
            let next = self.stop_point(self.lever, dt);
            let aim = self.aim;
            if sign * (next - aim) >= 0.0 && (now - aim).abs() <= (next - aim).abs() {
                self.lever = 0.0;
                self.holding = false;
                self.released = true;
            }
        }
        let v0 = self.own.velocity;
        self.own.step(&self.ramp, self.lever, dt);
        self.own_x += 0.5 * (v0 + self.own.velocity) * dt;
        (self.lever, hoist)
    }
}

/// The driver's move of `scenario` with `driver`'s margins, measured on the plant.
pub fn drive(
    scenario: &Scenario,
    controller: &ControllerSettings,
    path: &PathSettings,
    driver: &DriverSettings,
) -> Result<DriverRun, PathRunError> {
    let (scenario, target_length) = path_run::resting(scenario, path)?;
    let sec = path_run::section(&scenario)?.clone();
    let params = scenario.crane.params().map_err(ScenarioError::from)?;
    let cycle = scenario.simulation.cycle_period;
    let mut plant = Plant::new(&scenario)?;
    let mut settings = controller.clone();
    settings.operator_ramp = scenario.operator.ramp;
    let ctl = Controller::new(params, settings, cycle)?;
    // Its inputs judged as the daemon judges them (the controller judges none itself).
    let mut ctl = Judged::new(ctl, params);
    let x0 = scenario.trolley.initial_position;
    let hw = 0.5 * path.load_width;
    let meter = Meter::new(&sec, path, x0, target_length);
    let target_support = sec.supports(sec.target, hw);
    let span = |ids: &[usize]| {
        ids.iter()
            .filter_map(|i| sec.obstacles.get(*i))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), o| {
                (a.min(o.from), b.max(o.to))
            })
    };
    // Landing on the ground: the whole travel is its support.
    let target_span = if target_support.iter().all(|i| *i >= sec.obstacles.len()) {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        span(&target_support)
    };
    let ramp = scenario.operator.ramp;
    let expected_angle = 2.0 * ramp.acceleration / params.g;
    let mut d = Driver {
        s: *driver,
        half_width: hw,
        target_support,
        target_span,
        direction: if sec.target >= x0 { 1.0 } else { -1.0 },
        target_length,
        landing_height: path.landing_height,
        landing_speed: path.landing_speed,
        hoist_speed: path
            .hoist_speed(scenario.payload.mass)
            .min(scenario.hoist.max_speed),
        hoist_braking: BRAKING_SHARE * scenario.hoist.max_acceleration,
        margin: driver.height_margin + hw * expected_angle.sin(),
        ramp,
        own: RampState::REST,
        own_x: x0,
        lever: 0.0,
        pushed: None,
        lowering: None,
        clear_length: f64::NAN,
        holding: false,
        aim: f64::NAN,
        released: false,
        corrections: 0,
        last_nudge: None,
        nudge_gain: 1.0,
        stop_error: f64::NAN,
        arrived: f64::NAN,
        arrival_swing: f64::NAN,
        landing_at: f64::NAN,
        still_for: 0.0,
        over_target: false,
        landing: false,
        cache: None,
        sec,
    };
    let request_at = d.sec.request_at;
    let mut score = PathScore::unscored();
    let mut samples = Vec::new();
    loop {
        let m = plant.measurements();
        let truth = plant.truth();
        let t = truth.time;
        let done = score.cycle_time + request_at + AFTER;
        if t > request_at + GIVE_UP || t > done {
            break;
        }
        let corners = d.sec.corners(plant.model(), &truth.payload, hw);
        let load = corners
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                (a.min(c.0), b.max(c.0))
            });
        let view = View {
            t: t - request_at,
            trolley: m.trolley_position,
            speed: m.trolley_velocity,
            rope: m.cable_length,
            load,
            sway: truth.lateral_offset,
            sway_rate: truth.payload.vx - truth.trolley.velocity,
            period: 2.0 * std::f64::consts::PI * ((m.cable_length + params.r) / params.g).sqrt(),
        };
        let (lever, hoist) = if t >= request_at - 1e-9 {
            d.cycle(&plant, &view, cycle)
        } else {
            (0.0, 0.0)
        };
        let mut inputs = controller_inputs(&m, true, false);
        inputs.operator_acceleration = 0.0;
        inputs.operator_speed_reference = Some(lever);
        inputs.positioning = false;
        inputs.target_position = None;
        inputs.hoist_target = None;
        inputs.hoist_speed = None;
        let out = ctl.cycle(&inputs, cycle);
        let lowered = d.lowering.is_some_and(|l| t - request_at > l);
        samples.push(meter.observe(&plant, lowered, &mut score));
        plant.step_with_hoist(out.acceleration, hoist, cycle);
    }
    score.clear_length = d.clear_length;
    score.release = d.pushed.unwrap_or(f64::NAN);
    score.lowering = d.lowering.unwrap_or(f64::NAN);
    Ok(DriverRun {
        run: PathRun { score, samples },
        height_margin: driver.height_margin,
        corrections: d.corrections,
        stop_error: if d.stop_error.is_nan() && d.released {
            0.0
        } else {
            d.stop_error
        },
        release_lead: driver.release_lead,
        arrived: d.arrived,
        arrival_swing: d.arrival_swing,
        landing_at: d.landing_at,
        lower_in_stop: driver.lower_in_stop,
    })
}

/// Baseline (b): the skilled driver's move of `scenario`.
///
/// He knows the move: before the move that is measured he has driven it up to
/// [`PRACTICE_RUNS`] times, each time aiming his lever's stop short of the target by the
/// lead that the last one's stop overran by. He lands with the trolley within 20 mm of
/// the target, or within 10 mm where the anti-sway's feedback moves the trolley by more
/// than the rest during the landing, and with the load's swing within 50 mm, or within
/// 20 mm where the feedback moves the trolley while it damps a larger one; he lowers
/// during the trolley's stop, or only once his lever's ramp has stopped (the fastest of
/// the eight that ends on the target). He
/// drives with the least height margin ([`DriverSettings::new`]'s, then in steps of
/// 0.5 m) that keeps `path.clearance` on the plant's truth (the last one tried when none
/// does).
pub fn run(
    scenario: &Scenario,
    controller: &ControllerSettings,
    path: &PathSettings,
) -> Result<DriverRun, PathRunError> {
    let base = DriverSettings::new(controller);
    let mut last = None;
    for i in 0..MARGIN_TRIES {
        let mut best: Option<DriverRun> = None;
        let choices = LANDING_TOLERANCES.iter().flat_map(|d| {
            SWING_TOLERANCES
                .iter()
                .flat_map(move |w| [(*d, *w, true), (*d, *w, false)])
        });
        for (settle_distance, settle_sway, lower_in_stop) in choices {
            let mut driver = DriverSettings {
                height_margin: base.height_margin + MARGIN_STEP * i as f64,
                settle_distance,
                settle_sway,
                lower_in_stop,
                ..base
            };
            let mut r = drive(scenario, controller, path, &driver)?;
            for _ in 0..PRACTICE_RUNS {
                if r.stop_error.is_nan() || r.stop_error.abs() <= LEARNT {
                    break;
                }
                driver.release_lead += r.stop_error;
                r = drive(scenario, controller, path, &driver)?;
            }
            let time = r.run.score.cycle_time;
            if best
                .as_ref()
                .is_none_or(|b| time < b.run.score.cycle_time || b.run.score.cycle_time.is_nan())
            {
                best = Some(r);
            }
        }
        let Some(r) = best else { break };
        if r.run.score.least_clearance >= path.clearance {
            return Ok(r);
        }
        last = Some(r);
    }
    last.ok_or_else(|| PathRunError::NoPath(scenario.name.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 25 m from a chassis over a 12 m stack onto the deck, 30 t with a sensor.
    fn scenario() -> Scenario {
        Scenario::from_toml_str(
            r#"
name = "driver"
[payload]
mass = 30000.0
[hoist]
initial_length = 30.0
max_speed = 3.0
[[operator.steps]]
wait = 1.0
[path]
rail_height = 45.0
target = 25.0
obstacles = [
  { from = -1.5, to = 1.5, top = 1.6 },
  { from = 8.0, to = 14.0, top = 12.0 },
  { from = 20.0, to = 40.0, top = 5.0 },
]
"#,
            "driver",
        )
        .unwrap()
    }

    #[test]
    fn the_driver_overlaps_clears_the_stack_and_lands_on_the_target() {
        let c = ControllerSettings::default();
        let p = PathSettings::default();
        let d = run(&scenario(), &c, &p).unwrap();
        let r = &d.run.score;
        assert!(r.least_clearance >= p.clearance, "{r:?}");
        assert!(r.cycle_time <= 60.0, "{r:?}");
        assert!(r.end_error <= 0.03, "{r:?}");
        assert!(r.landing_speed <= p.landing_speed + 1e-6, "{r:?}");
        // He travels once the load is clear, before it is raised all the way (the hoist
        // is still braking) and long before the sequential move's end of the raise.
        assert!(r.release > 0.0 && r.release < 15.0, "{r:?}");
        // He lowers while the trolley still travels.
        assert!(r.lowering < d.arrived, "{} {}", r.lowering, d.arrived);
        // Over the stack the load's bottom is at least his margin above it.
        let over: Vec<_> = d
            .run
            .samples
            .iter()
            .filter(|s| (8.0..=14.0).contains(&s.load_x))
            .collect();
        assert!(!over.is_empty());
        assert!(
            over.iter().all(|s| s.load_bottom >= 12.0 + 1.0),
            "{:?}",
            over[0]
        );
    }

    #[test]
    fn a_run_without_a_profile_is_refused() {
        let mut s = scenario();
        s.path = None;
        let e = run(&s, &ControllerSettings::default(), &PathSettings::default()).unwrap_err();
        assert!(matches!(e, PathRunError::NoPath(_)), "{e}");
    }
}
