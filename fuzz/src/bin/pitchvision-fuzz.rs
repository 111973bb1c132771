//! The fuzzing binary: `pitchvision-fuzz TARGET` runs the target on AFL's
//! inputs (persistent mode) and aborts on a panic or a failed oracle, which
//! AFL records as a crash. Built by `cargo afl build --features afl`
//! (`make fuzz`).

use pitchvision_fuzz::{CountingAllocator, Target};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() {
    let name = std::env::args().nth(1).unwrap_or_default();
    let Some(target) = Target::from_name(&name) else {
        let names: Vec<&str> = Target::ALL.iter().map(|t| t.name()).collect();
        eprintln!(
            "usage: pitchvision-fuzz TARGET, one of {}",
            names.join(", ")
        );
        std::process::exit(2);
    };
    afl::fuzz!(|data: &[u8]| {
        if let Err(violation) = target.run(data) {
            panic!("{}: {violation}", target.name());
        }
    });
}
