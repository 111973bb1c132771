//! ROS `camera_info` YAML files, as written by `camera_calibration` and
//! OpenCV-based calibration tools:
//!
//! ```yaml
//! image_width: 1440
//! image_height: 1088
//! camera_name: blackfly
//! camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}
//! distortion_model: plumb_bob          # or equidistant, or none
//! distortion_coefficients: {rows: 1, cols: 5, data: [k1, k2, p1, p2, k3]}
//! ```
//!
//! `rectification_matrix` and `projection_matrix` are accepted and ignored
//! (pitchvision works on the raw image). A skewed camera matrix, or a model
//! other than `plumb_bob`, `equidistant` and `none`, is refused by name.

use std::path::Path;

use pitchvision_core::{CameraError, CameraModel, Distortion, Intrinsics};
use serde::{Deserialize, Serialize};

/// Why a `camera_info` file was refused.
#[derive(Debug, thiserror::Error)]
pub enum CameraInfoError {
    /// The file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The YAML is malformed or a required field is missing.
    #[error("not a valid camera_info file")]
    Yaml(#[from] YamlError),
    /// A matrix has the wrong number of elements.
    #[error("{field} must have {expected} elements, found {found}")]
    WrongLength {
        /// The field.
        field: &'static str,
        /// Elements expected.
        expected: &'static str,
        /// Elements found.
        found: usize,
    },
    /// The camera matrix has skew or a last row other than `[0, 0, 1]`.
    #[error("camera_matrix must be [fx, 0, cx, 0, fy, cy, 0, 0, 1] (no skew)")]
    NotPinhole,
    /// An unsupported distortion model.
    #[error("distortion_model {0:?} is not supported (use plumb_bob, equidistant or none)")]
    UnsupportedModel(String),
    /// The parameters are out of range.
    #[error("invalid camera parameters")]
    Camera(#[from] CameraError),
}

/// A YAML syntax or field error, with its line and column, on one line.
#[derive(Debug)]
pub struct YamlError(serde_saphyr::Error);

impl std::fmt::Display for YamlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The parser's own rendering adds a multi-line source snippet.
        write!(f, "{}", self.0.without_snippet())
    }
}

impl std::error::Error for YamlError {}

impl From<serde_saphyr::Error> for CameraInfoError {
    fn from(error: serde_saphyr::Error) -> Self {
        Self::Yaml(YamlError(error))
    }
}

/// A `rows × cols` matrix as ROS writes it.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct RosMatrix {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Row-major elements.
    pub data: Vec<f64>,
}

/// The fields of a `camera_info` file that pitchvision reads and writes.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct CameraInfo {
    /// Image width, pixels.
    pub image_width: u32,
    /// Image height, pixels.
    pub image_height: u32,
    /// Free-form name.
    #[serde(default)]
    pub camera_name: String,
    /// 3×3 intrinsic matrix.
    pub camera_matrix: RosMatrix,
    /// `plumb_bob`, `equidistant` or `none`.
    pub distortion_model: String,
    /// The coefficients, in OpenCV's order.
    pub distortion_coefficients: RosMatrix,
}

impl CameraInfo {
    /// Parses YAML text (or JSON, which YAML reads too). A frame sidecar
    /// with a `camera` member, as `pitchvision synth` writes, is read through
    /// that member.
    pub fn from_yaml(text: &str) -> Result<Self, CameraInfoError> {
        // Parsed twice: first only to see whether the document is a sidecar,
        // then into the form it has, so that errors keep their line numbers.
        let probe: SidecarProbe = serde_saphyr::from_str(text)?;
        if probe.camera.is_some() {
            let sidecar: Sidecar = serde_saphyr::from_str(text)?;
            Ok(sidecar.camera)
        } else {
            Ok(serde_saphyr::from_str(text)?)
        }
    }

    /// Reads a file.
    pub fn load(path: &Path) -> Result<Self, CameraInfoError> {
        let text = std::fs::read_to_string(path).map_err(|source| CameraInfoError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_yaml(&text)
    }

    /// The `camera_info` form of a camera model.
    pub fn from_model(model: &CameraModel, camera_name: &str) -> Self {
        let i = model.intrinsics();
        let (name, coefficients): (&str, Vec<f32>) = match *model.distortion() {
            Distortion::None => ("none", vec![]),
            Distortion::PlumbBob { k1, k2, p1, p2, k3 } => ("plumb_bob", vec![k1, k2, p1, p2, k3]),
            Distortion::Equidistant { k1, k2, k3, k4 } => ("equidistant", vec![k1, k2, k3, k4]),
        };
        let matrix = [i.fx, 0.0, i.cx, 0.0, i.fy, i.cy, 0.0, 0.0, 1.0];
        Self {
            image_width: i.width,
            image_height: i.height,
            camera_name: camera_name.to_owned(),
            camera_matrix: RosMatrix {
                rows: 3,
                cols: 3,
                data: matrix.iter().map(|v| *v as f64).collect(),
            },
            distortion_model: name.to_owned(),
            distortion_coefficients: RosMatrix {
                rows: 1,
                cols: coefficients.len(),
                data: coefficients.iter().map(|v| *v as f64).collect(),
            },
        }
    }

    /// The validated camera model.
    pub fn to_model(&self) -> Result<CameraModel, CameraInfoError> {
        let k = &self.camera_matrix.data;
        if k.len() != 9 {
            return Err(CameraInfoError::WrongLength {
                field: "camera_matrix.data",
                expected: "9",
                found: k.len(),
            });
        }
        if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
            return Err(CameraInfoError::NotPinhole);
        }
        let intrinsics = Intrinsics {
            fx: k[0] as f32,
            fy: k[4] as f32,
            cx: k[2] as f32,
            cy: k[5] as f32,
            width: self.image_width,
            height: self.image_height,
        };
        let d: Vec<f32> = self
            .distortion_coefficients
            .data
            .iter()
            .map(|v| *v as f32)
            .collect();
        let distortion = match self.distortion_model.as_str() {
            "none" | "" if d.iter().all(|c| *c == 0.0) => Distortion::None,
            "plumb_bob" => {
                // ROS writes 5; OpenCV sometimes 4 (k3 = 0).
                let wrong = || CameraInfoError::WrongLength {
                    field: "distortion_coefficients.data (plumb_bob)",
                    expected: "4 or 5",
                    found: d.len(),
                };
                match d.as_slice() {
                    [k1, k2, p1, p2] => Distortion::PlumbBob {
                        k1: *k1,
                        k2: *k2,
                        p1: *p1,
                        p2: *p2,
                        k3: 0.0,
                    },
                    [k1, k2, p1, p2, k3] => Distortion::PlumbBob {
                        k1: *k1,
                        k2: *k2,
                        p1: *p1,
                        p2: *p2,
                        k3: *k3,
                    },
                    _ => return Err(wrong()),
                }
            }
            "equidistant" => match d.as_slice() {
                [k1, k2, k3, k4] => Distortion::Equidistant {
                    k1: *k1,
                    k2: *k2,
                    k3: *k3,
                    k4: *k4,
                },
                _ => {
                    return Err(CameraInfoError::WrongLength {
                        field: "distortion_coefficients.data (equidistant)",
                        expected: "4",
                        found: d.len(),
                    })
                }
            },
            other => return Err(CameraInfoError::UnsupportedModel(other.to_owned())),
        };
        Ok(CameraModel::new(intrinsics, distortion)?)
    }

    /// YAML text in the ROS layout.
    pub fn to_yaml(&self) -> String {
        serde_saphyr::to_string(self).unwrap_or_default()
    }
}

/// Any document; says whether it has a `camera` member.
#[derive(Deserialize)]
struct SidecarProbe {
    #[serde(default)]
    camera: Option<serde::de::IgnoredAny>,
}

/// A frame sidecar, read for its camera only.
#[derive(Deserialize)]
struct Sidecar {
    camera: CameraInfo,
}

/// Reads and validates a `camera_info` file.
pub fn load_camera(path: &Path) -> Result<CameraModel, CameraInfoError> {
    CameraInfo::load(path)?.to_model()
}

#[cfg(test)]
mod tests {
    use super::*;

    const BLACKFLY: &str = "\
image_width: 1440
image_height: 1088
camera_name: blackfly
camera_matrix:
  rows: 3
  cols: 3
  data: [700.0, 0.0, 719.5, 0.0, 700.0, 543.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.28, 0.07, 0.0004, -0.0003, -0.004]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [700.0, 0.0, 719.5, 0.0, 0.0, 700.0, 543.5, 0.0, 0.0, 0.0, 1.0, 0.0]
";

    #[test]
    fn parses_a_ros_file_and_round_trips() {
        let model = CameraInfo::from_yaml(BLACKFLY).unwrap().to_model().unwrap();
        assert_eq!(model.intrinsics().cx, 719.5);
        assert_eq!(
            *model.distortion(),
            Distortion::PlumbBob {
                k1: -0.28,
                k2: 0.07,
                p1: 0.0004,
                p2: -0.0003,
                k3: -0.004
            }
        );
        let again = CameraInfo::from_yaml(&CameraInfo::from_model(&model, "x").to_yaml())
            .unwrap()
            .to_model()
            .unwrap();
        assert_eq!(model, again);
    }

    #[test]
    fn a_sidecar_is_read_through_its_camera() {
        let model = CameraInfo::from_yaml(BLACKFLY).unwrap().to_model().unwrap();
        let info = serde_json::to_value(CameraInfo::from_model(&model, "x")).unwrap();
        let sidecar = serde_json::json!({"image": "a.png", "camera": info}).to_string();
        assert_eq!(
            CameraInfo::from_yaml(&sidecar).unwrap().to_model().unwrap(),
            model
        );
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        let missing = BLACKFLY.replace("image_width: 1440\n", "");
        // The cause is the error's source, as the CLI prints the chain.
        let error = format!(
            "{:#}",
            anyhow::Error::from(CameraInfo::from_yaml(&missing).unwrap_err())
        );
        assert!(error.contains("image_width"), "{error}");
        let rational = BLACKFLY.replace("plumb_bob", "rational_polynomial");
        let error = CameraInfo::from_yaml(&rational)
            .unwrap()
            .to_model()
            .unwrap_err();
        assert!(error.to_string().contains("rational_polynomial"));
        let short = BLACKFLY.replace("[-0.28, 0.07, 0.0004, -0.0003, -0.004]", "[-0.28]");
        assert!(matches!(
            CameraInfo::from_yaml(&short).unwrap().to_model(),
            Err(CameraInfoError::WrongLength { .. })
        ));
        let skewed = BLACKFLY.replace("[700.0, 0.0, 719.5", "[700.0, 0.5, 719.5");
        assert!(matches!(
            CameraInfo::from_yaml(&skewed).unwrap().to_model(),
            Err(CameraInfoError::NotPinhole)
        ));
        let negative = BLACKFLY.replace("[700.0, 0.0, 719.5", "[-700.0, 0.0, 719.5");
        assert!(matches!(
            CameraInfo::from_yaml(&negative).unwrap().to_model(),
            Err(CameraInfoError::Camera(CameraError::NonPositiveFocalLength))
        ));
        // A non-finite number is refused by the parser, naming it.
        let nan = BLACKFLY.replace("0.07,", ".nan,");
        let error = format!(
            "{:#}",
            anyhow::Error::from(CameraInfo::from_yaml(&nan).unwrap_err())
        );
        assert!(error.contains(".nan"), "{error}");
    }
}
