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
//! The world knows nothing of shows: the sessions run in it (the
//! experiments, the soak, the IK's calibration, the behaviour test runner)
//! are in `crate::lab`, which is where the simulated world and the show
//! meet (with the command line).

pub mod ball;
pub mod camera;
pub mod conditions;
pub mod driver;
pub mod faults;
pub mod guest;
pub mod hand;
pub mod hydraulics;
pub mod scenes;
pub mod thrower;
pub mod world;

pub use world::{World, WorldConfig, WorldEvent, WorldSnapshot};
