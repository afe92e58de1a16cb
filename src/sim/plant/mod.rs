//! The simulated crane: the nonlinear model (Eq. 22-27) with a trolley drive, a hoist
//! drive, an operator program, measurement models and an optional gust.
//!
//! Pure and deterministic: no clocks, no I/O. Time advances only through [`Plant::step`];
//! the same plant runs inside the offline closed-loop simulator and, wrapped by a Modbus
//! server, as the simulated PLC.

use crate::model::{nonlinear::lateral_offset, CraneParams, NonlinearModel, State, Trolley};

pub mod drive;
pub mod gust;
pub mod hoist;
pub mod operator;
pub mod overrides;
pub mod scenario;
pub mod sensor;
pub mod ship_profile;

use self::drive::TrolleyDrive;
use self::gust::{step_with_force, Gust};
use self::hoist::HoistDrive;
use self::operator::OperatorProgram;
use self::scenario::{OperatorInterface, Scenario, ScenarioError};
use self::sensor::{LoadCell, SwaySensor};
use crate::control::feedforward::operator_ramp::{DriveRamp, RampState};

/// What the PLC (and so the controller) can measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurements {
    /// Plant time [s].
    pub time: f64,
    /// Trolley position [m].
    pub trolley_position: f64,
    /// Trolley velocity [m/s].
    pub trolley_velocity: f64,
    /// Hoist (unstretched cable) length [m].
    pub cable_length: f64,
    /// Load-cell reading [kg], with the scenario's gain error and noise.
    pub mass: f64,
    /// Sway-sensor reading [rad] with noise and latency; `None` without a sensor.
    pub sway_angle: Option<f64>,
    /// The operator's trolley acceleration demand for the coming interval [m/s^2].
    pub operator_acceleration: f64,
    /// The joystick's trolley speed reference [m/s] (`operator.interface =
    /// "speed_reference"`, the default; 0 in positioning mode), `None` for a PLC with only
    /// an acceleration demand.
    pub operator_speed_reference: Option<f64>,
    /// The PLC's own fallback drive demand [m/s^2]: equal to the operator demand in
    /// joystick mode; in positioning mode the PLC's own trapezoidal move to the target
    /// (what the trolley does when the anti-sway is not ACTIVE), while the joystick
    /// demand is 0.
    pub fallback_acceleration: f64,
    /// Positioning (target) mode requested by the operator program.
    pub positioning: bool,
    /// Target trolley position [m] in positioning mode.
    pub target_position: Option<f64>,
    /// Hoist target length [m] of the hoist move under way or planned, when known.
    pub hoist_target: Option<f64>,
    /// Hoist speed [m/s] toward `hoist_target`, when known.
    pub hoist_speed: Option<f64>,
}

/// What really happens (for metrics and plots; a controller never sees it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    pub time: f64,
    /// Payload centre of mass and rotation.
    pub payload: State,
    /// Trolley position, velocity and the acceleration applied over the last step.
    pub trolley: Trolley,
    /// Unstretched cable length [m] and hoist rate [m/s].
    pub cable_length: f64,
    pub hoist_rate: f64,
    /// True suspended mass [kg].
    pub mass: f64,
    /// True sway angle of the cable centre line [rad].
    pub sway_angle: f64,
    /// Payload lateral offset from the trolley, x - u [m]: the sway an operator sees.
    pub lateral_offset: f64,
    /// Where the operator's own motion puts the trolley [m], and that motion's speed [m/s]:
    /// the speed reference through the PLC's ramp (`operator.ramp`), or with an
    /// acceleration-only PLC the demand integrated by an ideal drive.
    pub operator_position: f64,
    pub operator_velocity: f64,
    /// Gust force on the payload now [N].
    pub gust_force: f64,
}

/// The simulated crane.
#[derive(Debug, Clone)]
pub struct Plant {
    model: NonlinearModel,
    state: State,
    time: f64,
    physics_step: f64,
    trolley: TrolleyDrive,
    hoist: HoistDrive,
    operator: OperatorProgram,
    /// (pass, step) of the operator step seen last, to apply mass changes once.
    operator_step: Option<(u64, usize)>,
    operator_position: f64,
    operator_velocity: f64,
    /// The PLC's ramp on the speed reference (the operator's own motion).
    operator_ramp: RampState,
    interface: OperatorInterface,
    ramp: DriveRamp,
    initial_position: f64,
    sensor: SwaySensor,
    load_cell: LoadCell,
    gust: Option<Gust>,
    /// `hoist.length_encoder_offset` [m].
    encoder_offset: f64,
    /// The hoist speed command of the step under way (path mode), if any.
    hoist_command: Option<f64>,
    /// `truth.hoist_gain` and when it starts [s].
    hoist_gain: (f64, f64),
}

impl Plant {
    /// Builds the plant of `scenario` at rest: payload hanging still below the trolley.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        let params = scenario.truth.params(scenario.crane.params()?)?;
        let model = NonlinearModel::new(params, scenario.payload.mass)?;
        let u0 = scenario.trolley.initial_position;
        let lo0 = scenario.hoist.initial_length;
        let state = model.equilibrium(u0, lo0);
        let t = &scenario.trolley;
        let operator =
            OperatorProgram::new(&scenario.operator, lo0, scenario.hoist.max_acceleration);
        let s = &scenario.sensor;
        let seed = scenario.seed;
        let mut plant = Self {
            model,
            state,
            time: 0.0,
            physics_step: scenario.simulation.physics_step,
            trolley: TrolleyDrive::new(u0, t.max_acceleration, t.max_speed, t.lag),
            hoist: HoistDrive::new(
                lo0,
                scenario.hoist.max_speed,
                scenario.hoist.max_acceleration,
            ),
            operator,
            operator_step: None,
            operator_position: u0,
            initial_position: u0,
            operator_velocity: 0.0,
            operator_ramp: RampState::REST,
            interface: scenario.operator.interface,
            ramp: scenario.operator.ramp,
            sensor: SwaySensor::new(s.present, s.noise, s.latency, s.sample_period, seed, 0.0),
            load_cell: LoadCell::new(
                scenario.load_cell.gain_error_percent,
                scenario.load_cell.noise,
                seed ^ 0x9E37_79B9_7F4A_7C15,
                scenario.payload.mass,
            ),
            gust: scenario.gust.as_ref().map(Gust::from),
            encoder_offset: scenario.hoist.length_encoder_offset,
            hoist_command: None,
            hoist_gain: (scenario.truth.hoist_gain, scenario.truth.hoist_gain_from),
        };
        plant.apply_operator_events();
        plant.load_cell.settle(plant.model.mass);
        Ok(plant)
    }

    /// Crane parameters of this plant (the truth: `crane` with `truth` applied).
    pub fn params(&self) -> CraneParams {
        self.model.params
    }

    /// Plant time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The operator program's timetable.
    pub fn operator(&self) -> &OperatorProgram {
        &self.operator
    }

    /// The gust, if the scenario has one.
    pub fn gust(&self) -> Option<Gust> {
        self.gust
    }

    /// True once a non-repeating operator program has run to its end.
    pub fn operator_done(&self) -> bool {
        self.time >= self.operator.end_time()
    }

    /// The operator's acceleration demand for the physics step starting now (evaluated
    /// mid-step, so phase boundaries on the step grid are never missed by rounding).
    fn operator_demand(&self) -> f64 {
        self.operator
            .acceleration(self.time + 0.5 * self.physics_step)
    }

    /// What the PLC measures now.
    pub fn measurements(&self) -> Measurements {
        let probe = self.time + 0.5 * self.physics_step;
        let demand = self.operator_demand();
        let target = self.operator.positioning_target(probe);
        let hoist = self.operator.announced_hoist(probe);
        Measurements {
            time: self.time,
            trolley_position: self.trolley.position,
            trolley_velocity: self.trolley.velocity,
            cable_length: self.hoist.length + self.encoder_offset,
            mass: self.load_cell.reading(),
            sway_angle: self.sensor.reading(),
            operator_acceleration: if target.is_some() { 0.0 } else { demand },
            operator_speed_reference: match self.interface {
                OperatorInterface::SpeedReference if target.is_some() => Some(0.0),
                OperatorInterface::SpeedReference => Some(self.operator.speed_reference(probe)),
                OperatorInterface::Acceleration => None,
            },
            fallback_acceleration: demand,
            positioning: target.is_some(),
            target_position: target.map(|d| self.initial_position + d),
            hoist_target: hoist.map(|h| h.target + self.encoder_offset),
            hoist_speed: hoist.map(|h| h.speed),
        }
    }

    /// The true state now.
    pub fn truth(&self) -> Truth {
        let u = self.trolley.position;
        Truth {
            time: self.time,
            payload: self.state,
            trolley: Trolley {
                position: u,
                velocity: self.trolley.velocity,
                acceleration: self.trolley.acceleration,
            },
            cable_length: self.hoist.length,
            hoist_rate: self.hoist.rate,
            mass: self.model.mass,
            sway_angle: self.model.sway_angle(&self.state, u),
            lateral_offset: lateral_offset(&self.state, u),
            operator_position: self.operator_position,
            operator_velocity: self.operator_velocity,
            gust_force: self.gust.map_or(0.0, |g| g.force_at(self.time)),
        }
    }

    /// Applies mass changes of an operator step that has just begun.
    fn apply_operator_events(&mut self) {
        let now = self
            .operator
            .step_index(self.time + 0.5 * self.physics_step);
        if now != self.operator_step {
            if let Some((_, i)) = now {
                if let Some(m) = self.operator.mass_at_step(i) {
                    self.change_load(m);
                }
            }
            self.operator_step = now;
        }
    }

    /// A pick-up or a set-down: the load `mass` [kg] now hangs from the ropes. On a real
    /// crane the load changes while it stands on the deck or the quay: the landing takes the
    /// sway and the rope bounce out, and the ropes take up (or give back) the load's weight
    /// while the spreader stands still. So the payload starts again in the static equilibrium
    /// of the new load (its rope stretch), turned with the trolley and the hoist (their
    /// velocities), with no sway and no rotation. Swapping the mass alone would keep the old
    /// load's rope stretch: a set-down from 40 t to 10 t then launched the spreader upwards
    /// with the released strain energy, the ropes went slack, and an undamped plant kept the
    /// energy for ever (free-sway period 7.6 % off Eq. 47 after a set-down; in a repeating
    /// container cycle the payload ended up spinning).
    fn change_load(&mut self, mass: f64) {
        if mass == self.model.mass {
            return;
        }
        self.model.mass = mass;
        let mut s = self
            .model
            .equilibrium(self.trolley.position, self.hoist.length);
        s.vx = self.trolley.velocity;
        // + rate = lowering: the payload moves down (y is negative below the rail).
        s.vy = -self.hoist.rate;
        self.state = s;
    }

    /// Advances the plant by `dt` seconds with the trolley drive commanded to accelerate at
    /// `trolley_acceleration_command` [m/s^2] (held over `dt`; the PLC forwards either the
    /// controller's command or the operator demand). `dt` is split into physics steps of at
    /// most the scenario's physics step. A non-finite or non-positive `dt` does nothing.
    pub fn step(&mut self, trolley_acceleration_command: f64, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let n = ((dt / self.physics_step) - 1e-9).ceil().max(1.0) as u64;
        let h = dt / n as f64;
        for _ in 0..n {
            self.physics_tick(trolley_acceleration_command, h);
        }
    }

    /// [`Plant::step`] with the hoist following `hoist_speed` [m/s, + = lowering] instead of
    /// the operator program (path mode, the PLC forwarding the daemon's hoist command).
    pub fn step_with_hoist(
        &mut self,
        trolley_acceleration_command: f64,
        hoist_speed: f64,
        dt: f64,
    ) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let n = ((dt / self.physics_step) - 1e-9).ceil().max(1.0) as u64;
        let h = dt / n as f64;
        self.hoist_command = Some(hoist_speed);
        for _ in 0..n {
            self.physics_tick(trolley_acceleration_command, h);
        }
        self.hoist_command = None;
    }

    /// The nonlinear model the plant runs (path mode measures the load's corners with it).
    pub fn model(&self) -> &NonlinearModel {
        &self.model
    }

    fn physics_tick(&mut self, command: f64, h: f64) {
        self.apply_operator_events();
        let mid = self.time + 0.5 * h;
        // The operator's own motion: the speed reference through the PLC's ramp, or the
        // acceleration demand through an ideal drive.
        match self.interface {
            OperatorInterface::SpeedReference => {
                let v0 = self.operator_ramp.velocity;
                self.operator_ramp
                    .step(&self.ramp, self.operator.speed_reference(mid), h);
                self.operator_position += 0.5 * (v0 + self.operator_ramp.velocity) * h;
                self.operator_velocity = self.operator_ramp.velocity;
            }
            OperatorInterface::Acceleration => {
                let a_op = self.operator.acceleration(mid);
                self.operator_position += self.operator_velocity * h + 0.5 * a_op * h * h;
                self.operator_velocity += a_op * h;
            }
        }

        let (gain, from) = self.hoist_gain;
        if gain != 1.0 && self.time >= from - 1e-9 {
            self.hoist.set_gain(gain);
        }
        let hoist = match self.hoist_command {
            Some(v) => self.hoist.step_speed(v, h),
            None => {
                let hd = self.operator.hoist(mid);
                self.hoist.step(hd.target, hd.speed, h)
            }
        };
        let trolley = self.trolley.step(command, h);
        let force = self.gust.map_or(0.0, |g| g.force_at(mid));
        if force == 0.0 {
            self.model.step(&mut self.state, trolley, hoist, h);
        } else {
            step_with_force(&self.model, &mut self.state, trolley, hoist, force, h);
        }
        self.time += h;
        let angle = self.model.sway_angle(&self.state, self.trolley.position);
        self.sensor.observe(self.time, angle);
        self.load_cell.observe(self.model.mass, h);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(extra: &str) -> Scenario {
        let text = format!(
            r#"
name = "t"
seed = 5
[payload]
mass = 50000.0
[hoist]
initial_length = 15.0
{extra}
[[operator.steps]]
travel = {{ distance = 40.0, speed = 3.0, acceleration = 0.5 }}
hoist = {{ to = 35.0, speed = 1.5, delay = 2.0 }}
"#
        );
        Scenario::from_toml_str(&text, "inline").unwrap()
    }

    #[test]
    fn open_loop_move_follows_the_operator_and_swings() {
        let mut p = Plant::new(&scenario("")).unwrap();
        let mut peak: f64 = 0.0;
        while p.time() < 40.0 {
            let m = p.measurements();
            p.step(m.operator_acceleration, 0.01);
            peak = peak.max(p.truth().lateral_offset.abs());
        }
        let t = p.truth();
        assert!(p.operator_done());
        assert!(
            (t.trolley.position - 40.0).abs() < 1e-3,
            "{}",
            t.trolley.position
        );
        assert!((t.operator_position - 40.0).abs() < 1e-6);
        assert!(t.trolley.velocity.abs() < 1e-6);
        assert!((t.cable_length - 35.0).abs() < 1e-9);
        // 0.5 m/s^2 on an 18.5..38.5 m pendulum (lo + R): quasi-static offset a/g * L =
        // 0.9..1.9 m; the deceleration step adds up to twice its own on top of the swing
        // left from the acceleration.
        assert!(peak > 0.9 && peak < 6.0, "{peak}");
        let m = p.measurements();
        assert!((m.sway_angle.unwrap() - t.sway_angle).abs() < 1e-12);
    }

    #[test]
    fn measurements_carry_the_sensor_and_load_cell_errors() {
        let p = Plant::new(&scenario(
            "[sensor]\npresent = false\n[load_cell]\ngain_error_percent = 20.0",
        ))
        .unwrap();
        let m = p.measurements();
        assert_eq!(m.sway_angle, None);
        assert!((m.mass - 60e3).abs() < 1e-6);
        assert_eq!(m.cable_length, 15.0);
    }

    #[test]
    fn noisy_runs_are_reproducible() {
        let s = scenario("[sensor]\nnoise = 0.001\nlatency = 0.02\n[load_cell]\nnoise = 100.0");
        let run = |s: &Scenario| {
            let mut p = Plant::new(s).unwrap();
            let mut out = Vec::new();
            for _ in 0..500 {
                let m = p.measurements();
                out.push((m.sway_angle.unwrap(), m.mass));
                p.step(m.operator_acceleration, 0.01);
            }
            out
        };
        let a = run(&s);
        assert_eq!(a, run(&s));
        let mut s2 = s.clone();
        s2.seed = 6;
        assert_ne!(a, run(&s2));
    }

    #[test]
    fn bad_commands_and_steps_are_harmless() {
        let mut p = Plant::new(&scenario("")).unwrap();
        p.step(f64::NAN, 0.01);
        p.step(1e9, f64::NAN);
        p.step(1e9, -1.0);
        p.step(f64::INFINITY, 0.01);
        let t = p.truth();
        assert!(t.trolley.position.is_finite() && t.payload.x.is_finite());
        assert!(t.trolley.acceleration.abs() <= 1.0 + 1e-12);
    }

    /// Free-sway periods [s] after each load change of a pick/set-down sequence at rope
    /// length `lo`: the load starts at `masses[0]`; each later mass is a load change on the
    /// deck, then a 1 m nudge of the trolley and 80 s of free sway, timed from the upward
    /// zero crossings of the payload's lateral offset.
    fn periods_after_load_changes(lo: f64, masses: &[f64]) -> Vec<(f64, f64)> {
        periods_of_plant(lo, masses, "")
    }

    /// [`periods_after_load_changes`] with `truth` (a `[truth]` table's keys) on the plant.
    fn periods_of_plant(lo: f64, masses: &[f64], truth: &str) -> Vec<(f64, f64)> {
        let mut steps = String::new();
        for (i, m) in masses.iter().enumerate() {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            steps += &format!(
                "[[operator.steps]]\nmass = {m:.1}\nwait = 1.0\n\
                 [[operator.steps]]\ntravel = {{ distance = {:.1}, speed = 0.5, acceleration = 0.5 }}\n\
                 [[operator.steps]]\nwait = 80.0\n",
                sign
            );
        }
        let text = format!(
            "name = \"t\"\n[truth]\n{truth}\n[payload]\nmass = {:.1}\n[hoist]\ninitial_length = {lo:.1}\n{steps}",
            masses[0]
        );
        let s = Scenario::from_toml_str(&text, "inline").unwrap();
        let mut p = Plant::new(&s).unwrap();
        let dt = 0.01;
        let mut out = Vec::new();
        let (mut mass, mut moved, mut rest_since, mut samples) =
            (p.truth().mass, false, None, Vec::new());
        let mut finish = |mass: f64, samples: &mut Vec<f64>| {
            let ups: Vec<f64> = samples
                .windows(2)
                .enumerate()
                .filter(|(_, w)| w[0] < 0.0 && w[1] >= 0.0)
                .map(|(i, w)| (i as f64 + w[0] / (w[0] - w[1])) * dt)
                .collect();
            let n = ups.len();
            assert!(n >= 4, "{n} crossings at {mass} kg");
            out.push((mass, (ups[n - 1] - ups[0]) / (n - 1) as f64));
            samples.clear();
        };
        while !p.operator_done() {
            let m = p.measurements();
            p.step(m.operator_acceleration, dt);
            let t = p.truth();
            if t.mass != mass {
                finish(mass, &mut samples);
                (mass, moved, rest_since) = (t.mass, false, None);
            }
            if t.trolley.velocity.abs() > 1e-6 {
                moved = true;
                rest_since = None;
            } else if moved && rest_since.is_none() {
                rest_since = Some(t.time);
            }
            if rest_since.is_some_and(|r| t.time > r + 2.0) {
                samples.push(t.lateral_offset);
            }
        }
        finish(mass, &mut samples);
        out
    }

    #[test]
    fn free_sway_after_every_pick_up_and_set_down_has_the_period_of_eq_47() {
        for (lo, masses) in [
            (30.0, [10e3, 40e3, 10e3, 40e3]),
            (15.0, [20e3, 50e3, 20e3, 50e3]),
        ] {
            let periods = periods_after_load_changes(lo, &masses);
            assert_eq!(periods.len(), masses.len());
            for (mass, period) in periods {
                let model = NonlinearModel::new(CraneParams::default(), mass).unwrap();
                let w2 = crate::model::stretched_elastic_omega_sq(&model.params, lo, mass);
                let expected = 2.0 * std::f64::consts::PI / w2.sqrt();
                let error = (period - expected).abs() / expected;
                eprintln!(
                    "{lo} m {mass} kg: {period:.4} s vs {expected:.4} s ({:+.3} %)",
                    100.0 * (period - expected) / expected
                );
                assert!(
                    error <= 0.003,
                    "{lo} m, {mass} kg: period {period:.4} s against Eq. 47 (stretched) {expected:.4} s"
                );
            }
        }
    }

    /// `[truth]` changes the plant's period as it says: `period_error_percent` scales it
    /// (the model's Eq. 47 stays where it was), `rope_stiffness` gives the stiffer rope's
    /// Eq. 47.
    #[test]
    fn a_plant_unlike_the_model_sways_with_its_own_period() {
        let (lo, m) = (25.0, 50e3);
        let model = CraneParams::default();
        let eq47 = |p: &CraneParams| {
            2.0 * std::f64::consts::PI / crate::model::stretched_elastic_omega_sq(p, lo, m).sqrt()
        };
        for e in [-2.0, 2.0] {
            let (_, period) = periods_of_plant(lo, &[m], &format!("period_error_percent = {e}"))[0];
            let want = eq47(&model) * (1.0 + e / 100.0);
            eprintln!("period error {e:+} %: {period:.4} s, want {want:.4} s");
            assert!((period - want).abs() <= 0.001 * want, "{period} vs {want}");
        }
        let (_, period) = periods_of_plant(lo, &[m], "rope_stiffness = 1e9")[0];
        let rigid = eq47(&CraneParams { k: 1e9, ..model });
        eprintln!(
            "rigid ropes: {period:.4} s, Eq. 47 at k = 1e9 {rigid:.4} s, model {:.4} s",
            eq47(&model)
        );
        assert!(
            (period - rigid).abs() <= 0.003 * rigid,
            "{period} vs {rigid}"
        );
        assert!(rigid <= 0.97 * eq47(&model));
    }

    #[test]
    fn mass_changes_at_pick_up() {
        let text = r#"
name = "cycle"
[payload]
mass = 10000.0
[hoist]
initial_length = 20.0
[operator]
repeat = true
[[operator.steps]]
mass = 40000.0
wait = 2.0
[[operator.steps]]
travel = { distance = 10.0, speed = 2.0, acceleration = 0.5 }
[[operator.steps]]
mass = 10000.0
wait = 2.0
[[operator.steps]]
travel = { distance = -10.0, speed = 2.0, acceleration = 0.5 }
"#;
        let s = Scenario::from_toml_str(text, "inline").unwrap();
        let mut p = Plant::new(&s).unwrap();
        assert_eq!(p.truth().mass, 40e3);
        let c = p.operator().cycle_duration();
        let mut masses = Vec::new();
        while p.time() < 2.0 * c + 1.0 {
            let m = p.measurements();
            p.step(m.operator_acceleration, 0.01);
            masses.push(p.truth().mass);
        }
        assert!(!p.operator_done());
        assert!(masses.contains(&10e3));
        assert_eq!(p.truth().mass, 40e3);
        assert!(
            p.truth().trolley.position.abs() < 1e-3,
            "{}",
            p.truth().trolley.position
        );
    }
}
