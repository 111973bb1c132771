//! JSON and text forms of the detector's results.

use pitchvision_core::obstacle::stages::field_colour::{Fallback, FieldColour, GreenSource};
use pitchvision_core::obstacle::stages::field_model::FieldModelSummary;
use pitchvision_core::obstacle::{FreeSpace, Obstacles};
use serde::Serialize;

/// One obstacle point in JSON.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PointJson {
    /// Foot pixel column.
    pub u: f32,
    /// Foot pixel row.
    pub v: f32,
    /// Ground x (forward), metres.
    pub x_m: f32,
    /// Ground y (left), metres.
    pub y_m: f32,
    /// Distance from the robot, metres.
    pub distance_m: f32,
    /// Bearing, degrees, counter-clockwise from forward.
    pub bearing_deg: f32,
    /// Cluster number.
    pub cluster: u16,
    /// On a part that overhangs the carpet: behind the object, a limit of
    /// free space, not an obstacle itself.
    pub shadow: bool,
}

/// One obstacle object in JSON.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ObjectJson {
    /// Cluster number.
    pub cluster: u16,
    /// Nearest ground point (not a shadow), metres: forward, left.
    pub nearest_m: [f32; 2],
    /// Its distance, metres.
    pub distance_m: f32,
    /// Bearing interval of the object's points, degrees.
    pub bearing_deg: [f32; 2],
    /// Extent across the bearing of the nearest point, metres.
    pub width_m: f32,
    /// Points, shadows included.
    pub points: u16,
    /// Shadow points among them.
    pub shadow_points: u16,
}

/// The free-space summary in JSON: `nearest_m[i]` for bearings
/// `[-180 + i·bin_deg, -180 + (i+1)·bin_deg)`, `null` where nothing was seen.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FreeSpaceJson {
    /// Width of a bin, degrees.
    pub bin_deg: f32,
    /// Nearest obstacle per bin, metres.
    pub nearest_m: Vec<Option<f32>>,
}

/// The obstacles of one frame in JSON.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ObstaclesJson {
    /// Clusters found.
    pub clusters: u16,
    /// Points within range that did not fit the output.
    pub dropped_points: u32,
    /// The points.
    pub points: Vec<PointJson>,
    /// One object per cluster with a point that is not a shadow.
    pub objects: Vec<ObjectJson>,
    /// Objects that did not fit the output.
    pub dropped_objects: u32,
    /// The free-space summary.
    pub free_space: FreeSpaceJson,
}

impl FreeSpaceJson {
    /// From the core's summary.
    pub fn from_core<const K: usize>(free_space: &FreeSpace<K>) -> Self {
        Self {
            bin_deg: 360.0 / K as f32,
            nearest_m: free_space
                .nearest_m
                .iter()
                .map(|d| d.is_finite().then_some(*d))
                .collect(),
        }
    }
}

impl ObstaclesJson {
    /// From the core's result.
    pub fn from_core<const N: usize, const K: usize>(obstacles: &Obstacles<N, K>) -> Self {
        Self {
            clusters: obstacles.clusters,
            dropped_points: obstacles.dropped_points,
            points: obstacles
                .points
                .iter()
                .map(|p| PointJson {
                    u: p.pixel.x(),
                    v: p.pixel.y(),
                    x_m: p.ground.x(),
                    y_m: p.ground.y(),
                    distance_m: p.distance_m,
                    bearing_deg: p.bearing_rad.to_degrees(),
                    cluster: p.cluster,
                    shadow: p.shadow,
                })
                .collect(),
            objects: obstacles
                .objects
                .iter()
                .map(|o| ObjectJson {
                    cluster: o.cluster,
                    nearest_m: [o.nearest.x(), o.nearest.y()],
                    distance_m: o.nearest_m,
                    bearing_deg: [o.bearing_rad.0.to_degrees(), o.bearing_rad.1.to_degrees()],
                    width_m: o.width_m,
                    points: o.points,
                    shadow_points: o.shadow_points,
                })
                .collect(),
            dropped_objects: obstacles.dropped_objects,
            free_space: FreeSpaceJson::from_core(&obstacles.free_space),
        }
    }
}

/// The green filter's thresholds in JSON, with where they came from.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct GreenJson {
    /// `fixed`, `estimated`, `held` (an earlier frame's estimate) or
    /// `fallback` (the configured thresholds, the estimate refused).
    pub source: &'static str,
    /// Why the estimate was refused (`no_ground`, `no_field_colour`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<&'static str>,
    /// The carpet's hue, OpenCV units.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_hue: Option<u8>,
    /// The carpet's share of the samples (or the best candidate's, when
    /// refused), 0 to 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub support: Option<f64>,
    /// `[h_min, h_max, s_min, s_max, v_min, v_max]`, OpenCV HSV units.
    pub thresholds: [u8; 6],
    /// The field model the green filter applied (`[green] mode = "auto"`),
    /// where the frame had one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field_model: Option<FieldModelJson>,
}

/// What the field model found on a frame.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FieldModelJson {
    /// Pixels between its cells.
    pub step: u16,
    /// Cells in all.
    pub cells: u16,
    /// Cells that are field.
    pub field_cells: u16,
    /// Regions of other colour than the seed admitted as field (sunlit or
    /// shaded carpet).
    pub admitted_regions: u16,
    /// Regions beyond the model's table, not examined.
    pub unexamined_regions: u16,
}

impl GreenJson {
    /// From the core's records.
    pub fn from_core(green: &FieldColour, field_model: Option<&FieldModelSummary>) -> Self {
        let (source, reason, peak_hue, support) = match green.source {
            GreenSource::Fixed => ("fixed", None, None, None),
            GreenSource::Estimated {
                peak_hue,
                support_permille,
            } => (
                "estimated",
                None,
                Some(peak_hue),
                Some(support_permille as f64 / 1000.0),
            ),
            GreenSource::Held { .. } => ("held", None, None, None),
            GreenSource::Fallback(Fallback::NoGround) => {
                ("fallback", Some("no_ground"), None, None)
            }
            GreenSource::Fallback(Fallback::NoFieldColour { support_permille }) => (
                "fallback",
                Some("no_field_colour"),
                None,
                Some(support_permille as f64 / 1000.0),
            ),
            GreenSource::Fallback(_) => ("fallback", None, None, None),
        };
        Self {
            source,
            reason,
            peak_hue,
            support,
            thresholds: green.thresholds.to_array(),
            field_model: field_model.map(|model| FieldModelJson {
                step: model.step,
                cells: model.cells,
                field_cells: model.field_cells,
                admitted_regions: model.admitted_regions,
                unexamined_regions: model.unexamined_regions,
            }),
        }
    }
}
