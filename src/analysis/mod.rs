//! Stage 1-9 of the E-Lumination input analyser (stills).
