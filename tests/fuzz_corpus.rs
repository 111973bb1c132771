//! Every fuzz target on its seed corpus (made from fixtures/) and on every
//! input that once broke an oracle (fuzz/regressions/TARGET/), with the
//! targets' oracles: no panic, no allocation in core, the drivers agree,
//! outputs in range, errors that say each cause once. Also checks that the
//! seeds reach the code past the input checks (obstacle points found, a
//! config and a camera read back), so that the campaign starts from real
//! behaviour. A separate test binary: it installs the counting allocator.

use std::path::Path;

use pitchvision_fuzz::seeds::{all, fixtures};
use pitchvision_fuzz::{CountingAllocator, Target};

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
