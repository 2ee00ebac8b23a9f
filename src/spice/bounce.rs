//! (owned by the fuzzy-engine work; placeholder)
