//! The inputs of one sample of the smoother ([`GraphSample`]): which disk
//! is anchored, the commanded tendon lengths, and the sensor readings and
//! wall flags that add factors (see [`super::graph`] for which factor comes
//! from which input).

use nalgebra::{UnitQuaternion, Vector3};

/// A body point known to touch the pipe wall at a sample (a contact
/// halt): where it is on the robot and how thick the body is there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContact {
    /// The disk the point is given relative to.
    pub disk: End,
    /// The point in that disk's frame (m), from the nominal model at the
    /// sample's commanded lengths.
    pub offset: Vector3<f64>,
    /// Radius of the touching body (m): the point lies `R_pipe − radius`
    /// from the centreline.
    pub radius: f64,
}

use crate::locomotion::gait::End;

/// The inputs of one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphSample {
    /// The disk anchored to the wall at this sample. It has not moved since
    /// the previous sample: at a mode switch, the previously free disk has
    /// just reached the wall and becomes the anchor. (Unused at sample 0,
    /// which has no predecessor.)
    pub anchored: End,
    /// Commanded tendon lengths, one triple per section, bottom first (m).
    pub tendons: Vec<[f64; 3]>,
    /// Orientation reported by the bottom IMU (world frame), if any.
    pub imu_bottom: Option<UnitQuaternion<f64>>,
    /// Orientation reported by the top IMU, if any.
    pub imu_top: Option<UnitQuaternion<f64>>,
    /// Bottom gyro: mean body rate over the interval ending at this sample (rad/s).
    pub gyro_bottom: Option<Vector3<f64>>,
    /// Top gyro (rad/s).
    pub gyro_top: Option<Vector3<f64>>,
    /// The bottom disk presses on the pipe wall.
    pub wall_bottom: bool,
    /// The top disk presses on the pipe wall.
    pub wall_top: bool,
    /// Body points touching the wall at this sample.
    pub contacts: Vec<WallContact>,
}

impl GraphSample {
    /// A sample with commanded lengths only (no sensors, no wall).
    pub fn new(anchored: End, tendons: Vec<[f64; 3]>) -> Self {
        GraphSample {
            anchored,
            tendons,
            imu_bottom: None,
            imu_top: None,
            gyro_bottom: None,
            gyro_top: None,
            wall_bottom: false,
            wall_top: false,
            contacts: Vec::new(),
        }
    }
}
