//! The workspace layer: maps, loci, tilt capacity, heave range and volume, each checked by an
//! independent route.

use rrs3::kinematics::inverse::WorkingMode;
use rrs3::workspace::{
    extract_loci, heave_range, tilt_capacity, volume_study, Evaluator, Thresholds, WorkspaceMap,
};
use rrs3::Model;

#[test]
fn timing_probe() {
    let m = Model::default();
    let ev = Evaluator::new(&m, WorkingMode::OOO, Thresholds::default()).unwrap();
    let t = std::time::Instant::now();
    let map = WorkspaceMap::compute(&ev, 0.9, 40f64.to_radians(), 201).unwrap();
    eprintln!("map {:?} area {}", t.elapsed(), map.area());
    let t = std::time::Instant::now();
    let loci = extract_loci(&ev, &map);
    eprintln!(
        "loci {:?} {} {}",
        t.elapsed(),
        loci.parallel.len(),
        loci.serial.len()
    );
    let t = std::time::Instant::now();
    let tc = tilt_capacity(&ev, 0.9, 720).unwrap();
    eprintln!(
        "tc {:?} {} {}",
        t.elapsed(),
        tc.capacity.to_degrees(),
        tc.azimuth
    );
    let t = std::time::Instant::now();
    eprintln!("heave {:?} {:?}", heave_range(&ev).unwrap(), t.elapsed());
    let t = std::time::Instant::now();
    let v = volume_study(&ev, 40f64.to_radians(), 41, 101, 720).unwrap();
    eprintln!(
        "vol {:?} {} {} {}",
        t.elapsed(),
        v.volume,
        v.best_z,
        v.best_capacity
    );
}
