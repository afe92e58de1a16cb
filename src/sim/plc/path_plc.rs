//! The simulated PLC's side of path mode, for a scenario with a `[path]` section: the
//! ship-profile system (the profile block it serves), the operator program's path request
//! (control word bit 3 with the target pair at `path.request_at`), the hoist drive's
//! source (the daemon's hoist speed command, or the PLC's own hoist control with its lever
//! at rest) and the true clearance of the truth block.
//!
//! The PLC forwards the hoist speed command only while it forwards the trolley command
//! (heartbeat moving, ACTIVE, FAULT clear, drive requested), path mode requested, status
//! bit 14 set, and the command finite within the hoist's speed limit. Otherwise its own
//! hoist control has the hoist at once: the lever is at rest, so the hoist stops at its
//! deceleration.

use crate::control::path::PathSettings;
use crate::plc::{
    ControlWord, PlcOutputs, ProfileBlock, ProfileBlockSpec, RegisterImage, RegisterMap, StatusWord,
};
use crate::sim::plant::scenario::Scenario;
use crate::sim::plant::ship_profile::PathSection;
use crate::sim::plant::Plant;

use super::error::SimError;
use super::sim_registers::Range;

/// Path mode on the simulated PLC.
#[derive(Debug, Clone)]
pub struct PathPlc {
    section: PathSection,
    block: ProfileBlock,
    bins: Vec<f64>,
    /// The rope length that lands the load on the support under the target [m].
    pub target_length: f64,
    half_width: f64,
    skip: Vec<usize>,
    hoist_limit: f64,
    /// The hoist speed the drive follows until the next scan [m/s, + = lowering].
    pub hoist_speed: f64,
    /// The daemon's hoist command was forwarded at the last scan.
    pub forwarded: bool,
    /// True clearance at the last scan [m].
    pub clearance: f64,
    /// The least true clearance since the request [m].
    pub least_clearance: f64,
    /// The load's centre [m] and its lowest point above the quay [m] at the last scan.
    pub load_x: f64,
    pub load_bottom: f64,
}

/// Path mode on the simulated PLC, as the snapshot carries it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathView {
    pub target: f64,
    pub target_length: f64,
    pub clearance: f64,
    pub least_clearance: f64,
    pub load_x: f64,
    pub load_bottom: f64,
    /// The hoist speed the drive follows [m/s] and whether it is the daemon's.
    pub hoist_speed: f64,
    pub forwarded: bool,
}

impl PathPlc {
    /// Path mode for `scenario` (`None` without a `[path]` section) and the scenario with
    /// the load resting on its support at the start.
    pub fn new(
        scenario: &Scenario,
        path: &PathSettings,
        spec: &ProfileBlockSpec,
        map: &RegisterMap,
    ) -> Result<Option<(Self, Scenario)>, SimError> {
        let Some(section) = scenario.path.clone() else {
            return Ok(None);
        };
        let plant = Plant::new(scenario)?;
        let half_width = 0.5 * path.load_width;
        let model = plant.model();
        let x0 = scenario.trolley.initial_position;
        let mut resting = scenario.clone();
        resting.hoist.initial_length = section.resting_length(model, x0, half_width);
        let target_length = section.resting_length(model, section.target, half_width);
        let bins = section.bins(
            &plant.params(),
            path.profile_start,
            path.bin_width,
            path.bins,
        );
        let block = ProfileBlock::new(spec, map, path.bins).map_err(|e| SimError::Setting {
            key: format!("plc.profile.{}", e.key),
            message: e.message,
        })?;
        let mut skip = section.supports(x0, half_width);
        skip.extend(section.supports(section.target, half_width));
        Ok(Some((
            Self {
                section,
                block,
                bins,
                target_length,
                half_width,
                skip,
                hoist_limit: path.hoist_speed_empty,
                hoist_speed: 0.0,
                forwarded: false,
                clearance: f64::NAN,
                least_clearance: f64::INFINITY,
                load_x: f64::NAN,
                load_bottom: f64::NAN,
            },
            resting,
        )))
    }

    /// The profile block's registers (the layout answers reads of them).
    pub fn range(&self) -> Range {
        let (unit_id, kind, start, last) = self.block.range();
        Range {
            unit_id,
            kind,
            start: u32::from(start),
            end: last + 1,
        }
    }

    /// Publishes the profile (the ship-profile system's scan) into `image`.
    pub fn publish_profile(&self, image: &mut RegisterImage) {
        self.block.encode_into(image, &self.bins);
    }

    /// Publishes `bins` instead (a test's ship-profile system that sees something else).
    pub fn publish_bins(&self, image: &mut RegisterImage, bins: &[f64]) {
        self.block.encode_into(image, bins);
    }

    /// The profile the ship-profile system publishes [m per bin].
    pub fn bins(&self) -> &[f64] {
        &self.bins
    }

    /// The section's trolley target [m].
    pub fn target(&self) -> f64 {
        self.section.target
    }

    /// Whether the operator program requests the path move at crane time `t`.
    pub fn requested(&self, t: f64) -> bool {
        t >= self.section.request_at
    }

    /// One scan: who drives the hoist until the next scan. `daemon_drives`: the trolley
    /// command is forwarded this scan.
    pub fn scan(&mut self, daemon_drives: bool, daemon: &PlcOutputs, control_word: ControlWord) {
        let v = daemon.hoist_speed_command;
        self.forwarded = daemon_drives
            && control_word.path()
            && daemon.status_word.has(StatusWord::PATH_ACTIVE)
            && v.is_finite()
            && v.abs() <= self.hoist_limit;
        self.hoist_speed = if self.forwarded { v } else { 0.0 };
    }

    /// The snapshot's view.
    pub fn view(&self) -> PathView {
        PathView {
            target: self.section.target,
            target_length: self.target_length,
            clearance: self.clearance,
            least_clearance: self.least_clearance,
            load_x: self.load_x,
            load_bottom: self.load_bottom,
            hoist_speed: self.hoist_speed,
            forwarded: self.forwarded,
        }
    }

    /// The profile's outline under the load's way: the top of what stands at `x` [m].
    pub fn top_at(&self, x: f64) -> f64 {
        self.section.top_over(x, x)
    }

    /// Updates the true clearance from `plant`'s state.
    pub fn observe(&mut self, plant: &Plant, t: f64) {
        let truth = plant.truth();
        let corners = self
            .section
            .corners(plant.model(), &truth.payload, self.half_width);
        self.load_x = truth.payload.x;
        self.load_bottom = corners.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
        self.clearance = self.section.true_clearance(&corners, &self.skip);
        if self.requested(t) {
            self.least_clearance = self.least_clearance.min(self.clearance);
        }
    }
}
