//! The planner against its own models (replayed finely, as the controller's reference will
//! run them) and against the nonlinear two-cable model.
//!
//! Here: the replay and check helpers, and the open-loop check on the nonlinear model (the
//! one unit-test file of `control` that drives the simulated crane's drive model); the
//! tests against the planner's own models by subject in `tests/`.

use super::*;
use crate::control::feedforward::drive_model::LaggedTrolley;
use crate::control::modal::Oscillator;
use crate::model::sway_mode;
use crate::model::{CraneParams, FrequencyModel};

/// The paper crane's sway mode at mass `m` [kg] (Eq. 47: frequency, coupling, modal mass).
fn crane_mode(m: f64) -> impl Fn(f64) -> SwayMode {
    let p = CraneParams::default();
    move |lo: f64| sway_mode(&p, FrequencyModel::Elastic, lo, m)
}

fn planner() -> Planner {
    Planner::new(PlannerSettings::default(), PlanLimits::default()).unwrap()
}

fn hoisting(from: f64, to: f64, speed: f64) -> PlanStart {
    PlanStart {
        hoist: Some(HoistForecast::ramp(to, speed)),
        ..PlanStart::at_rest(0.0, from)
    }
}

/// The forecast rope length `t` after `start`.
fn length_at(start: &PlanStart, t: f64) -> f64 {
    match start.hoist {
        Some(h) if h.speed > 0.0 => {
            let dist = h.target - start.rope_length;
            start.rope_length + dist.signum() * h.speed * t.min(dist.abs() / h.speed)
        }
        _ => start.rope_length,
    }
}

/// What a replay of a plan through the models saw.
struct Replay {
    trolley: LaggedTrolley,
    osc: Oscillator,
    mode: SwayMode,
    max_speed: f64,
    max_u: f64,
    max_jerk: f64,
    /// Last time the trolley moved faster than 1 mm/s [s].
    stop_time: f64,
}

impl Replay {
    fn sway(&self) -> f64 {
        self.osc.amplitude(self.mode.omega)
    }
}

/// Replays `plan` from `start` through the models the way the controller's reference runs
/// them: every `dt` the command's mean over the cycle, held, through [`LaggedTrolley`] and
/// the [`Oscillator`] with the mode at the forecast length of that cycle, remode at every
/// change. Until `t_end`.
fn replay_at(
    plan: &Plan,
    start: &PlanStart,
    mode: &dyn Fn(f64) -> SwayMode,
    dt: f64,
    t_end: f64,
) -> Replay {
    let mut tr = start.trolley;
    let mut osc = start.sway;
    let mut m = mode(length_at(start, 0.0));
    let n = (t_end / dt).ceil() as usize;
    let (mut max_speed, mut max_u, mut max_jerk): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut prev_u = plan.command(0.0);
    let mut stop_time = 0.0;
    // The jerk is checked on the exact command at 1 ms whatever the cycle.
    for k in 0..(t_end / 1e-3).ceil() as usize {
        let t = (k + 1) as f64 * 1e-3;
        let uc = plan.command(t);
        max_u = max_u.max(uc.abs());
        max_jerk = max_jerk.max((uc - prev_u).abs() / 1e-3);
        prev_u = uc;
    }
    for k in 0..n {
        let t = k as f64 * dt;
        let next = mode(length_at(start, t + 0.5 * dt));
        osc.remode(&m, &next);
        m = next;
        let a = tr.step(plan.command_mean(t, dt), 0.1, dt);
        osc.step(&m, a, dt);
        max_speed = max_speed.max(tr.v.abs());
        if tr.v.abs() > 1e-3 {
            stop_time = t + dt;
        }
    }
    Replay {
        trolley: tr,
        osc,
        mode: m,
        max_speed,
        max_u,
        max_jerk,
        stop_time,
    }
}

fn replay(plan: &Plan, start: &PlanStart, mode: &dyn Fn(f64) -> SwayMode, t_end: f64) -> Replay {
    replay_at(plan, start, mode, 1e-3, t_end)
}

/// The state `t` into `plan` (replayed at 1 ms), as a new start.
fn state_at(plan: &Plan, start: &PlanStart, mode: &dyn Fn(f64) -> SwayMode, t: f64) -> PlanStart {
    let r = replay(plan, start, mode, t);
    PlanStart {
        trolley: r.trolley,
        command: plan.command(t),
        sway: r.osc,
        rope_length: length_at(start, t),
        hoist: start.hoist,
    }
}

/// Checks a plan through the fine replay: at rest on `target` with no sway, within the
/// limits. Returns the replay.
fn check(plan: &Plan, start: &PlanStart, mode: &dyn Fn(f64) -> SwayMode, target: f64) -> Replay {
    let r = replay(plan, start, mode, plan.duration() + 3.0);
    let l = PlanLimits::default();
    // The brief's bound is 1e-4 rad-equivalent; measured at most 1.1e-5 (a hoisting
    // replan: the plan's mode changes every 0.1 s, the replay's every 1 ms).
    assert!(r.sway() < 3e-5, "end sway {:e} rad", r.sway());
    assert!(
        (r.trolley.x - target).abs() < 1e-3,
        "end at {} for {target}",
        r.trolley.x
    );
    assert!(r.trolley.v.abs() < 1e-6, "still moving at {}", r.trolley.v);
    assert!(r.max_u <= l.max_acceleration + 1e-12, "|u| {}", r.max_u);
    assert!(
        r.max_jerk <= l.max_jerk * (1.0 + 1e-9),
        "jerk {}",
        r.max_jerk
    );
    assert!(r.max_speed <= l.max_speed + 1e-9, "speed {}", r.max_speed);
    r
}

/// Drives the nonlinear two-cable model open loop with `plan` (held at its 10 ms means, a
/// 0.1 s drive lag, RK4 at 1 ms); returns the residual sway max |x - u| from 5 s to 30 s
/// after the plan's command has ended and the drive settled (+1 s) [m], and the final
/// trolley position [m].
fn nonlinear_residual(plan: &Plan, m: f64, start: &PlanStart) -> (f64, f64) {
    use crate::model::{Hoist, NonlinearModel};
    use crate::sim::drive::TrolleyDrive;
    let model = NonlinearModel::new(CraneParams::default(), m).unwrap();
    let mut state = model.equilibrium(0.0, start.rope_length);
    let mut drive = TrolleyDrive::new(0.0, 0.5, 3.5, 0.1);
    let h = 1e-3;
    let stop = plan.duration() + 1.0;
    let n = ((stop + 30.0) / h).round() as usize;
    let mut u = 0.0;
    let mut residual: f64 = 0.0;
    for k in 0..n {
        let t = k as f64 * h;
        if k % 10 == 0 {
            u = plan.command_mean(t, 0.01);
        }
        let (l0, l1) = (length_at(start, t), length_at(start, t + h));
        let seg = drive.step(u, h);
        model.step(
            &mut state,
            seg,
            Hoist {
                length: l0,
                rate: (l1 - l0) / h,
            },
            h,
        );
        if t >= stop + 5.0 {
            residual = residual.max((state.x - drive.position).abs());
        }
    }
    (residual, drive.position)
}

#[test]
fn against_the_nonlinear_model_open_loop() {
    // Open loop, Eq. 47 on the stretched ropes: what is left is the single-mode model's
    // error against the two-cable model (the feedback on the model error removes it).
    // Measured [mm] (20/50/80 t x 15/25/35 m; `print_nonlinear_table`):
    //   20 t: 0.3 2.1 1.5   50 t: 5.5 5.5 2.3   80 t: 8.1 6.2 2.3
    // hoisting 15 -> 35 m at 1 m/s, 50 t: 110 mm; 35 -> 15 m: 100 mm.
    let mut pl = planner();
    let mut worst: f64 = 0.0;
    for m in [20e3, 50e3, 80e3] {
        for lo in [15.0, 25.0, 35.0] {
            let mode = crane_mode(m);
            let start = PlanStart::at_rest(0.0, lo);
            let plan = pl.plan(&start, 40.0, &mode).unwrap();
            let (r, x) = nonlinear_residual(&plan, m, &start);
            assert!((x - 40.0).abs() < 2e-3, "{m} {lo}: {x}");
            worst = worst.max(r);
        }
    }
    assert!(worst < 0.012, "worst residual {worst} m");
    let mode = crane_mode(50e3);
    for (from, to) in [(15.0, 35.0), (35.0, 15.0)] {
        let start = hoisting(from, to, 1.0);
        let plan = pl.plan(&start, 40.0, &mode).unwrap();
        let (r, x) = nonlinear_residual(&plan, 50e3, &start);
        assert!(
            (x - 40.0).abs() < 2e-3 && r < 0.2,
            "{from} -> {to}: {r} m, at {x}"
        );
    }
}

#[test]
#[ignore = "prints the nonlinear-plant table: cargo test --lib planner -- --ignored --nocapture"]
fn print_nonlinear_table() {
    let p = CraneParams::default();
    let mut pl = planner();
    for model in [FrequencyModel::Elastic, FrequencyModel::ElasticUnstretched] {
        println!("{model:?}: residual sway 5..30 s after the stop [mm] (15 / 25 / 35 m)");
        let mode_of = |m: f64| move |lo: f64| sway_mode(&p, model, lo, m);
        for m in [20e3, 50e3, 80e3] {
            let mut row = format!("{:>3} t:", m / 1e3);
            for lo in [15.0, 25.0, 35.0] {
                let mode = mode_of(m);
                let start = PlanStart::at_rest(0.0, lo);
                let plan = pl.plan(&start, 40.0, &mode).unwrap();
                let (r, _) = nonlinear_residual(&plan, m, &start);
                row += &format!(" {:6.1}", r * 1e3);
            }
            println!("{row}");
        }
        for (from, to) in [(15.0, 35.0), (35.0, 15.0)] {
            let mode = mode_of(50e3);
            let start = hoisting(from, to, 1.0);
            let plan = pl.plan(&start, 40.0, &mode).unwrap();
            let (r, _) = nonlinear_residual(&plan, 50e3, &start);
            println!("50 t, hoisting {from} -> {to} m at 1 m/s: {:.1}", r * 1e3);
        }
    }
}

mod frequency_robust;
mod inputs;
mod moves;
mod replan;
mod stops;
