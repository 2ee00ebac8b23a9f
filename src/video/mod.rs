//! The E-Lumination video processor: clips to light tracks.
