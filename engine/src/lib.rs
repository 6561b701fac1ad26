//! skyshow: a behaviour-authoring engine for an animatronic figure that plays
//! catch and juggles with people (after Kober, Glisson and Mistry, "Playing
//! Catch and Juggling with a Humanoid Robot", Humanoids 2012).
//!
//! The data's way through the engine, one folder per stage (see
//! `docs/ARCHITECTURE.md` and `engine/README.md`):
//!
//! camera frames → perception → prediction → ik → show → animation →
//! [`envelope`] → [`output`] → the figure,
//!
//! with [`sim`] standing in for the camera's world and the figure, [`lab`]
//! running shows and stages in it (experiments, soak, calibration, the
//! behaviour tests), and [`runtime`] holding the one 30 Hz loop that calls
//! the stages in order;
//! [`record`] and [`view`] take what the loop does to a take and to a browser
//! ([`web`] is what their servers share: hyper, the access rules, the limits).

pub mod animation;
pub mod camera;
pub mod clock;
pub mod csv;
pub mod diag;
pub mod envelope;
pub mod figure;
pub mod ik;
pub mod lab;
pub mod output;
pub mod perception;
pub mod prediction;
pub mod record;
pub mod rng;
pub mod ros2;
pub mod runtime;
pub mod show;
pub mod sim;
pub mod stamps;
pub mod stats;
pub mod view;
pub mod web;
