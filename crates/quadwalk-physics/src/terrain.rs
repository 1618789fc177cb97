//! The ground: flat, or flat up to a line and then a slope, a step or a seeded rough patch.
//!
//! A [`Terrain`] lies along a direction (`direction_rad` from the world's x axis, about z):
//! the ground is flat at z = 0 up to the start line and the feature begins `start_m` from the
//! origin along that direction (ahead of the robot; behind it when negative, so that the robot
//! starts on the feature), across the whole width of the world (a rough patch: across its
//! `width_m`, centred on the line through the origin). The robot starts at the origin, on the
//! ground under its feet.

use rapier3d::prelude::*;

/// Half the side of the world's ground, m (the ground is 100 m × 100 m).
const HALF_SIDE_M: f32 = 50.0;
/// Half the ground's thickness, m.
const HALF_THICKNESS_M: f32 = 0.5;

/// What lies beyond the start line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Feature {
    /// Nothing: flat ground everywhere.
    Flat,
    /// A plane rising at `angle_rad` (falling when negative) from the start line on.
    Slope {
        /// The slope's angle, rad (positive: uphill along the direction).
        angle_rad: f32,
    },
    /// The ground `height_m` higher (lower when negative) from the start line on.
    Step {
        /// The step's height, m.
        height_m: f32,
    },
    /// A rough patch from the start line on.
    Rough(RoughPatch),
}

/// A patch of square cells `cell_m` wide, `length_m` long from the start line and `width_m`
/// across (centred on the direction's line through the origin), each raised to a height drawn
/// uniformly in `[0, height_m]` from `seed`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughPatch {
    /// The random seed (the same seed, the same patch).
    pub seed: u64,
    /// The highest cell, m.
    pub height_m: f32,
    /// The side of a cell, m.
    pub cell_m: f32,
    /// The patch's length along the direction, m.
    pub length_m: f32,
    /// The patch's width across the direction, m.
    pub width_m: f32,
}

impl RoughPatch {
    fn is_valid(&self) -> bool {
        let (nu, nv) = self.cells();
        (0.0..=0.1).contains(&self.height_m)
            && (0.005..=1.0).contains(&self.cell_m)
            && self.length_m > 0.0
            && self.length_m <= 20.0
            && self.width_m > 0.0
            && self.width_m <= 20.0
            && nu.saturating_mul(nv) <= 100_000
    }

    /// Cells along and across.
    fn cells(&self) -> (u64, u64) {
        let n = |l: f32| (l / self.cell_m).ceil().clamp(0.0, 1e9) as u64;
        (n(self.length_m), n(self.width_m))
    }

    /// Cell `(i, j)`'s height: uniform in `[0, height_m]`.
    fn cell_height(&self, i: u64, j: u64) -> f32 {
        let bits =
            splitmix64(self.seed ^ splitmix64(i.wrapping_mul(0x1_0000_0001) ^ (j << 32 | j)));
        unit(bits) * self.height_m
    }

    /// The height `beyond` metres past the start line and `across` metres to its left.
    fn height_at(&self, beyond: f32, across: f32) -> f32 {
        let side = across + 0.5 * self.width_m;
        if beyond >= self.length_m || !(0.0..self.width_m).contains(&side) {
            return 0.0;
        }
        let cell = |d: f32| (d / self.cell_m).clamp(0.0, 1e9) as u64;
        self.cell_height(cell(beyond), cell(side))
    }
}

/// The ground the robot walks on. See the module documentation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Terrain {
    /// What begins at the start line.
    pub feature: Feature,
    /// The direction the feature lies in, rad from the world's x axis about z.
    pub direction_rad: f32,
    /// The start line's distance from the origin along the direction, m: ahead of the robot,
    /// or behind it when negative (the robot then starts on the feature, a slope's
    /// `−start_m · tan angle` up).
    pub start_m: f32,
}

impl Default for Terrain {
    fn default() -> Self {
        Terrain::FLAT
    }
}

/// Why a [`Terrain`] cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TerrainError {
    /// A slope steeper than 45° (or not finite).
    #[error("a slope's angle must be within ±45° (±0.785 rad)")]
    Slope,
    /// A step higher than 0.2 m (or not finite).
    #[error("a step's height must be within ±0.2 m")]
    Step,
    /// A rough patch's height, cell, length or width out of range.
    #[error(
        "a rough patch needs 0 ≤ height ≤ 0.1 m, 5 mm ≤ cell ≤ 1 m, 0 < length, width ≤ 20 m and at most 100 000 cells"
    )]
    Rough,
    /// The direction or start is not finite, or the start is beyond 40 m.
    #[error("a terrain's direction and start must be finite, the start within −40 … 40 m")]
    Placement,
}

impl Terrain {
    /// Flat ground everywhere.
    pub const FLAT: Terrain = Terrain {
        feature: Feature::Flat,
        direction_rad: 0.0,
        start_m: 0.0,
    };

    /// A slope of `angle_rad` rising along `direction_rad` (falling when negative) that began
    /// 3 m behind the robot: it starts on the slope, with room to walk on it every way.
    pub fn slope_under(angle_rad: f32, direction_rad: f32) -> Terrain {
        Terrain {
            feature: Feature::Slope { angle_rad },
            direction_rad,
            start_m: -3.0,
        }
    }

    /// Checks the ranges (see [`TerrainError`]).
    pub fn validate(&self) -> Result<(), TerrainError> {
        if !(self.direction_rad.is_finite() && (-40.0..=40.0).contains(&self.start_m)) {
            return Err(TerrainError::Placement);
        }
        match self.feature {
            Feature::Flat => Ok(()),
            Feature::Slope { angle_rad } => {
                if angle_rad.abs() <= core::f32::consts::FRAC_PI_4 {
                    Ok(())
                } else {
                    Err(TerrainError::Slope)
                }
            }
            Feature::Step { height_m } => {
                if height_m.abs() <= 0.2 {
                    Ok(())
                } else {
                    Err(TerrainError::Step)
                }
            }
            Feature::Rough(patch) => {
                if patch.is_valid() {
                    Ok(())
                } else {
                    Err(TerrainError::Rough)
                }
            }
        }
    }

    /// `(along, across)`: a world point's coordinates along the direction and across it (to
    /// the left).
    fn local(&self, x: f32, y: f32) -> (f32, f32) {
        let (s, c) = self.direction_rad.sin_cos();
        (c * x + s * y, -s * x + c * y)
    }

    /// The ground's height below the world point `(x, y)`, m.
    pub fn height_at(&self, x: f32, y: f32) -> f32 {
        let (along, across) = self.local(x, y);
        let beyond = along - self.start_m;
        match self.feature {
            Feature::Flat => 0.0,
            _ if beyond < 0.0 => 0.0,
            Feature::Slope { angle_rad } => beyond * angle_rad.tan(),
            Feature::Step { height_m } => height_m,
            Feature::Rough(patch) => patch.height_at(beyond, across),
        }
    }

    /// Adds the ground's colliders, on one fixed body, to `world`.
    pub(crate) fn build(&self, world: &mut PhysicsWorld, friction: f32, groups: InteractionGroups) {
        let ground = world.bodies.insert(RigidBodyBuilder::fixed());
        let turn = Rotation::from_rotation_z(self.direction_rad);
        let mut add = |half: Vec3, centre_local: Vec3, rotation_local: Rotation| {
            let collider = ColliderBuilder::cuboid(half.x, half.y, half.z)
                .position(Pose::from_parts(turn * centre_local, turn * rotation_local))
                .friction(friction)
                .restitution(0.0)
                .collision_groups(groups);
            world
                .colliders
                .insert_with_parent(collider, ground, &mut world.bodies);
        };
        let half = Vec3::new(HALF_SIDE_M, HALF_SIDE_M, HALF_THICKNESS_M);
        let below = Vec3::new(0.0, 0.0, -HALF_THICKNESS_M);
        // The flat ground: everywhere, or up to the start line when the feature replaces it.
        let cut = matches!(self.feature, Feature::Slope { .. } | Feature::Step { .. });
        let flat_centre = if cut {
            Vec3::new(self.start_m - HALF_SIDE_M, 0.0, 0.0) + below
        } else {
            below
        };
        add(half, flat_centre, Rotation::IDENTITY);
        let line = Vec3::new(self.start_m, 0.0, 0.0);
        match self.feature {
            Feature::Flat => {}
            Feature::Slope { angle_rad } => {
                // A box hinged on the start line, its top the slope.
                let tilt = Rotation::from_rotation_y(-angle_rad);
                add(
                    half,
                    line + tilt * (Vec3::new(HALF_SIDE_M, 0.0, 0.0) + below),
                    tilt,
                );
            }
            Feature::Step { height_m } => {
                let centre = line + Vec3::new(HALF_SIDE_M, 0.0, height_m) + below;
                add(half, centre, Rotation::IDENTITY);
            }
            Feature::Rough(patch) => {
                let (nu, nv) = patch.cells();
                let cell_m = patch.cell_m;
                for i in 0..nu {
                    for j in 0..nv {
                        let h = patch.cell_height(i, j);
                        if h <= 0.0 {
                            continue;
                        }
                        // A block from the ground's underside up to its cell's height; the
                        // last row and column end at the patch's edge.
                        let (u0, v0) = (i as f32 * cell_m, j as f32 * cell_m);
                        let du = cell_m.min(patch.length_m - u0);
                        let dv = cell_m.min(patch.width_m - v0);
                        if du <= 1e-6 || dv <= 1e-6 {
                            // A cell that rounding put past the edge.
                            continue;
                        }
                        let centre = Vec3::new(
                            self.start_m + u0 + 0.5 * du,
                            -0.5 * patch.width_m + v0 + 0.5 * dv,
                            0.5 * (h - HALF_THICKNESS_M),
                        );
                        let block = Vec3::new(0.5 * du, 0.5 * dv, 0.5 * (h + HALF_THICKNESS_M));
                        add(block, centre, Rotation::IDENTITY);
                    }
                }
            }
        }
    }
}

/// splitmix64's output function: a well-mixed 64-bit value from any 64-bit input.
pub(crate) fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A uniform number in `[0, 1)` from a 64-bit value (its top 24 bits).
pub(crate) fn unit(bits: u64) -> f32 {
    (bits >> 40) as f32 / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_follow_the_feature_beyond_the_start_line() {
        let slope = Terrain {
            feature: Feature::Slope {
                angle_rad: 10f32.to_radians(),
            },
            direction_rad: core::f32::consts::FRAC_PI_2,
            start_m: 0.5,
        };
        assert_eq!(slope.height_at(0.0, 0.4), 0.0);
        assert!((slope.height_at(3.0, 1.5) - 10f32.to_radians().tan()).abs() < 1e-6);
        let step = Terrain {
            feature: Feature::Step { height_m: -0.015 },
            ..Terrain::FLAT
        };
        assert_eq!(step.height_at(-0.1, 0.0), 0.0);
        assert_eq!(step.height_at(0.1, 7.0), -0.015);
    }

    #[test]
    fn a_rough_patch_is_the_same_for_the_same_seed_and_stays_in_its_range() {
        let rough = |seed| Terrain {
            feature: Feature::Rough(RoughPatch {
                seed,
                height_m: 0.01,
                cell_m: 0.05,
                length_m: 1.0,
                width_m: 0.6,
            }),
            direction_rad: 0.0,
            start_m: 0.3,
        };
        let heights = |t: Terrain| -> Vec<f32> {
            (0..40)
                .map(|k| t.height_at(0.31 + 0.025 * k as f32, 0.1))
                .collect()
        };
        assert_eq!(heights(rough(7)), heights(rough(7)));
        assert_ne!(heights(rough(7)), heights(rough(8)));
        assert!(heights(rough(7)).iter().all(|h| (0.0..=0.01).contains(h)));
        assert!(heights(rough(7)).iter().any(|h| *h > 0.005));
        // Outside the patch: flat.
        assert_eq!(rough(7).height_at(0.5, 0.31), 0.0);
        assert_eq!(rough(7).height_at(1.31, 0.0), 0.0);
        assert!(rough(7).validate().is_ok());
    }

    #[test]
    fn out_of_range_terrains_are_refused() {
        let with = |feature| Terrain {
            feature,
            ..Terrain::FLAT
        };
        assert_eq!(
            with(Feature::Slope { angle_rad: 1.0 }).validate(),
            Err(TerrainError::Slope)
        );
        assert_eq!(
            with(Feature::Step { height_m: 0.3 }).validate(),
            Err(TerrainError::Step)
        );
        let tiny = Feature::Rough(RoughPatch {
            seed: 0,
            height_m: 0.01,
            cell_m: 0.001,
            length_m: 1.0,
            width_m: 1.0,
        });
        assert_eq!(with(tiny).validate(), Err(TerrainError::Rough));
        let far = Terrain {
            start_m: f32::NAN,
            ..Terrain::FLAT
        };
        assert_eq!(far.validate(), Err(TerrainError::Placement));
    }
}
