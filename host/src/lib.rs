//! # pitchvision-host
//!
//! The thin host shell around [`pitchvision_core`]: it parses files, talks to
//! cameras and the robot, calls the core and serialises the results. Nothing
//! here computes anything about pixels or geometry, except the renderer
//! ([`synth`]), a tool of its own.
//!
//! - [`args`]: parsers of command-line values that several subcommands share;
//! - [`calibrate`]: `pitchvision calibrate`, fixed green thresholds from sample frames;
//! - [`coco`]: COCO ground-truth and results files;
//! - [`camera_info`]: ROS `camera_info` YAML → [`pitchvision_core::CameraModel`];
//! - [`pose_error`]: simulated kinematics error on a pose (`eval --pose-noise`, S planes of perturbed poses);
//! - [`pose_file`]: `POSE.json` → [`pitchvision_core::CameraPose`];
//! - [`npy`]: NumPy `.npy` output;
//! - [`obstacles`]: the obstacle detector with host-sized buffers;
//! - [`maps`]: full-resolution S and L maps through the core scale grid;
//! - [`detector`]: the ONNX (RGB and RGB-S) detector through ONNX Runtime;
//! - [`image_file`]: PNG / JPEG images in, debug PNGs out;
//! - [`obstacle_config`]: the `DETECTOR.toml` settings file (obstacle detector and `[capture]`);
//! - [`eval`]: `pitchvision eval`, darknet and COCO mAP of a detector;
//! - [`report`]: JSON of the results;
//! - [`strip_threads`]: the obstacle detector's strips on threads, their
//!   rows balanced by how long each took;
//! - [`overlay`]: the debug overlay;
//! - [`capture`]: live cameras (V4L2, Aravis) and the `--source` string;
//! - [`run`]: `pitchvision run`, frames in and JSON lines out;
//! - [`synth`]: the renderer of synthetic frames with exact ground truth;
//! - [`cli`]: the `pitchvision` command line.

pub mod args;
pub mod calibrate;
pub mod camera_info;
pub mod canvas;
pub mod capture;
pub mod cli;
pub mod coco;
pub mod dataset;
pub mod detector;
pub mod eval;
pub mod image_file;
pub mod maps;
pub mod npy;
pub mod obstacle_config;
pub mod obstacles;
pub mod overlay;
pub mod pose_error;
pub mod pose_file;
pub mod report;
#[cfg(feature = "ros2")]
pub mod ros2;
pub mod run;
pub mod stage_images;
pub mod strip_threads;
pub mod synth;
pub mod view;
