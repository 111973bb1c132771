//! Test support: property tests that count the cases which reached the code
//! under test, so a test whose inputs are nearly always refused early fails
//! instead of passing while testing nothing.

use core::cell::Cell;

use proptest::strategy::Strategy;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

/// Runs `case` on `cases` inputs drawn from `strategy` (shrinking on
/// failure, as `proptest!` does); `case` returns whether the input got
/// through to what the test checks. Panics unless at least `min_through` did,
/// and returns how many.
pub fn run_counting<S: Strategy>(
    cases: u32,
    min_through: u32,
    strategy: S,
    case: impl Fn(S::Value) -> Result<bool, TestCaseError>,
) -> u32 {
    let through = Cell::new(0u32);
    let mut runner = TestRunner::new(Config::with_cases(cases));
    let result = runner.run(&strategy, |value| {
        if case(value)? {
            through.set(through.get() + 1);
        }
        Ok(())
    });
    if let Err(error) = result {
        panic!("{error}");
    }
    let through = through.get();
    assert!(
        through >= min_through,
        "only {through} of {cases} cases reached the code under test (at least {min_through} must)"
    );
    through
}
