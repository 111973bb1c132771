//! Helpers shared by the integration tests, benches and examples.
