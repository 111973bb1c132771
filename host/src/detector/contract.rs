//! The model contract: what an ONNX detector must declare, checked once at
//! load time so that a wrong model is refused with a clear message instead of
//! producing nonsense.
//!
//! - input `images`, `[1, C, H, W]`, `C` = 3 (RGB) or 4 (RGB-S), `H` and `W`
//!   multiples of 32;
//! - outputs: the raw YOLOv3-tiny heads (`pitchvision.output = yolo_heads`),
//!   each `[1, 3·(5 + classes), H/stride, W/stride]`, or one decoded
//!   `[1, N, 5 + classes]` tensor (`decoded`: centre x, y, width, height in
//!   input pixels, objectness, class scores, all already activated);
//! - metadata: `pitchvision.version` = 1, `pitchvision.classes`
//!   (comma-separated names), `pitchvision.anchors` (per head `w,h,w,h,w,h`,
//!   heads separated by `;`, in output order), `pitchvision.strides`,
//!   `pitchvision.input` = `rgb01-letterbox` (planes R, G, B and, with 4
//!   channels, S) or `rsb01-letterbox` (3 planes R, S, B: green replaced by
//!   S), `pitchvision.s_channel` (the core's [`S_CHANNEL_VERSION`] when a
//!   plane is S, `none` for RGB); optional:
//!   `pitchvision.distractors_max` (a count, or `unknown`: how many
//!   unlabelled distractor balls a training frame held at most) and
//!   `pitchvision.ball_radius_m` (the radius of the ball it was trained on,
//!   metres: where a detected ball's centre is placed above the field).

use std::collections::HashMap;

use pitchvision_core::tensor::S_CHANNEL_VERSION;

/// Why a model was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    /// The input is not `images` `[1, 3|4, H, W]`.
    #[error("model input must be \"images\" of shape [1, 3 or 4, H, W] with H, W multiples of 32; found {0}")]
    BadInput(String),
    /// A metadata key is missing.
    #[error("model metadata lacks {0:?}: export it with the pitchvision metadata (see host/src/detector/contract.rs)")]
    MissingMetadata(&'static str),
    /// A metadata value is malformed or inconsistent.
    #[error("model metadata {key:?} is invalid: {reason}")]
    BadMetadata {
        /// The key.
        key: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An output has the wrong name or shape.
    #[error("model output {name:?} must have shape {expected}, found {found}")]
    BadOutput {
        /// Output name.
        name: String,
        /// Expected shape.
        expected: String,
        /// Found shape.
        found: String,
    },
}

/// A tensor's name and shape (-1 for a dynamic dimension).
pub type TensorInfo = (String, Vec<i64>);

/// How the network's outputs are laid out.
#[derive(Clone, Debug, PartialEq)]
pub enum OutputLayout {
    /// Raw YOLO heads, one per entry.
    Heads(Vec<Head>),
    /// One decoded `[1, N, 5 + classes]` tensor with this output name.
    Decoded(String),
}

/// One YOLO head.
#[derive(Clone, Debug, PartialEq)]
pub struct Head {
    /// Output name.
    pub output: String,
    /// Input pixels per grid cell.
    pub stride: usize,
    /// Anchor (width, height) in input pixels, three per head.
    pub anchors: [(f32, f32); 3],
    /// Grid width.
    pub grid_width: usize,
    /// Grid height.
    pub grid_height: usize,
}

/// A validated model contract.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelContract {
    /// 3 (RGB, RBS) or 4 (RGB-S).
    pub channels: usize,
    /// The input plane that carries S: 3 for RGB-S, 1 for RBS (green
    /// replaced by S), `None` for RGB.
    pub s_plane: Option<usize>,
    /// Input width, pixels.
    pub width: usize,
    /// Input height, pixels.
    pub height: usize,
    /// Class names in id order.
    pub classes: Vec<String>,
    /// The outputs.
    pub layout: OutputLayout,
    /// Unlabelled distractor balls a training frame held at most
    /// (`pitchvision.distractors_max`, optional; `None` when the model does
    /// not say).
    pub distractors_max: Option<u32>,
    /// Radius of the ball the model was trained on, metres
    /// (`pitchvision.ball_radius_m`, optional).
    pub ball_radius_m: Option<f32>,
}

fn shape_text(shape: &[i64]) -> String {
    format!("{shape:?}")
}

fn get<'a>(
    metadata: &'a HashMap<String, String>,
    key: &'static str,
) -> Result<&'a str, ModelError> {
    metadata
        .get(key)
        .map(String::as_str)
        .ok_or(ModelError::MissingMetadata(key))
}

fn bad(key: &'static str, reason: impl Into<String>) -> ModelError {
    ModelError::BadMetadata {
        key,
        reason: reason.into(),
    }
}

impl ModelContract {
    /// Checks a model's metadata and input/output shapes (`name`, dims; -1 for
    /// a dynamic dimension) against the contract.
    pub fn check(
        metadata: &HashMap<String, String>,
        inputs: &[TensorInfo],
        outputs: &[TensorInfo],
    ) -> Result<Self, ModelError> {
        let (channels, height, width) = match inputs {
            [(name, shape)] if name == "images" => match shape.as_slice() {
                [1, c @ (3 | 4), h, w] if *h > 0 && *w > 0 && h % 32 == 0 && w % 32 == 0 => {
                    (*c as usize, *h as usize, *w as usize)
                }
                _ => {
                    return Err(ModelError::BadInput(format!(
                        "{name} {}",
                        shape_text(shape)
                    )))
                }
            },
            _ => {
                let found: Vec<String> = inputs
                    .iter()
                    .map(|(n, s)| format!("{n} {}", shape_text(s)))
                    .collect();
                return Err(ModelError::BadInput(found.join(", ")));
            }
        };
        if get(metadata, "pitchvision.version")? != "1" {
            return Err(bad("pitchvision.version", "only version 1 is known"));
        }
        let classes: Vec<String> = get(metadata, "pitchvision.classes")?
            .split(',')
            .map(|c| c.trim().to_owned())
            .filter(|c| !c.is_empty())
            .collect();
        if classes.is_empty() {
            return Err(bad("pitchvision.classes", "no class names"));
        }
        let s_plane = match (get(metadata, "pitchvision.input")?, channels) {
            ("rgb01-letterbox", 4) => Some(3),
            ("rgb01-letterbox", _) => None,
            ("rsb01-letterbox", 3) => Some(1),
            ("rsb01-letterbox", _) => {
                return Err(bad(
                    "pitchvision.input",
                    format!("\"rsb01-letterbox\" needs 3 input channels, the model has {channels}"),
                ))
            }
            (other, _) => {
                return Err(bad(
                    "pitchvision.input",
                    format!(
                        "{other:?}; only \"rgb01-letterbox\" and \"rsb01-letterbox\" are supported"
                    ),
                ))
            }
        };
        let s_channel = get(metadata, "pitchvision.s_channel")?;
        let expected_s = if s_plane.is_some() {
            S_CHANNEL_VERSION
        } else {
            "none"
        };
        if s_channel != expected_s {
            return Err(bad(
                "pitchvision.s_channel",
                format!("{s_channel:?} with {channels} input channels; this build computes {expected_s:?}"),
            ));
        }
        let per_cell = 3 * (5 + classes.len()) as i64;
        let layout = match get(metadata, "pitchvision.output")? {
            "yolo_heads" => {
                let strides: Vec<usize> = get(metadata, "pitchvision.strides")?
                    .split(',')
                    .map(|s| {
                        s.trim().parse().map_err(|_| {
                            bad("pitchvision.strides", format!("{s:?} is not a number"))
                        })
                    })
                    .collect::<Result<_, _>>()?;
                let anchor_groups: Vec<&str> =
                    get(metadata, "pitchvision.anchors")?.split(';').collect();
                if strides.len() != outputs.len() || anchor_groups.len() != outputs.len() {
                    return Err(bad(
                        "pitchvision.strides",
                        format!(
                            "{} strides and {} anchor groups for {} outputs",
                            strides.len(),
                            anchor_groups.len(),
                            outputs.len()
                        ),
                    ));
                }
                let mut heads = Vec::new();
                for (((name, shape), stride), group) in
                    outputs.iter().zip(&strides).zip(&anchor_groups)
                {
                    let values: Vec<f32> = group
                        .split(',')
                        .map(|v| {
                            v.trim()
                                .parse::<f32>()
                                .ok()
                                .filter(|v| v.is_finite() && *v > 0.0)
                        })
                        .collect::<Option<_>>()
                        .ok_or_else(|| {
                            bad(
                                "pitchvision.anchors",
                                format!("{group:?} is not six positive numbers"),
                            )
                        })?;
                    let [w0, h0, w1, h1, w2, h2] = values[..] else {
                        return Err(bad(
                            "pitchvision.anchors",
                            format!("{group:?} is not six numbers"),
                        ));
                    };
                    if *stride == 0 || height % stride != 0 || width % stride != 0 {
                        return Err(bad(
                            "pitchvision.strides",
                            format!("{stride} does not divide {width}×{height}"),
                        ));
                    }
                    let (gh, gw) = ((height / stride) as i64, (width / stride) as i64);
                    if shape.as_slice() != [1, per_cell, gh, gw] {
                        return Err(ModelError::BadOutput {
                            name: name.clone(),
                            expected: shape_text(&[1, per_cell, gh, gw]),
                            found: shape_text(shape),
                        });
                    }
                    heads.push(Head {
                        output: name.clone(),
                        stride: *stride,
                        anchors: [(w0, h0), (w1, h1), (w2, h2)],
                        grid_width: gw as usize,
                        grid_height: gh as usize,
                    });
                }
                OutputLayout::Heads(heads)
            }
            "decoded" => match outputs {
                [(name, shape)]
                    if shape.len() == 3
                        && shape[0] == 1
                        && shape[2] == 5 + classes.len() as i64 =>
                {
                    OutputLayout::Decoded(name.clone())
                }
                _ => {
                    let found: Vec<String> = outputs
                        .iter()
                        .map(|(n, s)| format!("{n} {}", shape_text(s)))
                        .collect();
                    return Err(ModelError::BadOutput {
                        name: "decoded".into(),
                        expected: format!("[1, N, {}]", 5 + classes.len()),
                        found: found.join(", "),
                    });
                }
            },
            other => {
                return Err(bad(
                    "pitchvision.output",
                    format!("{other:?}; use yolo_heads or decoded"),
                ))
            }
        };
        let distractors_max = match metadata.get("pitchvision.distractors_max") {
            None => None,
            Some(value) if value == "unknown" => None,
            Some(value) => Some(value.parse::<u32>().map_err(|_| {
                bad(
                    "pitchvision.distractors_max",
                    format!("{value:?} is not a count"),
                )
            })?),
        };
        let ball_radius_m = match metadata.get("pitchvision.ball_radius_m") {
            None => None,
            Some(value) => Some(
                value
                    .parse::<f32>()
                    .ok()
                    .filter(|r| r.is_finite() && *r > 0.0 && *r < 1.0)
                    .ok_or_else(|| {
                        bad(
                            "pitchvision.ball_radius_m",
                            format!("{value:?} is not a radius in metres (0 to 1)"),
                        )
                    })?,
            ),
        };
        Ok(Self {
            channels,
            s_plane,
            width,
            height,
            classes,
            layout,
            distractors_max,
            ball_radius_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metadata(channels: usize) -> HashMap<String, String> {
        [
            ("pitchvision.version", "1"),
            ("pitchvision.classes", "ball,goalpost,robot"),
            (
                "pitchvision.anchors",
                "81,82,135,169,344,319;10,14,23,27,37,58",
            ),
            ("pitchvision.strides", "32,16"),
            ("pitchvision.input", "rgb01-letterbox"),
            (
                "pitchvision.s_channel",
                if channels == 4 {
                    S_CHANNEL_VERSION
                } else {
                    "none"
                },
            ),
            ("pitchvision.output", "yolo_heads"),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v.to_owned()))
        .collect()
    }

    fn io(channels: i64) -> (Vec<TensorInfo>, Vec<TensorInfo>) {
        (
            vec![("images".into(), vec![1, channels, 320, 416])],
            vec![
                ("head_32".into(), vec![1, 24, 10, 13]),
                ("head_16".into(), vec![1, 24, 20, 26]),
            ],
        )
    }

    #[test]
    fn a_valid_contract() {
        let (inputs, outputs) = io(4);
        let contract = ModelContract::check(&metadata(4), &inputs, &outputs).unwrap();
        assert_eq!(
            (contract.channels, contract.width, contract.height),
            (4, 416, 320)
        );
        let OutputLayout::Heads(heads) = contract.layout else {
            panic!()
        };
        assert_eq!(heads[1].anchors[0], (10.0, 14.0));
        assert_eq!((heads[0].grid_width, heads[0].grid_height), (13, 10));
    }

    #[test]
    fn the_s_plane_follows_the_input_layout() {
        let plane = |m: &HashMap<String, String>, c| {
            let (inputs, outputs) = io(c);
            ModelContract::check(m, &inputs, &outputs).map(|k| k.s_plane)
        };
        assert_eq!(plane(&metadata(4), 4), Ok(Some(3)));
        assert_eq!(plane(&metadata(3), 3), Ok(None));
        let mut rbs = metadata(4);
        rbs.insert("pitchvision.input".into(), "rsb01-letterbox".into());
        assert_eq!(plane(&rbs, 3), Ok(Some(1)));
        // RBS has three planes, and one of them is S.
        assert!(matches!(
            plane(&rbs, 4),
            Err(ModelError::BadMetadata {
                key: "pitchvision.input",
                ..
            })
        ));
        rbs.insert("pitchvision.s_channel".into(), "none".into());
        assert!(matches!(
            plane(&rbs, 3),
            Err(ModelError::BadMetadata {
                key: "pitchvision.s_channel",
                ..
            })
        ));
        let mut other = metadata(3);
        other.insert("pitchvision.input".into(), "bgr255".into());
        assert!(matches!(
            plane(&other, 3),
            Err(ModelError::BadMetadata {
                key: "pitchvision.input",
                ..
            })
        ));
    }

    #[test]
    fn inconsistent_models_are_refused() {
        let (inputs, outputs) = io(4);
        // A 4-channel model that claims no S channel.
        assert!(matches!(
            ModelContract::check(&metadata(3), &inputs, &outputs),
            Err(ModelError::BadMetadata {
                key: "pitchvision.s_channel",
                ..
            })
        ));
        let mut m = metadata(4);
        m.remove("pitchvision.anchors");
        assert_eq!(
            ModelContract::check(&m, &inputs, &outputs),
            Err(ModelError::MissingMetadata("pitchvision.anchors"))
        );
        let (bad_inputs, _) = io(5);
        assert!(matches!(
            ModelContract::check(&metadata(4), &bad_inputs, &outputs),
            Err(ModelError::BadInput(_))
        ));
        let wrong = vec![
            ("head_32".into(), vec![1, 20, 10, 13]),
            ("head_16".into(), vec![1, 24, 20, 26]),
        ];
        assert!(matches!(
            ModelContract::check(&metadata(4), &inputs, &wrong),
            Err(ModelError::BadOutput { .. })
        ));
        let mut m = metadata(4);
        m.insert(
            "pitchvision.anchors".into(),
            "81,82;10,14,23,27,37,58".into(),
        );
        assert!(matches!(
            ModelContract::check(&m, &inputs, &outputs),
            Err(ModelError::BadMetadata { .. })
        ));
    }

    #[test]
    fn the_ball_radius_is_optional_and_checked() {
        let (inputs, outputs) = io(4);
        let plain = ModelContract::check(&metadata(4), &inputs, &outputs).unwrap();
        assert_eq!(plain.ball_radius_m, None);
        let mut m = metadata(4);
        m.insert("pitchvision.ball_radius_m".into(), "0.05".into());
        let spl = ModelContract::check(&m, &inputs, &outputs).unwrap();
        assert_eq!(spl.ball_radius_m, Some(0.05));
        for bad in ["-0.1", "nan", "3", "ten cm"] {
            m.insert("pitchvision.ball_radius_m".into(), bad.into());
            assert!(
                matches!(
                    ModelContract::check(&m, &inputs, &outputs),
                    Err(ModelError::BadMetadata {
                        key: "pitchvision.ball_radius_m",
                        ..
                    })
                ),
                "{bad}"
            );
        }
    }
}
