//! The ONNX detector: YOLOv3-tiny with RGB or RGB-S input through ONNX
//! Runtime (the paper's second method).
//!
//! Per frame: letterbox the camera frame into the preallocated input tensor
//! (core [`letterbox_rgb`]); for RGB-S models build S at network resolution
//! from the core scale grid with the letterbox's transform (core
//! [`s_channel`]); run the session; decode the heads ([`decode`]); per-class
//! NMS; map boxes back to camera pixels and put each on the field: the ball
//! where the ray through its box centre meets the plane z = ball radius,
//! robots and posts at the bottom-centre of their box on the ground.

pub mod contract;
pub mod decode;
pub mod onnx_runtime;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use pitchvision_core::tensor::{
    letterbox_rgb, s_channel, Letterbox, LetterboxScratch, TensorError,
};
use pitchvision_core::ChannelOrder;
use pitchvision_core::{
    CameraGeometry, GridMaps, Ground, Image, Point2, ScaleGridConfig, ScaleMapError,
};
use serde::Serialize;

use crate::maps::{HostScaleGrid, RayTableCache};
use contract::{ModelContract, ModelError, OutputLayout};
use decode::{decode_outputs, non_maximum_suppression, Candidate};

/// Refinement tolerance of the S channel's grid: 3 % of S, a small error
/// next to what a network resolves (the same in training and inference, which
/// both use this code path). The grid is refined for S alone
/// ([`GridMaps::Scale`]).
pub const S_CHANNEL_TOLERANCE: f32 = 0.03;

/// Absolute error of S the S channel's grid accepts: 0.25 px/m, 1/2048 of the
/// channel's unit (near the horizon, where S tends to 0, 3 % alone would
/// split cells down to single pixels).
pub const S_CHANNEL_FLOOR_PX_PER_M: f32 = 0.25;

/// The S channel at network resolution exactly as the detector feeds it: the
/// core's scale grid for the letterbox's transform, expanded by the core's
/// [`s_channel`]. Training data takes its S from here too
/// (`pitchvision synth --s-channel`), so both sides share one code path.
///
/// It keeps the map's [`RayTable`](pitchvision_core::scale_map::RayTable) (8 bytes a network pixel, built on the
/// first frame of a camera and letterbox, about 133 000 undistortions at
/// 416×320), so the grid's refined cells on the horizon cost no
/// undistortion.
#[derive(Default)]
pub struct SChannelBuilder {
    grid: Box<HostScaleGrid>,
    scratch: Vec<u32>,
    rays: RayTableCache,
}

impl SChannelBuilder {
    /// Writes the S plane (`letterbox` target width × height values) of a
    /// frame seen with `geometry` into `out`.
    pub fn fill(
        &mut self,
        geometry: &CameraGeometry,
        letterbox: &Letterbox,
        out: &mut [f32],
    ) -> Result<(), DetectorError> {
        let (width, height) = (letterbox.width, letterbox.height);
        let transform = letterbox.map_transform()?;
        self.grid.compute(
            geometry,
            width,
            height,
            transform,
            ScaleGridConfig {
                refine_tolerance: S_CHANNEL_TOLERANCE,
                maps: GridMaps::Scale,
                scale_floor_px_per_m: S_CHANNEL_FLOOR_PX_PER_M,
                ..ScaleGridConfig::default()
            },
        )?;
        self.scratch.resize((width * height) as usize, 0);
        let rays = self
            .rays
            .get(geometry.model(), width, height, transform)?
            .view();
        s_channel(&self.grid, letterbox, Some(&rays), &mut self.scratch, out)?;
        Ok(())
    }
}

/// The NMS containment threshold of `detect` and `run` (see
/// [`DetectorConfig::containment`]). On the synthetic test split at score
/// 0.25 it removes every box nested in a stronger one of its class (28 for
/// RGB-S, 4 of them true) for a fall of 0.010 in mAP@0.5 at score 0.005,
/// which is why `eval` scores with it off by default
/// (`fixtures/models/containment_test.md`).
pub const DEFAULT_CONTAINMENT: f32 = 0.8;

/// Why a model could not be loaded or run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DetectorError {
    /// No model file at the path.
    #[error("model file {} does not exist", .0.display())]
    NoModel(PathBuf),
    /// ONNX Runtime could not be loaded.
    #[error(transparent)]
    Runtime(#[from] onnx_runtime::RuntimeError),
    /// ONNX Runtime refused the model file.
    #[error("cannot load model {}: {message}", path.display())]
    Load {
        /// The model.
        path: PathBuf,
        /// ONNX Runtime's message.
        message: String,
    },
    /// The model breaks the contract (metadata, inputs, outputs).
    #[error("model {}", path.display())]
    Contract {
        /// The model.
        path: PathBuf,
        /// What it breaks.
        #[source]
        source: ModelError,
    },
    /// A session setting or a metadata read failed (ONNX Runtime's message).
    #[error("{0}")]
    Session(String),
    /// A step of a run failed (ONNX Runtime's message).
    #[error("{step}: {message}")]
    Run {
        /// `input tensor`, `inference` or `output NAME`.
        step: String,
        /// ONNX Runtime's message.
        message: String,
    },
    /// The model gave no output of a name its contract names.
    #[error("output {0} missing")]
    MissingOutput(String),
    /// The frame, the letterbox or the S plane refused by the core.
    #[error(transparent)]
    Tensor(#[from] TensorError),
    /// The scale grid of the S channel refused the camera or the pose.
    #[error(transparent)]
    ScaleMap(#[from] ScaleMapError),
}

fn ort_error(error: impl std::fmt::Display) -> DetectorError {
    DetectorError::Session(error.to_string())
}

/// Radius of the RoboCup Humanoid KidSize ball, metres (the ball the
/// renderer draws): where a model that does not say places balls.
pub const KIDSIZE_BALL_RADIUS_M: f32 = 0.11;

/// Settings of the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorConfig {
    /// Minimum objectness × class probability.
    pub confidence: f32,
    /// NMS overlap above which the weaker box of a class is dropped.
    pub iou: f32,
    /// Share of the smaller box inside a stronger box of its class above
    /// which it is dropped too (1 turns the rule off); see
    /// [`decode::non_maximum_suppression`].
    pub containment: f32,
    /// ONNX Runtime intra-op threads (default: the machine's cores).
    pub threads: usize,
    /// Ball radius for placing balls on the field, metres; `None`: the
    /// model's `pitchvision.ball_radius_m`, else [`KIDSIZE_BALL_RADIUS_M`].
    pub ball_radius_m: Option<f32>,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            confidence: 0.25,
            iou: 0.45,
            containment: DEFAULT_CONTAINMENT,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            ball_radius_m: None,
        }
    }
}

/// One detection.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Detection {
    /// Class name.
    pub class: String,
    /// Class id.
    pub class_id: usize,
    /// Objectness × class probability.
    pub score: f32,
    /// Box in camera pixels, edge coordinates `[x0, y0, x1, y1]`.
    pub bbox: [f32; 4],
    /// Ground position (robot frame, metres), if the box's reference pixel
    /// is below the horizon.
    pub ground_m: Option<[f32; 2]>,
    /// Distance from the robot, metres.
    pub distance_m: Option<f32>,
    /// Bearing, degrees, counter-clockwise from forward.
    pub bearing_deg: Option<f32>,
}

/// Milliseconds per stage of one frame.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct StageTimes {
    /// Letterbox into the input tensor.
    pub preprocess_ms: f64,
    /// S channel (RGB-S models).
    pub s_channel_ms: f64,
    /// ONNX Runtime.
    pub inference_ms: f64,
    /// Head decoding.
    pub decode_ms: f64,
    /// Non-maximum suppression and placing on the field.
    pub nms_ms: f64,
}

/// A loaded model with its buffers, reused frame after frame.
pub struct Detector {
    session: ort::session::Session,
    contract: ModelContract,
    config: DetectorConfig,
    input: Vec<f32>,
    s_channel: SChannelBuilder,
    columns: Vec<u32>,
    column_weights: Vec<u16>,
    rows: Vec<u32>,
    row_weights: Vec<u16>,
    /// One camera row blended vertically (grows once to the camera's width).
    blended: Vec<u16>,
    candidates: Vec<Candidate>,
}

fn shape_of(dtype: &ort::value::ValueType) -> Vec<i64> {
    match dtype {
        ort::value::ValueType::Tensor { shape, .. } => shape.to_vec(),
        _ => Vec::new(),
    }
}

impl Detector {
    /// Loads and checks a model; a model that breaks the contract is refused.
    pub fn load(path: &Path, config: DetectorConfig) -> Result<Self, DetectorError> {
        if !path.is_file() {
            return Err(DetectorError::NoModel(path.to_owned()));
        }
        let environment = onnx_runtime::environment()?;
        let session = ort::session::Session::builder(environment)
            .map_err(ort_error)?
            .with_intra_threads(config.threads.max(1))
            .map_err(ort_error)?
            // Idle ORT threads would otherwise spin after each run and steal
            // the cores from the next frame's pre-processing.
            .with_intra_op_spinning(false)
            .map_err(ort_error)?
            .commit_from_file(path)
            .map_err(|e| DetectorError::Load {
                path: path.to_owned(),
                message: e.to_string(),
            })?;
        let metadata = session.metadata().map_err(ort_error)?;
        let mut props = HashMap::new();
        for key in metadata.custom_keys().map_err(ort_error)? {
            if let Some(value) = metadata.custom(&key) {
                props.insert(key, value);
            }
        }
        drop(metadata);
        let inputs: Vec<contract::TensorInfo> = session
            .inputs()
            .iter()
            .map(|o| (o.name().to_owned(), shape_of(o.dtype())))
            .collect();
        let outputs: Vec<contract::TensorInfo> = session
            .outputs()
            .iter()
            .map(|o| (o.name().to_owned(), shape_of(o.dtype())))
            .collect();
        let contract = ModelContract::check(&props, &inputs, &outputs).map_err(|source| {
            DetectorError::Contract {
                path: path.to_owned(),
                source,
            }
        })?;
        let plane = contract.width * contract.height;
        Ok(Self {
            session,
            input: vec![0.0; contract.channels * plane],
            s_channel: SChannelBuilder::default(),
            columns: vec![0; contract.width],
            column_weights: vec![0; contract.width],
            rows: vec![0; contract.height],
            row_weights: vec![0; contract.height],
            blended: Vec::new(),
            candidates: Vec::new(),
            contract,
            config,
        })
    }

    /// The model's contract.
    pub fn contract(&self) -> &ModelContract {
        &self.contract
    }

    /// The radius at which a detected ball's centre is placed above the
    /// field: the configured one, the model's, or the KidSize ball's.
    pub fn ball_radius_m(&self) -> f32 {
        self.config
            .ball_radius_m
            .or(self.contract.ball_radius_m)
            .unwrap_or(KIDSIZE_BALL_RADIUS_M)
    }

    /// Runs the network on an input tensor (`channels · height · width`,
    /// planar); returns each output's values in output order.
    pub fn infer(&mut self, input: &[f32]) -> Result<Vec<Vec<f32>>, DetectorError> {
        let c = &self.contract;
        let tensor = ort::value::TensorRef::from_array_view((
            [1usize, c.channels, c.height, c.width],
            input,
        ))
        .map_err(|e| DetectorError::Run {
            step: "input tensor".into(),
            message: e.to_string(),
        })?;
        let names: Vec<String> = match &c.layout {
            OutputLayout::Heads(heads) => heads.iter().map(|h| h.output.clone()).collect(),
            OutputLayout::Decoded(name) => vec![name.clone()],
        };
        let outputs = self
            .session
            .run(ort::inputs!["images" => tensor])
            .map_err(|e| DetectorError::Run {
                step: "inference".into(),
                message: e.to_string(),
            })?;
        names
            .iter()
            .map(|name| {
                let value = outputs
                    .get(name.as_str())
                    .ok_or_else(|| DetectorError::MissingOutput(name.clone()))?;
                let (_, data) =
                    value
                        .try_extract_tensor::<f32>()
                        .map_err(|e| DetectorError::Run {
                            step: format!("output {name}"),
                            message: e.to_string(),
                        })?;
                Ok(data.to_vec())
            })
            .collect()
    }

    /// Detects objects in one frame seen with `geometry`.
    pub fn detect<C: AsRef<[u8]>>(
        &mut self,
        frame: &Image<C, u8>,
        order: ChannelOrder,
        geometry: &CameraGeometry,
    ) -> Result<(Vec<Detection>, StageTimes), DetectorError> {
        let mut times = StageTimes::default();
        let (cw, ch) = (self.contract.width as u32, self.contract.height as u32);
        let letterbox = Letterbox::new(frame.width(), frame.height(), cw, ch)?;
        let start = Instant::now();
        let row_values = 3 * frame.width() as usize;
        if self.blended.len() < row_values {
            self.blended.resize(row_values, 0);
        }
        let scratch = LetterboxScratch {
            columns: &mut self.columns,
            column_weights: &mut self.column_weights,
            rows: &mut self.rows,
            row_weights: &mut self.row_weights,
            blended: &mut self.blended,
        };
        letterbox_rgb(frame, order, &letterbox, scratch, &mut self.input)?;
        times.preprocess_ms = start.elapsed().as_secs_f64() * 1e3;
        if let Some(k) = self.contract.s_plane {
            // RGB-S appends S; RBS writes it over the green plane.
            let start = Instant::now();
            let plane = (cw * ch) as usize;
            self.s_channel.fill(
                geometry,
                &letterbox,
                &mut self.input[k * plane..(k + 1) * plane],
            )?;
            times.s_channel_ms = start.elapsed().as_secs_f64() * 1e3;
        }
        let start = Instant::now();
        let input = std::mem::take(&mut self.input);
        let outputs = self.infer(&input);
        self.input = input;
        let outputs = outputs?;
        times.inference_ms = start.elapsed().as_secs_f64() * 1e3;
        let start = Instant::now();
        let broken = decode_outputs(
            &self.contract.layout,
            &outputs,
            self.contract.classes.len(),
            self.config.confidence,
            &mut self.candidates,
        );
        if broken > 0 {
            log::warn!(
                "the model gave {broken} confident boxes that are not boxes (NaN, infinite or \
                 of negative size); left out"
            );
        }
        times.decode_ms = start.elapsed().as_secs_f64() * 1e3;
        let start = Instant::now();
        non_maximum_suppression(
            &mut self.candidates,
            self.config.iou,
            self.config.containment,
        );
        let detections = self
            .candidates
            .iter()
            .map(|c| self.place(c, &letterbox, geometry))
            .collect();
        times.nms_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok((detections, times))
    }

    fn place(
        &self,
        candidate: &Candidate,
        letterbox: &Letterbox,
        geometry: &CameraGeometry,
    ) -> Detection {
        let bbox =
            letterbox.box_to_camera([candidate.x0, candidate.y0, candidate.x1, candidate.y1]);
        let class = self.contract.classes[candidate.class].clone();
        // Pixel-centre coordinates are edge coordinates − 0.5.
        let centre_u = (bbox[0] + bbox[2]) / 2.0 - 0.5;
        let ground = if class == "ball" {
            let centre = Point2::new(centre_u, (bbox[1] + bbox[3]) / 2.0 - 0.5);
            geometry.pixel_to_plane(centre, self.ball_radius_m()).ok()
        } else {
            geometry
                .pixel_to_ground(Point2::new(centre_u, bbox[3] - 0.5))
                .ok()
        };
        let ground_m = ground.map(|g| [g.x(), g.y()]);
        let polar = ground_m.map(|[x, y]| Point2::<Ground>::new(x, y).polar());
        Detection {
            class,
            class_id: candidate.class,
            score: candidate.score,
            bbox,
            distance_m: polar.map(|p| p.distance_m),
            bearing_deg: polar.map(|p| p.bearing_rad.to_degrees()),
            ground_m,
        }
    }
}
