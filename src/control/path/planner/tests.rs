use super::*;

fn planner() -> PathPlanner {
    PathPlanner::new(
        PathSettings::default(),
        &ControllerSettings::default(),
        CraneParams::default(),
    )
    .unwrap()
}

/// A ship's hold: quay floor at 40 m of rope from x = -20 to 0, a hatch coaming, and
/// the hold; a stack allowing 16 m in the middle of the way.
fn profile(stack: f64) -> Profile {
    let bins: Vec<f64> = (0..64)
        .map(|i| {
            let x = -20.0 + 1.5 * (i as f64 + 0.5);
            if (18.0..24.0).contains(&x) {
                stack
            } else {
                36.0
            }
        })
        .collect();
    Profile::new(-20.0, 1.5, bins).unwrap()
}

#[test]
fn an_overlapped_path_beats_the_sequential_one_and_stays_clear() {
    let mut p = planner();
    let prof = profile(16.0);
    let req = PathRequest {
        start: 0.0,
        start_length: 34.0,
        target: 40.0,
        target_length: 34.0,
        mass: 40_000.0,
        sway_sensor: true,
    };
    let over = p.plan(&req, &prof, Schedule::Overlapped).unwrap();
    let seq = p.plan(&req, &prof, Schedule::Sequential).unwrap();
    let rigid = p.rigid_limit(&req, &prof).unwrap();
    eprintln!(
        "overlapped {:.2} s (release {:.2}, lowering {:.2}, clear {:.2} m, margin {:.3}), sequential {:.2} s, rigid {:.2} s",
        over.duration, over.release, over.lowering, over.clear_length, over.least_margin, seq.duration, rigid
    );
    assert!(over.least_margin >= 0.0);
    assert!(
        over.duration <= 0.8 * seq.duration,
        "{} vs {}",
        over.duration,
        seq.duration
    );
    assert!(rigid <= over.duration);
    assert!(over.clear_length < 16.0);
    assert!((over.hoist.end_length() - 34.0).abs() < 1e-9);
}

#[test]
fn a_profile_the_rope_cannot_clear_is_refused() {
    let mut p = planner();
    let req = PathRequest {
        start: 0.0,
        start_length: 34.0,
        target: 40.0,
        target_length: 34.0,
        mass: 40_000.0,
        sway_sensor: true,
    };
    match p.plan(&req, &profile(2.0), Schedule::Overlapped) {
        Err(PathRefusal::NotClearable { .. }) => {}
        other => panic!("{other:?}"),
    }
    let mut bins = profile(16.0).bins().to_vec();
    bins[30] = f64::NAN;
    let missing = Profile::new(-20.0, 1.5, bins).unwrap();
    assert!(matches!(
        p.plan(&req, &missing, Schedule::Overlapped),
        Err(PathRefusal::Profile(ProfileError::MissingBin {
            bin: 30,
            ..
        }))
    ));
    let deep = PathRequest {
        target_length: 37.0,
        ..req
    };
    assert!(matches!(
        p.plan(&deep, &profile(16.0), Schedule::Overlapped),
        Err(PathRefusal::TargetBelowProfile { .. })
    ));
}
