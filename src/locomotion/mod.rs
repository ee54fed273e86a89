//! Locomotion: the inchworm gait ([`gait`]: which disk is anchored, where,
//! and the tendon lengths), the body it makes ([`body`]: capsules for
//! contact and drawing), and the co-simulation loop ([`sim`]: gait → shape →
//! contact → halt / switch).

pub mod body;
pub mod dynamic;
pub mod gait;
pub mod record;
pub mod sim;
