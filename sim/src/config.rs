//! Scene configuration, the seeded randomisation of the block, and the fixed geometry of the scene.
//!
//! Coordinates: metres, world frame with Z up, the table top at `z = 0`. Every position in the public
//! API is a plain `[f64; 3]` ([`Vec3`]); rapier's own `f32` glam types stay inside the crate.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::SimError;

/// A point or vector in world coordinates (metres, Z up).
pub type Vec3 = [f64; 3];

/// Physics time step: 240 Hz.
pub const DT: f64 = 1.0 / 240.0;
/// Gravitational acceleration (m/s², pointing down).
pub const GRAVITY: f64 = 9.81;
/// Half the edge of the cubic block (a 4 cm cube).
pub const BLOCK_HALF: f64 = 0.02;
/// The block's nominal start position (its centre, resting on the table).
pub const BLOCK_START: Vec3 = [0.0, 0.0, BLOCK_HALF];
/// Nominal block mass (kg) when not randomised.
pub const BLOCK_MASS: f64 = 0.1;
/// Nominal block friction coefficient when not randomised.
pub const BLOCK_FRICTION: f64 = 0.9;
/// Centre of the destination zone on the table top, 20 cm from the nominal block start.
pub const DESTINATION: Vec3 = [0.2, 0.0, 0.0];
/// Where the hand's grasp point starts (and the usual "home" pose): clear of the block.
pub const HOME: Vec3 = [0.1, -0.15, 0.2];
/// Where the pan/tilt eye is mounted: in front of the table, looking over it.
pub const EYE_MOUNT: Vec3 = [0.1, -0.6, 0.5];
/// Half-angle of the eye's field of view (30°).
pub const EYE_HALF_FOV: f64 = std::f64::consts::PI / 6.0;

/// The reachable box of the hand's grasp point; a `MoveTo` outside it completes as `Unreachable`.
/// The lower bound keeps the fingertips 1 mm above the table.
pub const WORKSPACE_MIN: Vec3 = [-0.4, -0.4, 0.016];
/// Upper corner of the reachable box.
pub const WORKSPACE_MAX: Vec3 = [0.5, 0.4, 0.4];

/// How a scene is set up. Everything random is drawn from `seed`: same config, same run, bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneConfig {
    /// Seed of the ChaCha8 generator used for randomisation and sensor noise.
    pub seed: u64,
    /// Draw the block's start (±5 cm in X and Y), mass (0.05–0.2 kg) and friction (0.6–1.2) from the seed.
    pub randomize: bool,
    /// Sensor noise scale, 0 = off (the default). At 1.0 the standard deviations are 2 mm on seen
    /// positions, 5 mm/s on seen velocities, 1 mm on the hand position, 0.05 N on forces.
    pub noise: f64,
    /// A conveyor: the table's surface under the block moves at this horizontal velocity (m/s, a
    /// contact tangent velocity), and friction carries the block along, until the gripper first holds
    /// it (both fingers pressing above the grip threshold); then the belt stops for good. `None` = a
    /// still block. The Z component is ignored.
    pub block_velocity: Option<Vec3>,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig { seed: 0, randomize: false, noise: 0.0, block_velocity: None }
    }
}

/// The block as a particular configuration draws it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlockParams {
    /// Centre of the block at the start, resting on the table.
    pub start: Vec3,
    /// Mass in kg.
    pub mass: f64,
    /// Friction coefficient of the block's surface.
    pub friction: f64,
}

impl SceneConfig {
    /// A randomised configuration for `seed`, without noise or conveyor.
    pub fn randomized(seed: u64) -> Self {
        SceneConfig { seed, randomize: true, ..SceneConfig::default() }
    }

    /// Rejects values the scene cannot honour (negative or non-finite noise, absurd conveyor speeds).
    pub fn validate(&self) -> Result<(), SimError> {
        if !self.noise.is_finite() || self.noise < 0.0 {
            return Err(SimError::InvalidConfig(format!(
                "noise must be finite and >= 0, got {}",
                self.noise
            )));
        }
        if let Some(v) = self.block_velocity {
            if v.iter().any(|c| !c.is_finite()) {
                return Err(SimError::InvalidConfig(format!("block_velocity must be finite, got {v:?}")));
            }
            let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            // The arm tops out at 0.3 m/s; a faster block could never be caught, and the
            // conveyor would throw it off the table within a second.
            if speed > 0.2 {
                return Err(SimError::InvalidConfig(format!(
                    "block_velocity must be at most 0.2 m/s horizontally, got {speed:.3}"
                )));
            }
        }
        Ok(())
    }

    /// The block this configuration describes; drawn from the seed when `randomize` is set.
    pub fn block_params(&self) -> BlockParams {
        if !self.randomize {
            return BlockParams { start: BLOCK_START, mass: BLOCK_MASS, friction: BLOCK_FRICTION };
        }
        // Stream 0 is for the block; sensor noise uses stream 1, so turning noise on or off never
        // changes which block a seed gives.
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let dx = rng.random_range(-0.05..=0.05);
        let dy = rng.random_range(-0.05..=0.05);
        let mass = rng.random_range(0.05..=0.2);
        let friction = rng.random_range(0.6..=1.2);
        BlockParams { start: [BLOCK_START[0] + dx, BLOCK_START[1] + dy, BLOCK_START[2]], mass, friction }
    }
}
