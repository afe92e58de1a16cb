use antisway::control::estimator::{ObserverGains, SwayObserver};
use antisway::control::frequency::sway_mode;
use antisway::control::EffectiveLength;
use antisway::model::{CraneParams, FrequencyModel, Hoist, NonlinearModel, Trolley};
fn main() {
    let (lo, m) = (15.0, 80e3);
    let p = CraneParams::default();
    let plant = NonlinearModel::new(p, m).unwrap();
    let mut s = plant.equilibrium(0.0, lo);
    let mode = sway_mode(&p, FrequencyModel::Elastic, EffectiveLength::Modal, lo, m);
    println!("{mode:?} pend b {}", mode.omega * mode.omega / 9.81);
    let mut obs = SwayObserver::default();
    obs.start(0.0, 0.0, mode.coupling);
    let mut tr = Trolley::at_rest(0.0);
    for k in 0..4000 {
        let t = k as f64 * 0.01;
        let a = if t < 6.0 {
            0.5
        } else if t < 12.0 {
            0.0
        } else if t < 18.0 {
            -0.5
        } else {
            0.0
        };
        tr.acceleration = a;
        for _ in 0..10 {
            plant.step(&mut s, tr, Hoist::fixed(lo), 1e-3);
            tr = tr.advanced(1e-3);
        }
        let truth = plant.sway_angle(&s, tr.position);
        obs.update(
            tr.velocity,
            mode.omega,
            mode.coupling,
            0.01,
            None,
            ObserverGains {
                bandwidth_ratio: 3.0,
                damping: 0.7,
            },
        );
        if k % 50 == 0 {
            println!(
                "{t:6.2} truth {truth:8.5} est {:8.5} err {:8.5} theta {:8.5}",
                obs.angle(),
                truth - obs.angle(),
                s.theta
            );
        }
    }
}
