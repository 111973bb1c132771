//! The fuzzing campaign's tool, without AFL:
//!
//! - `fuzz-tool seeds OUT`: writes each target's seed corpus, made from
//!   `fixtures/`, to `OUT/TARGET/` (`make fuzz` runs it first);
//! - `fuzz-tool check TARGET FILE…`: runs the target on each file and
//!   prints the oracle each one breaks (a crash AFL saved, say); exits 1
//!   if any does.

use pitchvision_fuzz::{CountingAllocator, Target};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("seeds") if args.len() == 2 => {
            let fixtures = pitchvision_fuzz::seeds::fixtures();
            for (target, count) in pitchvision_fuzz::seeds::write(&fixtures, args[1].as_ref())? {
                println!("{}: {count} seeds", target.name());
            }
            Ok(())
        }
        Some("check") if args.len() >= 2 => {
            let target = Target::from_name(&args[1])
                .ok_or_else(|| anyhow::anyhow!("no target {:?}", args[1]))?;
            let mut failed = 0;
            for file in &args[2..] {
                let bytes = std::fs::read(file)?;
                let outcome = std::panic::catch_unwind(|| target.run(&bytes));
                match outcome {
                    Ok(Ok(())) => println!("{file}: ok"),
                    Ok(Err(violation)) => {
                        failed += 1;
                        println!("{file}: {violation}");
                    }
                    Err(_) => {
                        failed += 1;
                        println!("{file}: panicked (above)");
                    }
                }
            }
            if failed > 0 {
                std::process::exit(1);
            }
            Ok(())
        }
        _ => anyhow::bail!("usage: fuzz-tool seeds OUT | fuzz-tool check TARGET FILE..."),
    }
}
