//! Range checks of the cores' settings, done once when an actor or a tool
//! is configured, so that a setting can never make a core allocate without
//! bound, loop for ever or divide by zero.

use crate::fusion::voxel_grid::DenseVoxelGrid;
use crate::fusion::{GRID_BUDGET_BYTES, MAX_UNEXPLORED_POINTS};
use crate::{FusionConfig, GraspConfig, HafConfig};

/// A setting outside what its core can work with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{core}: {field} = {}: {allowed}", shown(*.value))]
pub struct SettingError {
    /// The core (`fusion`, `grasp`, `encoder`).
    pub core: &'static str,
    /// The setting's name (the actor parameter's name).
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What it may be.
    pub allowed: String,
}

/// A setting's value as it was written: an f32 shown as f32 (0.1, not
/// 0.10000000149011612), a count as a whole number.
fn shown(value: f64) -> String {
    if value.fract() == 0.0 || !value.is_finite() {
        format!("{value}")
    } else {
        format!("{}", value as f32)
    }
}

/// Checks `(field, value, lo, hi)` rows of one core.
pub(crate) fn within(
    core: &'static str,
    rows: &[(&'static str, f64, f64, f64)],
) -> Result<(), SettingError> {
    for &(field, value, lo, hi) in rows {
        // Settings are f32 (or counts): compared and shown as f32, so that
        // 0.1 set is the 0.1 allowed, not 0.10000000149 against 0.1.
        let (v, lo32, hi32) = (value as f32, lo as f32, hi as f32);
        if !(v.is_finite() && v >= lo32 && v <= hi32) {
            return Err(SettingError {
                core,
                field,
                value,
                allowed: format!("use {} to {}", shown(lo), shown(hi)),
            });
        }
    }
    Ok(())
}

impl GraspConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), SettingError> {
        let (g, h) = (&self.gripper, &self.hold);
        within(
            "grasp",
            &[
                ("voxel_size_m", self.voxel_size_m as f64, 0.0005, 0.1),
                (
                    "normal_neighbours",
                    self.normal_neighbours as f64,
                    3.0,
                    200.0,
                ),
                ("min_width_m", self.min_width_m as f64, 0.0, 0.5),
                (
                    "max_gripper_width_m",
                    self.max_gripper_width_m as f64,
                    0.005,
                    0.5,
                ),
                (
                    "quality_threshold_deg",
                    self.quality_threshold_deg as f64,
                    0.0,
                    180.0,
                ),
                (
                    "patch_min_points",
                    self.patch_min_points as f64,
                    1.0,
                    1000.0,
                ),
                ("patch_radius_m", self.patch_radius_m as f64, 0.0005, 0.1),
                (
                    "max_surface_variation",
                    self.max_surface_variation as f64,
                    0.0,
                    1.0,
                ),
                ("approach_samples", self.approach_samples as f64, 1.0, 360.0),
                ("min_points", self.min_points as f64, 1.0, 1e6),
                ("max_pairs_checked", self.max_pairs_checked as f64, 1.0, 1e6),
                (
                    "gripper_finger_width_m",
                    g.finger_width_m as f64,
                    0.001,
                    0.2,
                ),
                (
                    "gripper_finger_depth_m",
                    g.finger_depth_m as f64,
                    0.001,
                    0.3,
                ),
                (
                    "gripper_finger_thickness_m",
                    g.finger_thickness_m as f64,
                    0.001,
                    0.1,
                ),
                ("gripper_palm_m_0", g.palm_m[0] as f64, 0.001, 0.5),
                ("gripper_palm_m_1", g.palm_m[1] as f64, 0.001, 0.5),
                ("gripper_palm_m_2", g.palm_m[2] as f64, 0.001, 0.5),
                (
                    "gripper_pad_clearance_m",
                    g.pad_clearance_m as f64,
                    0.0,
                    0.05,
                ),
                ("gripper_table_margin_m", g.table_margin_m as f64, 0.0, 0.1),
                ("gripper_wrist_radius_m", g.wrist_radius_m as f64, 0.0, 0.2),
                ("gripper_wrist_length_m", g.wrist_length_m as f64, 0.0, 0.5),
                ("hold_grip_force_n", h.grip_force_n as f64, 0.1, 1000.0),
                ("hold_friction", h.friction as f64, 0.01, 3.0),
                ("hold_density_kg_m3", h.density_kg_m3 as f64, 1.0, 20000.0),
                ("hold_torsion_radius_m", h.torsion_radius_m as f64, 0.0, 0.1),
                (
                    "hold_approach_offset_m",
                    h.approach_offset_m as f64,
                    0.0,
                    0.5,
                ),
                (
                    "hold_preshape_margin_m",
                    h.preshape_margin_m as f64,
                    0.0,
                    0.1,
                ),
                ("hold_finger_travel_m", h.finger_travel_m as f64, 0.001, 0.5),
                ("hold_min_clearance_m", h.min_clearance_m as f64, 0.0, 0.05),
                ("hold_palm_margin_m", h.palm_margin_m as f64, 0.0, 0.05),
                ("hold_max_plans", h.max_plans as f64, 1.0, 1000.0),
                // At most half the pad: the contacts stay on it.
                (
                    "hold_deeper_m",
                    h.deeper_m as f64,
                    0.0,
                    g.finger_depth_m as f64 / 2.0,
                ),
                (
                    "hold_max_pairs_planned",
                    h.max_pairs_planned as f64,
                    1.0,
                    1e6,
                ),
            ],
        )?;
        if self.min_width_m >= self.max_gripper_width_m {
            return Err(SettingError {
                core: "grasp",
                field: "min_width_m",
                value: self.min_width_m as f64,
                allowed: format!(
                    "must be below max_gripper_width_m ({})",
                    self.max_gripper_width_m
                ),
            });
        }
        Ok(())
    }
}

impl HafConfig {
    /// Checks every setting's range: the 52-number state needs 5 cells a side.
    pub fn validate(&self) -> Result<(), SettingError> {
        within(
            "encoder",
            &[
                ("cells", self.cells as f64, 5.0, 5.0),
                ("unexplored_scale", self.unexplored_scale as f64, 0.1, 10.0),
                ("gain_margin_m", self.gain_margin_m as f64, 0.0, 1.0),
            ],
        )
    }
}

impl FusionConfig {
    /// Checks every setting's range, and that the voxel grid and the
    /// unexplored box fit [`GRID_BUDGET_BYTES`] and [`MAX_UNEXPLORED_POINTS`].
    pub fn validate(&self) -> Result<(), SettingError> {
        let (c, u) = (self.crop_centre_m, self.unexplored_box_m);
        within(
            "fusion",
            &[
                ("voxel_size_m", self.voxel_size_m as f64, 0.0005, 0.1),
                ("plane_band_m", self.plane_band_m as f64, 0.0001, 0.1),
                (
                    "plane_iterations",
                    self.plane_iterations as f64,
                    0.0,
                    100_000.0,
                ),
                (
                    "plane_max_tilt_deg",
                    self.plane_max_tilt_deg as f64,
                    0.0,
                    89.0,
                ),
                ("crop_half_m", self.crop_half_m as f64, 0.01, 2.0),
                ("crop_height_m", self.crop_height_m as f64, 0.01, 2.0),
                (
                    "object_min_height_m",
                    self.object_min_height_m as f64,
                    0.0,
                    0.1,
                ),
                ("crop_centre_m_0", c[0] as f64, -2.0, 2.0),
                ("crop_centre_m_1", c[1] as f64, -2.0, 2.0),
                ("unexplored_box_m_0", u[0] as f64, 0.01, 1.0),
                ("unexplored_box_m_1", u[1] as f64, 0.01, 1.0),
                ("unexplored_box_m_2", u[2] as f64, 0.01, 1.0),
            ],
        )?;
        let too_fine = |allowed: String| SettingError {
            core: "fusion",
            field: "voxel_size_m",
            value: self.voxel_size_m as f64,
            allowed,
        };
        // The grid spans the crop and 0.1 m below and above it (see `Fusion::new`).
        let v = self.voxel_size_m as f64;
        let side = |extent: f32| (extent as f64 / v).ceil() + 1.0;
        let cells = side(2.0 * self.crop_half_m).powi(2) * side(self.crop_height_m + 0.2);
        let bytes = cells * DenseVoxelGrid::CELL_BYTES as f64;
        if bytes > GRID_BUDGET_BYTES {
            let gib = bytes / GRID_BUDGET_BYTES / 4.0;
            return Err(too_fine(format!("the voxel grid would take {gib:.1} GiB of its 0.25 GiB budget: use a larger voxel or a smaller crop")));
        }
        let points: f64 = u.iter().map(|&e| side(e)).product();
        if points > MAX_UNEXPLORED_POINTS {
            return Err(too_fine(format!("the unexplored box would hold {points:.0} points, more than {MAX_UNEXPLORED_POINTS}: use a larger voxel or a smaller box")));
        }
        Ok(())
    }
}
