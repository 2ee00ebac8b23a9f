//! (owned by the placement work; placeholder)
