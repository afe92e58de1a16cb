//! The simulated PLC without the network: the plant stepping at its physics step, a PLC
//! scan every `scan_ms` of crane time that reads the daemon's registers, applies the PLC
//! contract ([`super::plc_logic`]) and refreshes the PLC-owned registers in a
//! [`RegisterImage`].
//!
//! Pure and deterministic: the Modbus server ([`super::server`]) owns the clock and the
//! lock around the image, and calls [`SimulatedPlc::scan`] / [`SimulatedPlc::physics_step`].

use crate::plc::RegisterMap;
use crate::plc::{ControlWord, IoPlan, PlcInputs, PlcOutputs, RegisterImage, RegisterKind, Signal};

use super::error::SimError;
use super::handed_move::HandedMove;
use super::path_plc::{PathPlc, PathView};
use super::plc_logic::{Decision, DriveSource, PlcLogic};
use super::sim_registers::{faults, Layout, Range, TruthRegisters};
use crate::control::feedforward::operator_ramp::{DriveRamp, RampState};
use crate::control::path::PathSettings;
use crate::plc::ProfileBlockSpec;
use crate::settings::{PlcPositioning, SimSettings};
use crate::sim::plant::scenario::Scenario;
use crate::sim::plant::{Measurements, Plant, Truth};

/// What the simulated PLC looks like after its last scan (for tests, the demo and logs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSnapshot {
    /// Crane time of the scan [s].
    pub time: f64,
    /// What really happens.
    pub truth: Truth,
    /// What the PLC measures (before fault injection).
    pub measurements: Measurements,
    /// Who drives the trolley until the next scan, and why not the daemon.
    pub source: DriveSource,
    /// Crane time of the scan at which `source` took the drive [s].
    pub source_since: f64,
    pub fallback_reasons: u16,
    /// Acceleration command given to the drive [m/s^2].
    pub drive_command: f64,
    /// The operator's demand [m/s^2] (the joystick register).
    pub operator_demand: f64,
    /// What the PLC drives from when it does not forward the daemon [m/s^2]: the operator
    /// demand, or its own positioning move.
    pub fallback_demand: f64,
    /// What the daemon had written at the scan.
    pub daemon: PlcOutputs,
    /// Crane time the PLC last saw the daemon heartbeat change [s].
    pub last_heartbeat_change: Option<f64>,
    /// PLC control word and fault-injection bits in force.
    pub control_word: u16,
    pub faults: u16,
    /// PLC heartbeat published.
    pub plc_heartbeat: u16,
    /// Scans so far.
    pub scans: u64,
    pub watchdog_trips: u64,
    pub handovers: u64,
    /// Physics steps given up to the crane clock's catch-up bound (set by the server).
    pub slipped_steps: u64,
    /// Scans whose register refresh failed (a value not fitting a configured type).
    pub encode_errors: u64,
    /// Path mode, in a scenario with a `[path]` section.
    pub path: Option<PathView>,
}

pub use super::sim_config::{apply_overrides, scenario_for, DEFAULT_SCENARIO};

/// The plant, the PLC logic and the register plan.
#[derive(Debug, Clone)]
pub struct SimulatedPlc {
    plant: Plant,
    logic: PlcLogic,
    plan: IoPlan,
    layout: Layout,
    /// Physics step [s].
    step: f64,
    /// Physics steps per scan.
    scan_every: u64,
    steps: u64,
    last_scan: Option<u64>,
    fixed_demand: Option<f64>,
    /// The PLC's own ramp on the joystick speed reference, and its settings and speed-loop
    /// gain: its fallback when it does not forward the daemon.
    ramp: RampState,
    drive_ramp: DriveRamp,
    speed_loop_gain: f64,
    /// The fallback demand decided at the last scan [m/s^2].
    fallback: f64,
    /// In positioning mode while the daemon drives: the move to the target the PLC runs
    /// from the state it is handed if it takes the drive back.
    handed: Option<HandedMove>,
    /// `sim.plc_positioning` is `from_state`: a move handed back is driven from its state.
    from_state: bool,
    decision: Decision,
    plc_heartbeat: u16,
    scans: u64,
    control_word: u16,
    faults: u16,
    daemon: PlcOutputs,
    encode_errors: u64,
    last_error: Option<String>,
    initial_control_word: u16,
    slipped: u64,
    /// Path mode, for a scenario with a `[path]` section.
    path: Option<PathPlc>,
}

impl SimulatedPlc {
    /// Builds the PLC for `scenario` (already overridden, see [`scenario_for`]) serving
    /// `map`. Settings are validated here.
    pub fn new(
        scenario: &Scenario,
        map: &RegisterMap,
        settings: &SimSettings,
    ) -> Result<Self, SimError> {
        settings.validate()?;
        let plan = IoPlan::new(map)?;
        let read_blocks: Vec<Range> = plan
            .reads()
            .iter()
            .chain(plan.writes())
            .map(|r| Range {
                unit_id: r.unit_id,
                kind: r.kind,
                start: u32::from(r.start),
                end: u32::from(r.start) + u32::from(r.count),
            })
            .collect();
        let layout = Layout::new(
            map.unit_id,
            plan.placed(),
            &read_blocks,
            settings.panel_address,
            settings.truth_address,
        )?;
        let plant = Plant::new(scenario)?;
        let step = scenario.simulation.physics_step;
        let scan = settings.scan_ms / 1000.0;
        let ratio = scan / step;
        if (ratio - ratio.round()).abs() > 1e-6 || ratio.round() < 1.0 {
            return Err(SimError::Setting {
                key: "sim.scan_ms".into(),
                message: format!(
                    "{} ms is not a whole number of the scenario's {} s physics steps",
                    settings.scan_ms, step
                ),
            });
        }
        let limit = settings
            .command_limit
            .unwrap_or(scenario.trolley.max_acceleration);
        Ok(Self {
            plant,
            logic: PlcLogic::new(settings.watchdog_crane_seconds(), limit),
            plan,
            layout,
            step,
            scan_every: ratio.round() as u64,
            steps: 0,
            last_scan: None,
            fixed_demand: settings.operator_demand,
            ramp: RampState::REST,
            drive_ramp: scenario.operator.ramp,
            speed_loop_gain: settings.speed_loop_gain,
            fallback: 0.0,
            handed: None,
            from_state: settings.plc_positioning == PlcPositioning::FromState,
            decision: Decision {
                source: DriveSource::Operator,
                command: 0.0,
                reasons: 0,
            },
            plc_heartbeat: 0,
            scans: 0,
            control_word: settings.control_word,
            faults: 0,
            daemon: PlcOutputs::default(),
            encode_errors: 0,
            last_error: None,
            initial_control_word: settings.control_word,
            slipped: 0,
            path: None,
        })
    }

    /// Adds path mode when `scenario` has a `[path]` section: the load resting on its
    /// support, the profile block served, the request at `path.request_at`, the hoist on
    /// the daemon's hoist speed command while the PLC forwards it. Without a section the
    /// PLC is unchanged.
    pub fn with_path(
        mut self,
        scenario: &Scenario,
        path: &PathSettings,
        profile: &ProfileBlockSpec,
        map: &RegisterMap,
    ) -> Result<Self, SimError> {
        let Some((p, resting)) = PathPlc::new(scenario, path, profile, map)? else {
            return Ok(self);
        };
        let r = p.range();
        let panel = self.layout.panel;
        if r.unit_id == panel.unit_id
            && r.kind == panel.kind
            && r.start < panel.end
            && panel.start < r.end
        {
            return Err(SimError::Setting {
                key: "plc.profile.address".into(),
                message: format!(
                    "the profile's {} registers {}..{} overlap the simulator's panel at {} (sim.panel_address); move one, or use fewer path.bins",
                    r.kind, r.start, r.end, panel.start
                ),
            });
        }
        self.plant = Plant::new(&resting)?;
        self.layout.add_readable(r);
        self.path = Some(p);
        Ok(self)
    }

    /// Path mode's state (`None`: not a path scenario).
    pub fn path(&self) -> Option<&PathPlc> {
        self.path.as_ref()
    }

    /// The map's read and write plan.
    pub fn plan(&self) -> &IoPlan {
        &self.plan
    }

    /// Which addresses are served and writable.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Physics step [s of crane time].
    pub fn physics_step(&self) -> f64 {
        self.step
    }

    /// Crane time [s].
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.step
    }

    /// The plant (read-only).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The last encode failure, if any (for a one-time log line).
    pub fn take_error(&mut self) -> Option<String> {
        self.last_error.take()
    }

    /// A fresh image: every unit's tables, the panel holding the initial control word.
    pub fn new_image(&self) -> RegisterImage {
        let mut image = self.plan.new_image();
        for &u in self.layout.units() {
            image.ensure_unit(u);
        }
        let p = self.layout.panel;
        image.write_words(
            p.unit_id,
            RegisterKind::Holding,
            p.start as u16,
            &[self.initial_control_word, 0],
        );
        if let Some(path) = &self.path {
            path.publish_profile(&mut image);
        }
        image
    }

    /// Whether a PLC scan is due before the next physics step.
    pub fn scan_due(&self) -> bool {
        self.steps % self.scan_every == 0 && self.last_scan != Some(self.steps)
    }

    /// One physics step with the command decided at the last scan.
    pub fn physics_step_once(&mut self) {
        match &self.path {
            Some(p) => self
                .plant
                .step_with_hoist(self.decision.command, p.hoist_speed, self.step),
            None => self.plant.step(self.decision.command, self.step),
        }
        self.steps += 1;
    }

    /// Runs physics steps (and the scans falling between them) for `duration` seconds of
    /// crane time on `image`. For offline use and tests; the server interleaves the lock.
    pub fn run_for(&mut self, duration: f64, image: &mut RegisterImage) {
        let n = (duration / self.step).round().max(0.0) as u64;
        for _ in 0..n {
            if self.scan_due() {
                self.scan(image);
            }
            self.physics_step_once();
        }
    }

    fn operator_demand(&self, m: &Measurements) -> f64 {
        self.fixed_demand.unwrap_or(m.operator_acceleration)
    }

    /// The PLC's own drive demand: the operator's in joystick mode, the PLC's own move in
    /// positioning mode (a fixed demand replaces both). With a speed-reference joystick
    /// the operator's is the PLC's ramp on the reference plus its speed loop; the ramp
    /// starts from the trolley's speed whenever the PLC takes the drive back (and follows it
    /// while the daemon drives or the PLC runs its own move), so "joystick released"
    /// brings the trolley to rest from wherever it is.
    fn fallback_demand(&mut self, m: &Measurements) -> f64 {
        if let Some(d) = self.fixed_demand {
            return d;
        }
        let dt = self.step * self.scan_every as f64;
        match m.operator_speed_reference {
            Some(r) if !m.positioning => {
                if self.decision.source == DriveSource::Daemon {
                    self.ramp = RampState::from_speed(m.trolley_velocity);
                }
                let a = self.ramp.step(&self.drive_ramp, r, dt);
                a + self.speed_loop_gain * (self.ramp.velocity - m.trolley_velocity)
            }
            _ => {
                self.ramp = RampState::from_speed(m.trolley_velocity);
                self.positioning_demand(m, dt)
            }
        }
    }

    /// The PLC's own positioning: its schedule, unless the daemon drove this move and
    /// handed it back and `sim.plc_positioning` is `from_state`, in which case a move to
    /// the target from the state it is handed ([`HandedMove`]).
    fn positioning_demand(&mut self, m: &Measurements, dt: f64) -> f64 {
        let target = m.target_position.filter(|_| m.positioning);
        if self.from_state && target.is_some() && self.decision.source == DriveSource::Daemon {
            let limits = self
                .plant
                .operator()
                .positioning_limits(m.time + 0.5 * self.step);
            self.handed = target.zip(limits).and_then(|(x, (speed, acceleration))| {
                HandedMove::new(x, speed, acceleration, m.trolley_velocity)
            });
        }
        if self.handed.is_some_and(|h| Some(h.target) != target) {
            self.handed = None;
        }
        match self.handed.as_mut() {
            Some(h) => h.demand(
                &self.drive_ramp,
                self.speed_loop_gain,
                m.trolley_position,
                m.trolley_velocity,
                dt,
            ),
            None => m.fallback_acceleration,
        }
    }

    /// One PLC scan: read the daemon's registers and the panel, decide who drives, refresh
    /// the PLC-owned registers and the truth block.
    pub fn scan(&mut self, image: &mut RegisterImage) {
        self.last_scan = Some(self.steps);
        self.scans += 1;
        let now = self.time();
        let p = self.layout.panel;
        if let Some(&[cw, f]) = image
            .read_words(p.unit_id, RegisterKind::Holding, p.start as u16, 2)
            .and_then(|w| <&[u16; 2]>::try_from(w).ok())
        {
            self.control_word = cw;
            self.faults = f;
        }
        // decode_outputs_from only fails for signals outside the image, which new_image
        // rules out; fall back to "nothing written" (the operator drives) if it ever does.
        self.daemon = self.plan.decode_outputs_from(image).unwrap_or(PlcOutputs {
            acceleration_command: f64::NAN,
            ..PlcOutputs::default()
        });
        let m = self.plant.measurements();
        let operator = self.operator_demand(&m);
        // The PLC's control word: the panel's bits, with positioning (bit 2) requested
        // while the operator program is in positioning mode.
        let mut control_word = ControlWord(if m.positioning {
            self.control_word | ControlWord::POSITIONING
        } else {
            self.control_word
        });
        if self.path.as_ref().is_some_and(|p| p.requested(now)) {
            control_word = ControlWord(control_word.bits() | ControlWord::PATH);
        }
        self.fallback = self.fallback_demand(&m);
        self.decision = self
            .logic
            .scan(now, &self.daemon, control_word, self.fallback);
        if let Some(p) = self.path.as_mut() {
            p.scan(
                self.decision.source == DriveSource::Daemon,
                &self.daemon,
                control_word,
            );
            p.observe(&self.plant, now);
        }

        if self.faults & faults::FREEZE_INPUTS == 0 {
            if self.faults & faults::FREEZE_HEARTBEAT == 0 {
                self.plc_heartbeat = self.plc_heartbeat.wrapping_add(1);
            }
            let injected = |bit: u16, v: f64| if self.faults & bit != 0 { f64::NAN } else { v };
            // No value for a missing reading: NaN in an f32 register, else the sentinel.
            let nan_if_none = |v: Option<f64>| v.unwrap_or(f64::NAN);
            let sway = match m.sway_angle {
                Some(a) => injected(faults::SENSOR_ABSENT, a),
                None => f64::NAN,
            };
            let (target, hoist_target) = match &self.path {
                Some(p) if p.requested(now) => (Some(p.target()), Some(p.target_length)),
                _ => (m.target_position, m.hoist_target),
            };
            let inputs = PlcInputs::default()
                .with(Signal::TrolleyPosition, m.trolley_position)
                .with(Signal::TrolleyVelocity, m.trolley_velocity)
                .with(
                    Signal::CableLength,
                    injected(faults::CABLE_NAN, m.cable_length),
                )
                .with(Signal::Mass, m.mass)
                .with(Signal::SwayAngle, sway)
                .with(Signal::OperatorAcceleration, operator)
                .with(
                    Signal::OperatorSpeedReference,
                    nan_if_none(m.operator_speed_reference),
                )
                .with(Signal::PlcHeartbeat, self.plc_heartbeat)
                .with(Signal::ControlWord, control_word)
                .with(Signal::TargetPosition, nan_if_none(target))
                .with(Signal::HoistTarget, nan_if_none(hoist_target))
                .with(Signal::HoistSpeed, nan_if_none(m.hoist_speed));
            if let Err(e) = self.plan.encode_inputs_into(&inputs, image) {
                self.encode_errors += 1;
                if self.encode_errors == 1 {
                    self.last_error = Some(e.to_string());
                }
            }
        }
        let t = self.truth_registers();
        let tr = self.layout.truth;
        image.write_words(
            tr.unit_id,
            RegisterKind::Input,
            tr.start as u16,
            &t.to_words(),
        );
    }

    /// Records the crane clock's slipped-step count (the clock lives in the server) for the
    /// truth block and the snapshot.
    pub fn note_slipped(&mut self, slipped: u64) {
        self.slipped = slipped;
    }

    fn truth_registers(&self) -> TruthRegisters {
        let t = self.plant.truth();
        TruthRegisters {
            time: self.time(),
            sway_angle: t.sway_angle,
            lateral_offset: t.lateral_offset,
            applied_acceleration: t.trolley.acceleration,
            drive_command: self.decision.command,
            mass: t.mass,
            operator_position: t.operator_position,
            drive_source: self.decision.source.code(),
            fallback_reasons: self.decision.reasons,
            watchdog_trips: self.logic.watchdog_trips(),
            handovers: self.logic.handovers(),
            slipped_steps: self.slipped,
            clearance: self.path.as_ref().map_or(f64::NAN, |p| p.clearance),
        }
    }

    /// The state after the last scan.
    pub fn snapshot(&self) -> SimSnapshot {
        let m = self.plant.measurements();
        SimSnapshot {
            time: self.time(),
            truth: self.plant.truth(),
            measurements: m,
            source: self.decision.source,
            source_since: self.logic.source_since(),
            fallback_reasons: self.decision.reasons,
            drive_command: self.decision.command,
            operator_demand: self.operator_demand(&m),
            fallback_demand: self.fallback,
            daemon: self.daemon,
            last_heartbeat_change: self.logic.last_heartbeat_change(),
            control_word: self.control_word,
            faults: self.faults,
            plc_heartbeat: self.plc_heartbeat,
            scans: self.scans,
            watchdog_trips: self.logic.watchdog_trips(),
            handovers: self.logic.handovers(),
            slipped_steps: self.slipped,
            encode_errors: self.encode_errors,
            path: self.path.as_ref().map(PathPlc::view),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plc::value::{u32_from_wire, u32_to_wire};
    use crate::plc::{StatusWord as W, WordOrder};
    use crate::sim::plc_logic::fallback;

    fn f32_at(image: &RegisterImage, kind: RegisterKind, a: u16) -> f32 {
        let w = image.read_words(1, kind, a, 2).unwrap();
        f32::from_bits(u32_from_wire([w[0], w[1]], WordOrder::Abcd))
    }

    fn parked(settings: SimSettings) -> (SimulatedPlc, RegisterImage) {
        let s = SimSettings {
            operator_demand: settings.operator_demand.or(Some(0.0)),
            ..settings
        };
        let sc = scenario_for(&s).unwrap();
        let plc = SimulatedPlc::new(&sc, &RegisterMap::default(), &s).unwrap();
        let image = plc.new_image();
        (plc, image)
    }

    fn write_daemon(image: &mut RegisterImage, cmd: f32, hb: u16, status: u16) {
        let [a, b] = u32_to_wire(cmd.to_bits(), WordOrder::Abcd);
        assert!(image.write_words(1, RegisterKind::Holding, 100, &[a, b]));
        assert!(image.write_words(1, RegisterKind::Holding, 106, &[hb, status]));
    }

    #[test]
    fn container_cycle_registers_are_the_plant() {
        let s = SimSettings::default();
        let sc = scenario_for(&s).unwrap();
        let mut plc = SimulatedPlc::new(&sc, &RegisterMap::default(), &s).unwrap();
        let mut image = plc.new_image();
        plc.run_for(2.0, &mut image);
        // 2 s of 10 ms scans: 200 scans, heartbeat 200.
        assert_eq!(plc.snapshot().scans, 200);
        assert_eq!(
            image.read_words(1, RegisterKind::Holding, 12, 2),
            Some(&[200, 1][..])
        );
        let lo = f32_at(&image, RegisterKind::Holding, 4);
        assert_eq!(lo, 30.0);
        let mass = f32_at(&image, RegisterKind::Holding, 6);
        // 40 t picked up at t = 0, load-cell noise 200 kg.
        assert!((mass - 40_000.0).abs() < 1000.0, "{mass}");
        let t = f32_at(&image, RegisterKind::Input, 300);
        assert!((t - 1.99).abs() < 1e-4, "{t}");
        assert_eq!(
            f32_at(&image, RegisterKind::Input, 310),
            40_000.0,
            "true mass"
        );
    }

    #[test]
    fn daemon_drives_while_alive_and_loses_the_drive_after_the_watchdog() {
        let (mut plc, mut image) = parked(SimSettings::default());
        let mut hb = 0;
        // 1 s of a live daemon commanding 0.2 m/s^2 every 10 ms.
        for _ in 0..100 {
            hb += 1;
            write_daemon(&mut image, 0.2, hb, W::ACTIVE);
            plc.run_for(0.01, &mut image);
        }
        let s = plc.snapshot();
        assert_eq!(s.source, DriveSource::Daemon);
        assert!((s.truth.trolley.acceleration - 0.2).abs() < 1e-3);
        // v ~ 0.2 * (1 - 0.05 lag - 0.01 first scan) m/s.
        assert!(
            (s.truth.trolley.velocity - 0.188).abs() < 0.003,
            "{}",
            s.truth.trolley.velocity
        );
        // The daemon dies: within 100 ms + one 10 ms scan the operator (0) drives again.
        let died = plc.time();
        let mut back = None;
        for _ in 0..30 {
            plc.run_for(0.01, &mut image);
            if plc.snapshot().source == DriveSource::Operator && back.is_none() {
                back = Some(plc.time() - 0.01 - died);
                assert_eq!(plc.snapshot().fallback_reasons, fallback::HEARTBEAT_STALE);
            }
        }
        let back = back.unwrap();
        assert!(back > 0.1 - 1e-9 && back <= 0.11 + 1e-9, "{back}");
        let s = plc.snapshot();
        assert_eq!((s.watchdog_trips, s.handovers), (1, 1));
        // The 50 ms drive lag decays 0.2 m/s^2 to 0.2 * exp(-0.19 / 0.05) = 0.0045 by now.
        assert!(
            s.truth.trolley.acceleration.abs() < 0.006,
            "{}",
            s.truth.trolley.acceleration
        );
        assert!(s.truth.trolley.acceleration.abs() > 0.003);
        // Truth registers agree.
        assert_eq!(
            image.read_words(1, RegisterKind::Input, 314, 4),
            Some(&[0, 2, 1, 1][..])
        );
    }

    #[test]
    fn panel_sets_the_control_word_and_injects_faults() {
        let (mut plc, mut image) = parked(SimSettings {
            control_word: 3,
            ..SimSettings::default()
        });
        plc.run_for(0.05, &mut image);
        assert_eq!(
            image.read_words(1, RegisterKind::Holding, 13, 1),
            Some(&[3][..])
        );
        assert!(f32_at(&image, RegisterKind::Holding, 8).is_finite());
        image.write_words(
            1,
            RegisterKind::Holding,
            200,
            &[
                0,
                faults::SENSOR_ABSENT | faults::CABLE_NAN | faults::FREEZE_HEARTBEAT,
            ],
        );
        let hb = image.read_words(1, RegisterKind::Holding, 12, 1).unwrap()[0];
        plc.run_for(0.05, &mut image);
        assert_eq!(
            image.read_words(1, RegisterKind::Holding, 12, 2),
            Some(&[hb, 0][..])
        );
        assert!(f32_at(&image, RegisterKind::Holding, 8).is_nan());
        assert!(f32_at(&image, RegisterKind::Holding, 4).is_nan());
        image.write_words(1, RegisterKind::Holding, 201, &[faults::FREEZE_INPUTS]);
        plc.run_for(0.01, &mut image);
        let frozen = image
            .read_words(1, RegisterKind::Holding, 0, 14)
            .unwrap()
            .to_vec();
        plc.run_for(0.5, &mut image);
        assert_eq!(
            image.read_words(1, RegisterKind::Holding, 0, 14).unwrap(),
            &frozen[..]
        );
        // The truth block keeps running.
        assert!((f32_at(&image, RegisterKind::Input, 300) - 0.6).abs() < 0.011);
    }

    #[test]
    fn fixed_demand_moves_the_parked_crane() {
        let (mut plc, mut image) = parked(SimSettings {
            operator_demand: Some(0.1),
            ..SimSettings::default()
        });
        plc.run_for(1.0, &mut image);
        let s = plc.snapshot();
        assert_eq!(s.operator_demand, 0.1);
        assert_eq!(f32_at(&image, RegisterKind::Holding, 10), 0.1);
        assert!(
            (s.truth.trolley.velocity - 0.095).abs() < 0.002,
            "{}",
            s.truth.trolley.velocity
        );
        assert_eq!(s.truth.cable_length, 30.0);
    }

    #[test]
    fn scan_must_be_whole_physics_steps() {
        let s = SimSettings {
            scan_ms: 10.0,
            ..SimSettings::default()
        };
        let mut sc = scenario_for(&s).unwrap();
        sc.simulation.physics_step = 0.003;
        let e = SimulatedPlc::new(&sc, &RegisterMap::default(), &s).unwrap_err();
        assert!(e.to_string().starts_with("sim.scan_ms"), "{e}");
    }
}
