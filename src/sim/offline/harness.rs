//! A deterministic harness: the daemon's [`CycleCore`] and the [`SimulatedPlc`] exchanging
//! one register image in virtual time. No sockets, no clocks: each daemon cycle advances
//! the plant (and its PLC scans) to the cycle's time, reads the input spans of the plan
//! from the image, steps the core, and applies its write blocks to the image, exactly the
//! bytes the Modbus path would carry. The same run gives the same registers every time,
//! so the PLC contract can be tested to the cycle, in milliseconds.
//!
//! Beside what the simulator's own panel offers (control word, fault injection), a test
//! can make the PLC send any value ([`Harness::force`]) and cut the link
//! ([`Harness::set_link_up`]).

use thiserror::Error;

use crate::control::path::{PathPlan, PathPlanner, PathRefusal, Schedule};
use crate::control::ControlError;
use crate::daemon::core::{CycleCore, CycleReport};
use crate::daemon::publish::count_cycle;
use crate::daemon::DaemonFault;
use crate::plc::{
    Block, IoPlan, PlcInputs, PlcOutputs, ProfileBlock, RegisterImage, RegisterKind, Signal, Value,
};
use crate::settings::Settings;
use crate::sim::plant::scenario::Scenario;
use crate::sim::plc::error::SimError;
use crate::sim::plc::simulated_plc::{SimSnapshot, SimulatedPlc};
use crate::telemetry::Metrics;

/// The harness could not be built.
#[derive(Debug, Error)]
pub enum HarnessError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("controller: {0}")]
    Controller(#[from] ControlError),
    #[error("cycle.time_scale must be 1 in the harness (its virtual time is crane time), got {0}")]
    TimeScale(f64),
    #[error("path mode: {0}")]
    Path(String),
}

/// The daemon and the simulated PLC in one process, in virtual time.
#[derive(Debug)]
pub struct Harness {
    core: CycleCore,
    plc: SimulatedPlc,
    image: RegisterImage,
    /// The daemon's read/write plan.
    plan: IoPlan,
    /// The PLC's own plan (the same unless built by [`Harness::with_plc_map`]).
    plc_plan: IoPlan,
    /// Daemon cycle period [s of crane time].
    period: f64,
    /// Cycles run so far.
    cycles: u64,
    forced: Vec<(Signal, Value)>,
    link_up: bool,
    /// Reads still to fail with a timeout (replies the PLC drops).
    dropped_replies: u32,
    /// How long after its read the daemon writes [s] (the request round trip).
    latency: f64,
    metrics: Option<Metrics>,
    path: PathHarness,
}

/// The harness's path planner: it plans on the cycle's own thread, and the answer reaches
/// the core [`PLAN_LATENCY`] later in virtual time (as the planner thread's would).
#[derive(Debug)]
struct PathHarness {
    planner: PathPlanner,
    block: Option<ProfileBlock>,
    pending: Option<(f64, u64, Result<PathPlan, PathRefusal>)>,
    /// Crane time of every plan handed out [s].
    plans: Vec<f64>,
    /// The PLC answers profile reads.
    served: bool,
}

/// Virtual time a path plan takes in the harness [s] (the planner thread's order).
pub const PLAN_LATENCY: f64 = 0.2;

impl PathHarness {
    fn new(settings: &Settings) -> Result<Self, HarnessError> {
        let (planner, block) =
            crate::daemon::path_planner::for_settings(settings).map_err(HarnessError::Path)?;
        Ok(Self {
            planner,
            block,
            pending: None,
            plans: Vec::new(),
            served: true,
        })
    }
}

impl Harness {
    /// The daemon as configured by `settings`, against the simulated PLC of its `[sim]`
    /// section (scenario and `[crane]` overrides included), on the settings' register map.
    /// `cycle.time_scale` must be 1 (virtual time is crane time).
    pub fn new(settings: &Settings) -> Result<Self, HarnessError> {
        let sim = crate::sim::SimConfig::from_settings(settings);
        let scenario = sim.scenario()?;
        Self::with_scenario(settings, &scenario)
    }

    /// As [`Harness::new`], with this scenario (its `[sim]` overrides already applied).
    pub fn with_scenario(settings: &Settings, scenario: &Scenario) -> Result<Self, HarnessError> {
        Self::with_plc_map(settings, scenario, &settings.plc.map)
    }

    /// As [`Harness::with_scenario`], but the PLC encodes its registers with `plc_map`
    /// while the daemon decodes them with its own `settings.plc.map`: how a daemon whose
    /// map corrects an offset (a rope-length encoder calibrated by `antisway calibrate`)
    /// sees a PLC that sends the raw reading. The two maps must place the same registers.
    pub fn with_plc_map(
        settings: &Settings,
        scenario: &Scenario,
        plc_map: &crate::plc::RegisterMap,
    ) -> Result<Self, HarnessError> {
        if settings.cycle.time_scale != 1.0 {
            return Err(HarnessError::TimeScale(settings.cycle.time_scale));
        }
        let mut plc = SimulatedPlc::new(scenario, plc_map, &settings.sim)?.with_path(
            scenario,
            &settings.path,
            &settings.plc.profile,
            plc_map,
        )?;
        let path = PathHarness::new(settings)?;
        let plc_plan = IoPlan::new(plc_map).map_err(SimError::from)?;
        let plan = IoPlan::new(&settings.plc.map).map_err(SimError::from)?;
        let mut image = plc.new_image();
        // The PLC scans once at power-on, before any client can read (as the server does).
        plc.scan(&mut image);
        Ok(Self {
            core: CycleCore::new(settings)?,
            plc,
            image,
            plan,
            plc_plan,
            period: settings.cycle.crane_period_s(),
            cycles: 0,
            forced: Vec::new(),
            link_up: true,
            dropped_replies: 0,
            latency: 0.001,
            metrics: None,
            path,
        })
    }

    /// Count faults and invalid inputs into `metrics` as the daemon does.
    #[must_use]
    pub fn with_metrics(mut self, metrics: Metrics) -> Self {
        self.metrics = Some(metrics);
        self
    }

    /// The metrics, if counted.
    pub fn metrics(&self) -> Option<&Metrics> {
        self.metrics.as_ref()
    }

    /// Virtual time of the next daemon cycle [s].
    pub fn time(&self) -> f64 {
        self.cycles as f64 * self.period
    }

    /// The simulated PLC after its last scan.
    pub fn snapshot(&self) -> SimSnapshot {
        self.plc.snapshot()
    }

    /// The register image both sides share.
    pub fn image(&self) -> &RegisterImage {
        &self.image
    }

    /// What the daemon last wrote, as the PLC reads it.
    pub fn written(&self) -> Option<PlcOutputs> {
        self.plan.decode_outputs_from(&self.image).ok()
    }

    /// The PLC control word on the simulator's panel (bit 0 enable, bit 1 shadow).
    pub fn set_control_word(&mut self, word: u16) {
        self.write_panel(0, word);
    }

    /// The simulator's fault-injection bits (`sim_registers::faults`).
    pub fn set_faults(&mut self, bits: u16) {
        self.write_panel(1, bits);
    }

    fn write_panel(&mut self, offset: u32, value: u16) {
        let p = self.plc.layout().panel;
        let address = u16::try_from(p.start + offset).unwrap_or(u16::MAX);
        self.image
            .write_words(p.unit_id, RegisterKind::Holding, address, &[value]);
    }

    /// From the next PLC scan on, the PLC sends `value` for `signal` whatever the plant
    /// says (a broken sensor, a PLC program bug).
    pub fn force(&mut self, signal: Signal, value: Value) {
        self.release(signal);
        self.forced.push((signal, value));
    }

    /// The PLC sends the plant's value for `signal` again.
    pub fn release(&mut self, signal: Signal) {
        self.forced.retain(|(s, _)| *s != signal);
    }

    /// A link that is down fails every read and write (PLC unreachable) until it is up.
    pub fn set_link_up(&mut self, up: bool) {
        self.link_up = up;
    }

    /// The next `n` reads get no reply (the request times out; the link stays up).
    pub fn drop_replies(&mut self, n: u32) {
        self.dropped_replies = n;
    }

    /// The next cycle runs `n` periods late: the ticks a slow cycle skipped (a read that
    /// waited for its timeout, a host that stalled the cycle thread). The plant runs on
    /// meanwhile, with the last write.
    pub fn skip_ticks(&mut self, n: u64) {
        self.cycles += n;
    }

    /// Runs one daemon cycle: the plant up to the cycle's time, read, step, write.
    pub fn cycle(&mut self) -> CycleReport {
        let now = self.time();
        self.advance_plant_to(now);
        let read = self.read();
        let report = self
            .core
            .cycle(read.as_ref().map_err(|f| *f), now, now + self.latency);
        if self.link_up {
            if let Ok(blocks) = self.plan.encode_outputs(&report.outputs) {
                for block in &blocks {
                    self.image.apply(block);
                }
            }
        }
        if let Some(m) = &self.metrics {
            count_cycle(m, &report);
        }
        self.path_io(now);
        self.cycles += 1;
        report
    }

    /// What the runner does for path mode after a cycle: a new job planned (its answer
    /// due [`PLAN_LATENCY`] later), a due answer handed in, the profile read when due.
    fn path_io(&mut self, now: f64) {
        if let Some(job) = self.core.take_path_job() {
            let r = self
                .path
                .planner
                .plan(&job.request, &job.profile, Schedule::Overlapped);
            self.path.plans.push(now);
            self.path.pending = Some((now + PLAN_LATENCY, job.id, r));
        }
        if self
            .path
            .pending
            .as_ref()
            .is_some_and(|p| p.0 <= now + 1e-9)
        {
            if let Some((_, id, r)) = self.path.pending.take() {
                self.core.path_planned(id, r, now);
            }
        }
        if let Some(block) = self
            .path
            .block
            .as_ref()
            .filter(|_| self.core.profile_due(now))
        {
            let replies: Option<Vec<Block>> = if self.link_up && self.path.served {
                block.reads().iter().map(|s| self.image.read(s)).collect()
            } else {
                None
            };
            let mut bins = Vec::new();
            let got = replies
                .and_then(|r| block.decode(&r, &mut bins))
                .map(|()| bins);
            self.core.profile_read(got, now);
        }
    }

    /// Whether the PLC answers the profile reads (a ship-profile system that fails).
    pub fn set_profile_served(&mut self, served: bool) {
        self.path.served = served;
    }

    /// The PLC's profile block holds `bins` from now on (what its scanner sees).
    pub fn publish_profile(&mut self, bins: &[f64]) {
        if let Some(p) = self.plc.path() {
            p.publish_bins(&mut self.image, bins);
        }
    }

    /// Crane times at which path plans were handed out [s].
    pub fn path_plans(&self) -> &[f64] {
        &self.path.plans
    }

    /// The simulated PLC (its path state, its plant).
    pub fn plc(&self) -> &SimulatedPlc {
        &self.plc
    }

    /// Runs `seconds` of daemon cycles; returns every report.
    pub fn run(&mut self, seconds: f64) -> Vec<CycleReport> {
        let n = (seconds / self.period).round().max(0.0) as usize;
        (0..n).map(|_| self.cycle()).collect()
    }

    /// Runs cycles until `done` holds for a report (at most `seconds`); returns that
    /// report and the virtual time it was produced at.
    pub fn run_until(
        &mut self,
        seconds: f64,
        mut done: impl FnMut(&CycleReport) -> bool,
    ) -> Option<(CycleReport, f64)> {
        let n = (seconds / self.period).round().max(0.0) as usize;
        for _ in 0..n {
            let t = self.time();
            let r = self.cycle();
            if done(&r) {
                return Some((r, t));
            }
        }
        None
    }

    fn advance_plant_to(&mut self, t: f64) {
        let half = 0.5 * self.plc.physics_step();
        while self.plc.time() < t - half {
            if self.plc.scan_due() {
                self.plc.scan(&mut self.image);
                self.apply_forced();
            }
            self.plc.physics_step_once();
        }
    }

    /// Rewrites the forced signals into the image, the way the PLC would encode them.
    fn apply_forced(&mut self) {
        if self.forced.is_empty() {
            return;
        }
        if let Ok(mut inputs) = self.decode_with(&self.plc_plan) {
            for &(s, v) in &self.forced {
                inputs.set(s, v);
            }
            // A value the map's type cannot carry is simply not written (as on a real PLC,
            // the register keeps its last value).
            let _ = self.plc_plan.encode_inputs_into(&inputs, &mut self.image);
        }
    }

    fn decode(&self) -> Result<PlcInputs, DaemonFault> {
        self.decode_with(&self.plan)
    }

    fn decode_with(&self, plan: &IoPlan) -> Result<PlcInputs, DaemonFault> {
        let blocks: Option<Vec<Block>> = plan.reads().iter().map(|r| self.image.read(r)).collect();
        let blocks = blocks.ok_or(DaemonFault::PlcException)?;
        plan.decode_inputs(&blocks)
            .map_err(|_| DaemonFault::PlcProtocol)
    }

    fn read(&mut self) -> Result<PlcInputs, DaemonFault> {
        if !self.link_up {
            return Err(DaemonFault::PlcUnreachable);
        }
        if self.dropped_replies > 0 {
            self.dropped_replies -= 1;
            return Err(DaemonFault::PlcTimeout);
        }
        self.decode()
    }
}
