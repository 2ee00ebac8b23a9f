//! Helpers shared by the unit tests.
//!
//! The random generator is the integration suite's own, included from its support module so
//! that the unit tests and the integration tests share one copy: `tests/suite/support/rng.rs`
//! depends on nothing, so it compiles in either crate.

// Written for the integration suite, where its items are public.
#[allow(unreachable_pub)]
#[path = "../tests/suite/support/rng.rs"]
mod rng;

pub(crate) use rng::Rng;
