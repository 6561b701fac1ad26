//! The physical ranges a figure file's numbers must lie in: wide enough
//! for any human-sized animatronic figure, narrow enough that a typo (a
//! missing decimal point, a sign) is caught before it drives a joint.
//!
//! Read by [`super::validate`] and by the IK's calibration-file checks.

/// Joint limits and rest values: two turns either way (rad).
pub const JOINT_RAD: f64 = 4.0 * std::f64::consts::PI;
/// Joint velocity (rad/s).
pub const VELOCITY_RAD_S: f64 = 50.0;
/// Joint acceleration (rad/s^2).
pub const ACCEL_RAD_S2: f64 = 5000.0;
/// The control loop's rate: whole ticks per second.
pub const CONTROL_RATE_HZ: (f64, f64) = (1.0, 200.0);
/// The valve loops' rate (Hz).
pub const INNER_RATE_HZ: f64 = 100_000.0;
/// The valve loop's time constant (s).
pub const LAG_S: f64 = 1.0;
/// The palm's speed cap and positioning speed (m/s).
pub const HAND_SPEED_MPS: f64 = 20.0;
/// Positions of the figure's points in the world frame (m).
pub const POSITION_M: f64 = 5.0;
/// A link's offset from the previous joint (m).
pub const LINK_M: f64 = 2.0;
/// The base's height (m).
pub const BASE_HEIGHT_M: f64 = 5.0;
/// Sizes of the palm and its rim (m).
pub const PALM_M: f64 = 0.5;
/// A ball's bounce speed threshold (m/s).
pub const BOUNCE_MPS: f64 = 20.0;
/// Calibration: settle and measure times (s), offsets per unit (rad).
pub const CALIBRATION_S: f64 = 60.0;
pub const AXIS_VALUE: f64 = 100.0;
/// Counts.
pub const JOINTS: usize = 256;
pub const POSES: usize = 64;
pub const LINKS: usize = 16;
pub const FINGERS: usize = 16;
pub const AXES: usize = 8;
pub const AXIS_STEPS: usize = 100;
/// Postures in the whole calibration grid.
pub const POSTURES: usize = 20_000;
