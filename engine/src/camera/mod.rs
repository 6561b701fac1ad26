//! Camera sources: where the engine's RGB-D frames come from.
//!
//! A source turns frames into [`crate::perception::observation::SensorMsg`]s on a thread of
//! its own; the perception stage finds the balls (and, for a real camera,
//! the guest's face) in them, and the loop collects the observations
//! through [`crate::runtime::ChannelSensors`]. `--camera` names one:
//!
//! - `sim`: the simulator's camera (`lab::rig`, which also simulates the
//!   world it films);
//! - `recording:DIR`: a recorded sequence ([`recording`], the folder format
//!   of `perception::sequence`), played at its own pace in real time, or in
//!   lockstep with the loop's simulated clock;
//! - `openni2[:URI]`: a PrimeSense/Xtion camera through OpenNI2, or a `.oni`
//!   recording played through OpenNI2's file driver ([`openni2`],
//!   docs/HARDWARE.md);
//! - `ros2[:NAMESPACE]`: a ROS 2 camera driver's colour, aligned depth and
//!   camera_info topics over DDS ([`ros2`], docs/ROS2.md);
//! - `ros2-observations`: another host's perception (`skyshow perceive
//!   --publish ros2`): balls and the head, no images.

use std::path::PathBuf;
use std::str::FromStr;

pub mod openni2;
pub mod recording;
pub mod ros2;

/// The `--camera` flag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CameraSpec {
    Sim,
    Recording(PathBuf),
    /// A device URI (the first camera found if `None`), or a `.oni` file.
    OpenNi2(Option<String>),
    /// A ROS 2 camera's topics below a namespace (realsense-ros's if None).
    Ros2(Option<String>),
    /// Observations another host's perception publishes.
    Ros2Observations,
}

impl CameraSpec {
    /// The `.oni` recording an `openni2:` camera names, if it names one:
    /// a path ending in `.oni`, or any file that exists (OpenNI2's device
    /// URIs are not paths).
    pub fn oni_file(&self) -> Option<PathBuf> {
        match self {
            CameraSpec::OpenNi2(Some(uri)) => {
                let p = PathBuf::from(uri);
                let oni = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("oni"));
                (oni || p.exists()).then_some(p)
            }
            _ => None,
        }
    }
}

/// A `--camera` value that names no source.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown camera `{0}` (expected `sim`, `recording:DIR`, `openni2[:URI]`, `openni2:FILE.oni`, `ros2[:NAMESPACE]` or `ros2-observations`)"
)]
pub struct UnknownCamera(pub String);

impl FromStr for CameraSpec {
    type Err = UnknownCamera;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "sim" => Ok(CameraSpec::Sim),
            "openni2" => Ok(CameraSpec::OpenNi2(None)),
            "ros2" => Ok(CameraSpec::Ros2(None)),
            "ros2-observations" => Ok(CameraSpec::Ros2Observations),
            _ => {
                if let Some(dir) = s.strip_prefix("recording:").filter(|d| !d.is_empty()) {
                    Ok(CameraSpec::Recording(PathBuf::from(dir)))
                } else if let Some(uri) = s.strip_prefix("openni2:").filter(|u| !u.is_empty()) {
                    Ok(CameraSpec::OpenNi2(Some(uri.to_string())))
                } else if let Some(ns) = s.strip_prefix("ros2:").filter(|n| !n.is_empty()) {
                    Ok(CameraSpec::Ros2(Some(ns.to_string())))
                } else {
                    Err(UnknownCamera(s.to_string()))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        assert_eq!("sim".parse(), Ok(CameraSpec::Sim));
        assert_eq!(
            "recording:takes/a".parse(),
            Ok(CameraSpec::Recording(PathBuf::from("takes/a")))
        );
        assert_eq!("openni2".parse(), Ok(CameraSpec::OpenNi2(None)));
        assert_eq!(
            "openni2:1d27/0601@2/5".parse(),
            Ok(CameraSpec::OpenNi2(Some("1d27/0601@2/5".into())))
        );
        assert!("recording:".parse::<CameraSpec>().is_err());
        assert!("usb".parse::<CameraSpec>().is_err());
        assert_eq!("ros2".parse(), Ok(CameraSpec::Ros2(None)));
        assert_eq!(
            "ros2:/camera/camera".parse(),
            Ok(CameraSpec::Ros2(Some("/camera/camera".into())))
        );
        assert_eq!(
            "ros2-observations".parse(),
            Ok(CameraSpec::Ros2Observations)
        );
        assert!("ros2:".parse::<CameraSpec>().is_err());
    }
}
