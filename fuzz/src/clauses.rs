//! The rule "an error says each cause once": the message as the CLI prints
//! it (`{:#}`, the chain joined by ": ") has no clause twice.

use crate::Violation;

/// Fails where a clause of `error`'s chain appears twice.
pub fn said_once(error: &anyhow::Error) -> Result<(), Violation> {
    let message = format!("{error:#}");
    let clauses: Vec<&str> = message.split(": ").collect();
    for (i, clause) in clauses.iter().enumerate() {
        if clauses[i + 1..].contains(clause) {
            return Err(Violation(format!("{clause:?} repeats in {message:?}")));
        }
    }
    Ok(())
}
