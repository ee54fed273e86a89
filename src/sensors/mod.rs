//! Synthetic sensors on the robot: IMUs on the end disks.

pub mod imu;
