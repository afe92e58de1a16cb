use super::*;
use crate::control::frequency::sway_mode;
use crate::control::settings::EffectiveLength;
use crate::model::{CraneParams, FrequencyModel};

/// The paper crane's sway mode at mass `m` [kg] (Eq. 47: frequency, coupling, modal mass).
fn crane_mode(m: f64) -> impl Fn(f64) -> ModeParams {
    let p = CraneParams::default();
    move |lo: f64| sway_mode(&p, FrequencyModel::Elastic, EffectiveLength::Modal, lo, m).params()
}

fn planner() -> Planner {
    Planner::new(PlannerSettings::default(), PlanLimits::default()).unwrap()
}

/// Replays `plan` at 1 ms through the models (command held at its 1 ms mean, the mode
/// re-evaluated every ms on the forecast, remode at each change) until `t_end`.
/// Returns (trolley, sway, mode at the end, max |v|, max |u|, max |du/dt|).
struct Replay {
    trolley: LaggedTrolley,
    osc: Oscillator,
    mode: ModeParams,
    max_speed: f64,
    max_u: f64,
    max_jerk: f64,
    stop_time: f64,
}

fn replay(
    plan: &Plan,
    start: &PlanStart,
    mode: &dyn Fn(f64) -> ModeParams,
    lag: f64,
    t_end: f64,
) -> Replay {
    let dt = 1e-3;
    let mut tr = start.trolley;
    let mut osc = start.sway;
    let length = |t: f64| match start.hoist {
        Some(h) if h.speed > 0.0 => {
            let dist = h.target - start.rope_length;
            let dur = dist.abs() / h.speed;
            start.rope_length + dist.signum() * h.speed * t.min(dur)
        }
        _ => start.rope_length,
    };
    let mut m = mode(length(0.5 * dt));
    let n = (t_end / dt).ceil() as usize;
    let (mut max_speed, mut max_u, mut max_jerk): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut prev_u = plan.command(0.0);
    let mut stop_time = 0.0;
    for k in 0..n {
        let t = k as f64 * dt;
        let u = plan.command_mean(t, dt);
        let a = tr.step(u, lag, dt);
        osc.step(&m, a, dt);
        let next = mode(length(t + 1.5 * dt));
        osc.remode(&m, &next);
        m = next;
        max_speed = max_speed.max(tr.v.abs());
        let uc = plan.command(t + dt);
        max_u = max_u.max(uc.abs());
        max_jerk = max_jerk.max((uc - prev_u).abs() / dt);
        prev_u = uc;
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

#[test]
fn probe_basic() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let start = PlanStart::at_rest(0.0, 25.0);
    let plan = pl.plan(&start, 40.0, &mode).unwrap();
    println!("{plan:#?}");
    let r = replay(&plan, &start, &mode, 0.1, plan.duration() + 5.0);
    println!(
        "x {} v {} sway {:e} stop {} maxv {} maxu {} maxj {}",
        r.trolley.x,
        r.trolley.v,
        r.osc.amplitude(r.mode.omega),
        r.stop_time,
        r.max_speed,
        r.max_u,
        r.max_jerk
    );
}

fn state_at(plan: &Plan, start: &PlanStart, mode: &dyn Fn(f64) -> ModeParams, t: f64) -> PlanStart {
    let r = replay(plan, start, mode, 0.1, t);
    let lo = match start.hoist {
        Some(h) if h.speed > 0.0 => {
            let dist = h.target - start.rope_length;
            start.rope_length + dist.signum() * h.speed * t.min(dist.abs() / h.speed)
        }
        _ => start.rope_length,
    };
    PlanStart {
        trolley: r.trolley,
        command: plan.command(t),
        sway: r.osc,
        rope_length: lo,
        hoist: start.hoist,
    }
}

fn report(name: &str, pl: &mut Planner, start: &PlanStart, target: f64, mode: &dyn Fn(f64) -> ModeParams) {
    let t0 = std::time::Instant::now();
    let res = pl.plan(start, target, mode);
    let el = t0.elapsed();
    match res {
        Ok(plan) => {
            let r = replay(&plan, start, mode, 0.1, plan.duration() + 5.0);
            println!(
                "{name}: ok it {} V {:.3} dur {:.2} x {:.5} sway {:.2e} stop {:.2} maxv {:.3} maxu {:.3} maxj {:.3} [{:?}]",
                plan.iterations(), plan.cruise_speed(), plan.duration(), r.trolley.x - target,
                r.osc.amplitude(r.mode.omega), r.stop_time, r.max_speed, r.max_u, r.max_jerk, el
            );
        }
        Err(e) => println!("{name}: ERR {e} [{el:?}]"),
    }
}

#[test]
fn probe_scenarios() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let rest = PlanStart::at_rest(0.0, 25.0);
    report("rest 40", &mut pl, &rest, 40.0, &mode);
    report("rest -40", &mut pl, &rest, -40.0, &mode);
    for d in [0.01, 0.1, 0.5, 2.0, 5.0, 10.0, 20.0] {
        report(&format!("rest {d}"), &mut pl, &rest, d, &mode);
    }
    let hoist = PlanStart { hoist: Some(HoistForecast { target: 35.0, speed: 1.0 }), ..PlanStart::at_rest(0.0, 15.0) };
    report("hoist 15-35", &mut pl, &hoist, 40.0, &mode);
    let raise = PlanStart { hoist: Some(HoistForecast { target: 15.0, speed: 1.0 }), ..PlanStart::at_rest(0.0, 35.0) };
    report("hoist 35-15", &mut pl, &raise, 40.0, &mode);
    let sway = PlanStart { sway: Oscillator { phi: 0.02, rate: 0.0 }, ..rest };
    report("sway 0.02", &mut pl, &sway, 40.0, &mode);
    let sway = PlanStart { sway: Oscillator { phi: 0.0, rate: 0.02 }, ..rest };
    report("sway rate 0.02", &mut pl, &sway, 40.0, &mode);
    let base = pl.plan(&rest, 40.0, &mode).unwrap();
    for t in [1.0, 2.5, 4.0, 6.0, 8.0, 10.0, 14.0, 16.0, 19.0] {
        let s = state_at(&base, &rest, &mode, t);
        for tgt in [40.0, 30.0, 50.0, 20.0, 0.0, -10.0] {
            report(&format!("replan t {t} x {:.1} v {:.2} -> {tgt}", s.trolley.x, s.trolley.v), &mut pl, &s, tgt, &mode);
        }
    }
    let hb = pl.plan(&hoist, 40.0, &mode).unwrap();
    for t in [3.0, 8.0, 12.0] {
        let s = state_at(&hb, &hoist, &mode, t);
        for tgt in [40.0, 30.0, 10.0] {
            report(&format!("hoist replan t {t} x {:.1} v {:.2} -> {tgt}", s.trolley.x, s.trolley.v), &mut pl, &s, tgt, &mode);
        }
    }
}

#[test]
fn probe_cells() {
    let mode = crane_mode(50e3);
    for hc in [0.1, 0.05, 0.025, 0.01, 0.001] {
        let n = (17.0f64 / hc).round() as usize;
        let mut o = Oscillator { phi: 0.05, rate: 0.0 };
        let mut m = mode(18.0 + 0.5 * hc);
        for c in 0..n {
            o.step(&m, 0.0, hc);
            let next = mode(18.0 + (c as f64 + 1.5) * hc);
            o.remode(&m, &next);
            m = next;
        }
        println!("hc {hc}: phi {:.9} rate {:.9}", o.phi, o.rate);
    }
}


#[test]
fn probe_debug() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let rest = PlanStart::at_rest(0.0, 25.0);
    let base = pl.plan(&rest, 40.0, &mode).unwrap();
    for (t, target) in [(13.0, 0.0)] {
        let s = state_at(&base, &rest, &mode, t);
        pl.grid.build(s.rope_length, None, &mode).unwrap();
        let b = pl.base(&s);
        println!("== t {t} -> {target}: x {} v_eff {} sway {:?}", s.trolley.x, b.v_eff, s.sway);
        let fit = pl.a_ff() * (pl.grid.min_period - 2.0 * pl.ramp() - 2.0 * PULSE_GAP);
        let vm = 3.0f64.min(fit);
        let range = ((-vm).max(b.v_eff - fit), vm.min(b.v_eff + fit));
        let r = pl.residue(&b.release, b.state, b.t_r + 0.5 * pl.half_period(b.t_r));
        let (m, _) = pl.nominal(&s, &b, b.v_eff);
        let so = pl.full_stop(&s, &b, target, m, &b.release, b.state);
        println!("stop only: {so:?} end {:?}", so.map(|m| pl.end_d(&b, &m)));
        let bp = pl.by_position(&s, &b, &r, target, range);
        println!("by_position: {bp:?} end {:?}", bp.map(|m| pl.end_d(&b, &m)));
        let bs = pl.by_scan(&s, &b, &r, target, range);
        println!("by_scan: {bs:?} end {:?}", bs.map(|m| pl.end_d(&b, &m)));
        for i in 0..=12 {
            let v = range.0 + (range.1 - range.0) * i as f64 / 12.0;
            let q = pl.quick(&s, &b, &r, target, v);
            println!("  v {v:.3}: {:?}", q.map(|(m, ok)| (ok, pl.end_d(&b, &m), m.s1, m.t2)));
        }
    }
}

/// Drives the nonlinear two-cable model open loop with `plan` (held at its 10 ms means, a
/// 0.1 s drive lag, RK4 at 1 ms) and returns (residual sway 5..30 s after the stop [m],
/// final position [m], stop time [s]).
fn nonlinear_residual(plan: &Plan, m: f64, lo: f64, hoist: Option<(f64, f64)>) -> (f64, f64, f64) {
    use crate::model::{Hoist, NonlinearModel};
    use crate::sim::drive::TrolleyDrive;
    let model = NonlinearModel::new(CraneParams::default(), m).unwrap();
    let mut state = model.equilibrium(0.0, lo);
    let mut drive = TrolleyDrive::new(0.0, 0.5, 3.5, 0.1);
    let h = 1e-3;
    let stop = plan.duration() + 1.0;
    let n = ((stop + 30.0) / h).round() as usize;
    let mut u = 0.0;
    let mut residual: f64 = 0.0;
    let mut length = lo;
    for k in 0..n {
        let t = k as f64 * h;
        if k % 10 == 0 {
            u = plan.command_mean(t, 0.01);
        }
        let rate = match hoist {
            Some((target, speed)) if (target - length).abs() > 1e-9 => {
                let r = speed * (target - length).signum();
                if ((target - length) / r) < h { (target - length) / h } else { r }
            }
            _ => 0.0,
        };
        let seg = drive.step(u, h);
        model.step(&mut state, seg, Hoist { length, rate }, h);
        length += rate * h;
        if t >= stop + 5.0 {
            residual = residual.max((state.x - drive.position).abs());
        }
    }
    (residual, drive.position, stop)
}

#[test]
fn probe_nonlinear() {
    let mut pl = planner();
    for m in [20e3, 50e3, 80e3] {
        for lo in [15.0, 25.0, 35.0] {
            let mode = crane_mode(m);
            let plan = pl.plan(&PlanStart::at_rest(0.0, lo), 40.0, &mode).unwrap();
            let (r, x, stop) = nonlinear_residual(&plan, m, lo, None);
            println!("{} t {} m: residual {:.1} mm, x {:.4}, stop {:.2}, T {:.2}", m / 1e3, lo, r * 1e3, x, stop, mode(lo).period());
        }
    }
    for (m, a, bb) in [(50e3, 15.0, 35.0), (50e3, 35.0, 15.0), (80e3, 15.0, 35.0)] {
        let mode = crane_mode(m);
        let start = PlanStart { hoist: Some(HoistForecast { target: bb, speed: 1.0 }), ..PlanStart::at_rest(0.0, a) };
        let plan = pl.plan(&start, 40.0, &mode).unwrap();
        let (r, x, _) = nonlinear_residual(&plan, m, a, Some((bb, 1.0)));
        println!("{} t hoist {a}->{bb}: residual {:.1} mm, x {:.4}", m / 1e3, r * 1e3, x);
    }
}

#[test]
fn probe_debug3() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let hoist = PlanStart { hoist: Some(HoistForecast { target: 35.0, speed: 1.0 }), ..PlanStart::at_rest(0.0, 15.0) };
    let hb = pl.plan(&hoist, 40.0, &mode).unwrap();
    let s = state_at(&hb, &hoist, &mode, 3.0);
    let target = 10.0;
    pl.grid.build(s.rope_length, s.hoist.map(|h| (h.target, h.speed)), &mode).unwrap();
    let b = pl.base(&s);
    let fit = pl.a_ff() * (pl.grid.min_period - 2.0 * pl.ramp() - 2.0 * PULSE_GAP);
    let vm = 3.0f64.min(fit);
    let range = ((-vm).max(b.v_eff - fit), vm.min(b.v_eff + fit));
    let r = pl.residue(&b.release, b.state, b.t_r + 0.5 * pl.half_period(b.t_r));
    let (m, _) = pl.nominal(&s, &b, b.v_eff);
    let so = pl.full_stop(&s, &b, target, m, &b.release, b.state);
    println!("stop only: {so:?}");
    if let Some(m) = so { println!("  refine {:?}", pl.refine(&s, &b, target, m).map(|p| p.duration())); }
    let bp = pl.by_position(&s, &b, &r, target, range);
    println!("by_position: {bp:?}");
    if let Some(m) = bp { println!("  refine {:?}", pl.refine(&s, &b, target, m).map(|p| p.duration())); }
    let bs = pl.by_scan(&s, &b, &r, target, range);
    println!("by_scan: {bs:?}");
    if let Some(m) = bs { println!("  refine {:?}", pl.refine(&s, &b, target, m).map(|p| p.duration())); }
}

#[test]
fn probe_debug4() {
    let mut pl = planner();
    let mode = crane_mode(50e3);
    let hoist = PlanStart { hoist: Some(HoistForecast { target: 35.0, speed: 1.0 }), ..PlanStart::at_rest(0.0, 15.0) };
    let hb = pl.plan(&hoist, 40.0, &mode).unwrap();
    let s = state_at(&hb, &hoist, &mode, 3.0);
    let target = 10.0;
    pl.grid.build(s.rope_length, s.hoist.map(|h| (h.target, h.speed)), &mode).unwrap();
    let b = pl.base(&s);
    let (m0, _) = pl.nominal(&s, &b, b.v_eff);
    let from4 = pl.snapshot(&b, &m0, &b.release);
    println!("from4 k {}", from4.k);
    for (name, from) in [("base", b.state), ("snap", from4)] {
        let mut m = m0;
        let end_a = pl.end_a(&b, &m);
        for it in 0..4 {
            let t2 = pl.t2_for(&s, &b.release, &m, target);
            m.t2 = t2.max(end_a);
            let t_mid = m.t2 + 0.5 * pl.half_period(m.t2) + 0.25 * m.pd;
            let r = pl.residue(&b.release, from, t_mid);
            let p = pl.shape(m.sd, m.pd, r.omega, false).solve(r.y, r.t0, m.t2, false);
            println!("{name} it {it}: t2 {t2} y {} t0 {} pair {p:?}", r.y, r.t0);
            if let Some(p) = p { m.p3 = p.p1; m.d2 = p.d; }
        }
    }
}

#[test]
fn probe_replan_stats() {
    let mut pl = planner();
    for (m, lo, hoist) in [(50e3, 25.0, None), (20e3, 15.0, None), (80e3, 35.0, None), (50e3, 15.0, Some(HoistForecast { target: 35.0, speed: 1.0 })), (50e3, 35.0, Some(HoistForecast { target: 15.0, speed: 1.0 }))] {
        let mode = crane_mode(m);
        let start = PlanStart { hoist, ..PlanStart::at_rest(0.0, lo) };
        let base = pl.plan(&start, 40.0, &mode).unwrap();
        let (mut n, mut fail, mut worst_sway, mut worst_x): (usize, usize, f64, f64) = (0, 0, 0.0, 0.0);
        let mut times = vec![];
        let mut its = vec![];
        let mut fails = vec![];
        let mut t = 0.5;
        while t < base.duration() {
            let s = state_at(&base, &start, &mode, t);
            for tgt in [-10.0, 0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0] {
                n += 1;
                let t0 = std::time::Instant::now();
                let res = pl.plan(&s, tgt, &mode);
                times.push(t0.elapsed().as_secs_f64() * 1e6);
                if *times.last().unwrap() > 1000.0 {
                    println!("   slow: t {t} -> {tgt}: {:.0} us {:?}", times.last().unwrap(), res.as_ref().map(|p| (p.duration(), p.cruise_speed(), p.iterations())));
                }
                match res {
                    Ok(p) => {
                        its.push(p.iterations());
                        let r = replay(&p, &s, &mode, 0.1, p.duration() + 3.0);
                        worst_sway = worst_sway.max(r.osc.amplitude(r.mode.omega));
                        worst_x = worst_x.max((r.trolley.x - tgt).abs());
                        assert!(r.max_u <= 0.5 + 1e-9 && r.max_jerk <= 4.0 + 1e-6 && r.max_speed <= 3.0 + 1e-6, "limits {t} {tgt}");
                    }
                    Err(_) => { fail += 1; fails.push((t, tgt)); }
                }
            }
            t += 0.5;
        }
        times.sort_by(f64::total_cmp);
        its.sort();
        println!("{} t {lo} m hoist {:?}: {n} replans, {fail} failed, time median {:.0} us p90 {:.0} max {:.0}, iterations median {} max {}, worst sway {:.1e} worst x {:.1e}",
            m / 1e3, hoist.map(|h| h.target), times[n / 2], times[n * 9 / 10], times[n - 1], its[its.len() / 2], its[its.len() - 1], worst_sway, worst_x);
        println!("   failed: {fails:?}");
    }
}
