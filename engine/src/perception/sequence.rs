//! Recorded sequences: see issue 3.
