//! (owned by the scene-and-formats work; placeholder)
