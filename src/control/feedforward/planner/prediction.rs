//! The planner's prediction: the plan's command through the nominal drive lag
//! ([`LaggedTrolley`]) driving the sway oscillator ([`Oscillator`]) with the step's mean
//! trolley acceleration, the mode following the rope-length forecast (with `remode` at
//! every mode change) - the same models the controller runs as its reference.
//!
//! Time grid: t_k = k h. The rope-length forecast does not depend on the trolley, so the
//! mode of every cell (`CELL_STEPS` grid steps) is computed once per plan, with
//! sin/cos(w h), sin/cos(w H) (H = cell length) and e^(-h/lag), e^(-H/lag); a simulation is
//! then a cheap loop. Each step holds the command at its exact mean over the step (the
//! command is piecewise linear, its integral is closed-form), which is what a controller
//! sending [`Plan::command_mean`] does. Where nothing happens (the command constant and the
//! lag settled: 10 lag times after the last corner) one step spans up to the next corner or
//! the next cell boundary: both models are exact for a held input. In between, while the
//! lag's transient decays, held steps double in length every 3 lag ln 2 (the error of a
//! held step against the decaying input goes as e^(-age/lag) length^3: so it stays as at
//! the corner).

use crate::control::feedforward::drive_model::LaggedTrolley;
use crate::control::modal::Oscillator;
use crate::model::SwayMode;

use super::plan::Plan;
use super::{HoistForecast, PlanError};

/// Grid steps per mode cell.
pub(crate) const CELL_STEPS: u64 = 4;
/// Most mode cells of a forecast (410 s of hoisting at the default step); a hoist lasting
/// longer is taken to stop there.
pub(crate) const MAX_CELLS: usize = 4096;
/// The lag counts as settled this many lag times after a corner of the command.
const SETTLE_LAGS: f64 = 10.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Cell {
    pub mode: SwayMode,
    sin_h: f64,
    cos_h: f64,
    sin_2h: f64,
    cos_2h: f64,
    sin_c: f64,
    cos_c: f64,
    /// mu of this cell / mu of the next (the modal-momentum factor of `remode` at the
    /// boundary), set once the next cell is known.
    remode_next: f64,
}

impl Cell {
    fn new(mode: SwayMode, h: f64, hc: f64) -> Self {
        let (sin_h, cos_h) = (mode.omega * h).sin_cos();
        let (sin_2h, cos_2h) = (mode.omega * 2.0 * h).sin_cos();
        let (sin_c, cos_c) = (mode.omega * hc).sin_cos();
        Self {
            mode,
            sin_h,
            cos_h,
            sin_2h,
            cos_2h,
            sin_c,
            cos_c,
            remode_next: 1.0,
        }
    }
}

/// Simulation state on the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SimState {
    /// Grid index: t = k h.
    pub k: u64,
    pub trolley: LaggedTrolley,
    pub osc: Oscillator,
}

/// The rope-length forecast and the per-cell modes of one plan.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    pub h: f64,
    pub lag: f64,
    decay_h: f64,
    decay_2h: f64,
    decay_c: f64,
    window: f64,
    /// Age after a corner at which held steps may double in length [s]: 3 lag ln 2.
    doubling: f64,
    cells: Vec<Cell>,
    /// Sway phase at the start of each cell and at the tail's [rad]: the integral of w
    /// from t = 0 (the closed-form forecast of a hoisting move, see `robust.rs`).
    phase: Vec<f64>,
    tail: Cell,
    /// Start length, the hoist forecast, and when the hoist's motion ends [s].
    lo0: f64,
    hoist: Option<HoistForecast>,
    hoist_end: f64,
    /// Shortest period over the forecast [s].
    pub min_period: f64,
    /// The mode at the start length: the start sway is given in it.
    start_mode: SwayMode,
}

impl Grid {
    pub fn new(h: f64, lag: f64) -> Self {
        let placeholder = SwayMode::from_oscillator(1.0, 1.0, 1.0);
        Self {
            h,
            lag,
            decay_h: if lag > 0.0 { (-h / lag).exp() } else { 0.0 },
            decay_2h: if lag > 0.0 {
                (-2.0 * h / lag).exp()
            } else {
                0.0
            },
            decay_c: if lag > 0.0 {
                (-h * CELL_STEPS as f64 / lag).exp()
            } else {
                0.0
            },
            window: SETTLE_LAGS * lag,
            doubling: 3.0 * lag * std::f64::consts::LN_2,
            cells: Vec::with_capacity(MAX_CELLS),
            phase: Vec::with_capacity(MAX_CELLS + 1),
            tail: Cell::new(placeholder, h, h * CELL_STEPS as f64),
            lo0: 0.0,
            hoist: None,
            hoist_end: 0.0,
            min_period: f64::INFINITY,
            start_mode: placeholder,
        }
    }

    fn cell_len(&self) -> f64 {
        self.h * CELL_STEPS as f64
    }

    /// Forecast: from `lo0` along the hoist forecast (constant length when `None`).
    pub fn build(
        &mut self,
        lo0: f64,
        hoist: Option<HoistForecast>,
        mode_of: &dyn Fn(f64) -> SwayMode,
    ) -> Result<(), PlanError> {
        let get = |lo: f64| {
            let m = mode_of(lo);
            if m.is_valid() {
                Ok(m)
            } else {
                Err(PlanError::InvalidMode { rope_length: lo })
            }
        };
        self.cells.clear();
        self.lo0 = lo0;
        self.hoist = None;
        self.hoist_end = 0.0;
        let (h, hc) = (self.h, self.cell_len());
        let mut lo_end = lo0;
        if let Some(f) = hoist {
            let duration = f.duration_from(lo0);
            let moves = (f.final_target() - lo0).abs() > 0.0 || f.profile.is_some();
            if duration > 0.0 && duration.is_finite() && moves {
                let n = ((duration / hc).ceil() as usize).clamp(1, MAX_CELLS);
                self.hoist = Some(f);
                self.hoist_end = duration.min(n as f64 * hc);
                lo_end = self.length_at(self.hoist_end);
                for c in 0..n {
                    let lo = self.length_at((c as f64 + 0.5) * hc);
                    self.cells.push(Cell::new(get(lo)?, h, hc));
                }
            }
        }
        self.tail = Cell::new(get(lo_end)?, h, hc);
        // The remode factor at every boundary, as `Oscillator::remode` computes it.
        let tail_mass = self.tail.mode.modal_mass;
        for c in 0..self.cells.len() {
            let next = self
                .cells
                .get(c + 1)
                .map_or(tail_mass, |n| n.mode.modal_mass);
            let here = self.cells[c].mode.modal_mass;
            self.cells[c].remode_next = here / next;
        }
        self.phase.clear();
        let mut acc = 0.0;
        for c in &self.cells {
            self.phase.push(acc);
            acc += c.mode.omega * hc;
        }
        self.phase.push(acc);
        let start = get(lo0)?;
        self.start_mode = start;
        self.min_period = self
            .cells
            .iter()
            .map(|c| c.mode.period)
            .fold(self.tail.mode.period.min(start.period), f64::min);
        Ok(())
    }

    /// The simulation state at t = 0 from the start's trolley and sway: the sway is given
    /// in the start length's mode, the first cell's mode is sampled half a cell later, so
    /// the modal momentum is carried over.
    pub fn start_state(&self, trolley: LaggedTrolley, sway: Oscillator) -> SimState {
        let mut osc = sway;
        osc.remode(&self.start_mode, &self.cell_of_k(0).mode);
        SimState { k: 0, trolley, osc }
    }

    /// The forecast rope length at `t` [m].
    pub fn length_at(&self, t: f64) -> f64 {
        match self.hoist {
            Some(f) => f.length_after(self.lo0, t.clamp(0.0, self.hoist_end)),
            None => self.lo0,
        }
    }

    /// The mode the prediction uses at time `t`.
    pub fn mode_at(&self, t: f64) -> SwayMode {
        self.cell_of_k((t.max(0.0) / self.h) as u64).mode
    }

    /// Whether the forecast hoists (the mode changes along it).
    pub fn hoists(&self) -> bool {
        !self.cells.is_empty()
    }

    /// When the forecast's hoist ends [s] (0 without one).
    pub fn hoist_end(&self) -> f64 {
        self.hoist_end
    }

    /// Half the rate of change of ln(mu w) at `t` [1/s] (0 outside the hoist): how fast
    /// the action's scale changes, by central differences of the cells' modes.
    pub fn half_log_rate(&self, t: f64) -> f64 {
        let n = self.cells.len();
        if n < 2 || t < 0.0 || t >= self.hoist_end {
            return 0.0;
        }
        let c = ((t / self.cell_len()) as usize).min(n - 1);
        let (lo, hi) = (c.saturating_sub(1), (c + 1).min(n - 1));
        let ln = |i: usize| (self.cells[i].mode.modal_mass * self.cells[i].mode.omega).ln();
        0.5 * (ln(hi) - ln(lo)) / ((hi - lo) as f64 * self.cell_len())
    }

    /// The sway phase at `t`: the integral of the forecast's w from 0 [rad].
    pub fn phase_at(&self, t: f64) -> f64 {
        let t = t.max(0.0);
        let hc = self.cell_len();
        let n = self.cells.len();
        let c = (t / hc) as usize;
        match (self.cells.get(c), self.phase.get(c)) {
            (Some(cell), Some(p)) => p + cell.mode.omega * (t - c as f64 * hc),
            _ => {
                let p = self.phase.get(n).copied().unwrap_or(0.0);
                p + self.tail.mode.omega * (t - n as f64 * hc)
            }
        }
    }

    #[inline]
    fn cell_of_k(&self, k: u64) -> &Cell {
        let c = (k / CELL_STEPS) as usize;
        self.cells.get(c).unwrap_or(&self.tail)
    }

    /// Grid index of the first grid point at or after `t`.
    pub fn ceil_k(&self, t: f64) -> u64 {
        (t / self.h).ceil().max(0.0) as u64
    }

    /// Grid index of the last grid point at or before `t`.
    pub fn floor_k(&self, t: f64) -> u64 {
        (t / self.h).floor().max(0.0) as u64
    }

    /// Holds `u` from grid point `s.k` to `k1`, crossing cell boundaries with `remode`.
    #[inline]
    fn advance(&self, s: &mut SimState, u: f64, k1: u64) {
        let n_cells = self.cells.len() as u64;
        while s.k < k1 {
            let c = s.k / CELL_STEPS;
            let (cell, boundary) = if c < n_cells {
                (&self.cells[c as usize], (c + 1) * CELL_STEPS)
            } else {
                (&self.tail, u64::MAX)
            };
            let k_next = k1.min(boundary);
            let m = k_next - s.k;
            if m == 1 {
                let a = s.trolley.step_decayed(u, self.lag, self.h, self.decay_h);
                s.osc.step_rotated(&cell.mode, a, cell.sin_h, cell.cos_h);
            } else if m == 2 {
                let a = s
                    .trolley
                    .step_decayed(u, self.lag, 2.0 * self.h, self.decay_2h);
                s.osc.step_rotated(&cell.mode, a, cell.sin_2h, cell.cos_2h);
            } else if m == CELL_STEPS {
                let dt = self.cell_len();
                let a = s.trolley.step_decayed(u, self.lag, dt, self.decay_c);
                s.osc.step_rotated(&cell.mode, a, cell.sin_c, cell.cos_c);
            } else {
                let dt = m as f64 * self.h;
                let a = s.trolley.step(u, self.lag, dt);
                s.osc.step(&cell.mode, a, dt);
            }
            s.k = k_next;
            if k_next == boundary {
                // Oscillator::remode with the factor computed once (valid modes: mu > 0).
                s.osc.rate *= cell.remode_next;
            }
        }
    }

    /// Runs `plan` from `from` to grid point `k_stop`. With `snapshot = Some(k)`, also
    /// returns the state at grid point k (when k lies in the run).
    pub fn run(
        &self,
        plan: &Plan,
        from: SimState,
        k_stop: u64,
        snapshot: Option<u64>,
    ) -> (SimState, Option<SimState>) {
        let (corners, n) = plan.corners();
        let h = self.h;
        let mut s = from;
        let mut snap = None;
        if snapshot == Some(s.k) {
            snap = Some(s);
        }
        let mut t = s.k as f64 * h;
        let mut f_prev = plan.command_integral(t);
        // The plan's start is a corner too (the lag state there is whatever it is).
        let mut last = 0.0;
        let mut ci = 0;
        // Whether the command is constant over the corner interval `flat_of` (ends at
        // corners[ci]).
        let (mut flat_of, mut flat_here) = (None, false);
        while s.k < k_stop {
            while ci < n && corners[ci] <= t {
                last = corners[ci];
                ci += 1;
            }
            let next = if ci < n { corners[ci] } else { f64::INFINITY };
            let kn = if next.is_finite() {
                self.floor_k(next)
            } else {
                k_stop
            };
            // Steps only over a constant command (not a long ramp) may be long. The
            // command is linear between corners: checked once per corner interval.
            let mut flat = || {
                if flat_of != Some(ci) {
                    flat_here = !next.is_finite()
                        || (plan.command(0.5 * (t + next)) - plan.command(t)).abs() <= 1e-12;
                    flat_of = Some(ci);
                }
                flat_here
            };
            let age = t - last;
            let mut k_end = s.k + 1;
            if age >= self.window {
                if flat() {
                    k_end = kn.min(k_stop).max(s.k + 1);
                }
            } else if age >= self.doubling && kn > s.k + 1 && flat() {
                // The lag's transient decays as e^(-age/lag); the error of a held step
                // grows as its length cubed: steps of 2^i grid steps once
                // age >= i 3 lag ln 2 keep the error per step as at the corner.
                let i = ((age / self.doubling) as u32).min(4);
                k_end = (s.k + (1u64 << i)).min(kn).min(k_stop);
            }
            if let Some(ks) = snapshot {
                if ks > s.k && ks < k_end {
                    k_end = ks;
                }
            }
            let t_end = k_end as f64 * h;
            let f_next = plan.command_integral(t_end);
            let u = (f_next - f_prev) / (t_end - t);
            self.advance(&mut s, u, k_end);
            f_prev = f_next;
            t = t_end;
            if snapshot == Some(s.k) {
                snap = Some(s);
            }
        }
        (s, snap)
    }
}
