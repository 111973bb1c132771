//! Every fuzz target on its seed corpus (made from fixtures/) and on every
//! input that once broke an oracle (fuzz/regressions/TARGET/), with the
//! targets' oracles: no panic, no allocation in core, the drivers agree,
//! outputs in range, errors that say each cause once. Also checks that the
//! seeds reach the code past the input checks (obstacle points found, a
//! config and a camera read back), so that the campaign starts from real
//! behaviour. A separate test binary: it installs the counting allocator.

use std::path::Path;

use pitchvision_fuzz::seeds::{all, fixtures};
use pitchvision_fuzz::targets::obstacles::points_found;
use pitchvision_fuzz::targets::scale_map::computed;
use pitchvision_fuzz::{CountingAllocator, Target};
use pitchvision_host::camera_info::CameraInfo;
use pitchvision_host::obstacle_config::parse_detector_config;
use pitchvision_host::run::udp_pose::parse_packet;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

#[test]
fn every_seed_passes_every_oracle() {
    let seeds = all(&fixtures()).unwrap();
    for target in Target::ALL {
        let mine: Vec<_> = seeds.iter().filter(|s| s.target == target).collect();
        assert!(!mine.is_empty(), "{}: no seeds", target.name());
        for seed in mine {
            if let Err(violation) = target.run(&seed.bytes) {
                panic!("{}/{}: {violation}", target.name(), seed.name);
            }
        }
    }
}

#[test]
fn the_seeds_reach_the_end_of_each_pipeline() {
    let seeds = all(&fixtures()).unwrap();
    let of = |target| seeds.iter().filter(move |s| s.target == target);
    // Every obstacle seed runs the whole pipeline, and most find points.
    let points: Vec<usize> = of(Target::Obstacles)
        .map(|s| points_found(&s.bytes).unwrap_or_else(|| panic!("{}: refused", s.name)))
        .collect();
    let with_points = points.iter().filter(|&&n| n > 0).count();
    assert!(
        with_points * 2 > points.len(),
        "points per seed: {points:?}"
    );
    for seed in of(Target::ScaleMap) {
        assert_eq!(computed(&seed.bytes), Ok(true), "{}", seed.name);
    }
    for seed in of(Target::Config) {
        parse_detector_config(std::str::from_utf8(&seed.bytes).unwrap()).unwrap();
    }
    for seed in of(Target::CameraInfo) {
        let text = std::str::from_utf8(&seed.bytes).unwrap();
        CameraInfo::from_yaml(text)
            .and_then(|c| c.to_model())
            .unwrap();
    }
    for seed in of(Target::PosePacket) {
        parse_packet(&seed.bytes).unwrap();
    }
}

#[test]
fn every_regression_input_passes_every_oracle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    let mut count = 0;
    for target in Target::ALL {
        let Ok(entries) = std::fs::read_dir(root.join(target.name())) else {
            continue;
        };
        for entry in entries {
            let path = entry.unwrap().path();
            let bytes = std::fs::read(&path).unwrap();
            if let Err(violation) = target.run(&bytes) {
                panic!("{}: {violation}", path.display());
            }
            count += 1;
        }
    }
    println!("{count} regression inputs");
}
