//! The lab: where the simulated world and the show meet.
//!
//! The simulator (`crate::sim`) stands in for the camera's world and the
//! figure and knows nothing of shows; the engine knows nothing of the
//! simulator. The sessions that run the engine's stages, or a whole show,
//! in the simulated world are here, each a setup, a `run` and a typed
//! report that the command line prints:
//!
//! - [`rig`]: a simulated run assembled from the engine's parts (the world
//!   on its thread, the camera, the perception stage, the figure output);
//! - [`experiments`]: the measurements behind docs/BENCHMARKS.md, and
//!   [`report`], the scoring they share; [`observe`]: throws seen through
//!   the simulated camera, measurement by measurement;
//! - [`soak`]: hours of a show with faults and reloads;
//! - [`calibrate`]: the IK's calibration session;
//! - [`scenario`]: the `skyshow test` runner (timed events and expected
//!   states against a show, without the figure).
//!
//! Only the lab and the command line name both `crate::sim` and
//! `crate::show` (tests/architecture.rs).

pub mod calibrate;
pub mod experiments;
pub mod observe;
pub mod report;
pub mod rig;
pub mod scenario;
pub mod soak;
