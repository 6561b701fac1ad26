//! The built-in simulator: the stand-in for the camera's world and the figure.
//!
//! Everything the engine would meet in the theatre, simulated from
//! documented figures (docs/SIMULATION.md): the balls' flight ([`ball`]),
//! the guest who throws them ([`guest`], [`thrower`]), the hydraulic figure
//! ([`hydraulics`]) and its hand ([`hand`]), all stepped together at 1 kHz by
//! [`world::World`], in one of the rooms of [`scenes`] (furniture, objects,
//! people walking through) that the simulated [`camera`] films. The engine
//! talks to it only through the same boundaries the real hardware uses:
//! frames in, joint setpoints out.
//!
//! Seeded ([`crate::rng`]) and stepped in integer nanoseconds: the same seed gives
//! the same run, byte for byte.
//!
//! Beside the world, the sessions run in it: the experiments behind
//! docs/BENCHMARKS.md ([`experiments`], and the [`soak`]) and the IK's
//! calibration session ([`calibrate`]), each a setup, a `run` and a typed
//! report that the command line prints.

pub mod ball;
pub mod calibrate;
pub mod camera;
pub mod conditions;
pub mod driver;
pub mod experiments;
pub mod faults;
pub mod guest;
pub mod hand;
pub mod hydraulics;
pub mod observe;
pub mod report;
pub mod rig;
pub mod scenes;
pub mod soak;
pub mod thrower;
pub mod world;

pub use world::{World, WorldConfig, WorldEvent, WorldSnapshot};
