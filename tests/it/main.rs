//! The integration tests, one binary of modules (one link, not one per
//! file): each module tests one part through the public crates, the
//! `pitchvision` binary or the bundled fixtures, against independent
//! references (OpenCV, pycocotools, analytic values, brute force).
//!
//! The Aravis fake-camera test stays a binary of its own
//! (`host/tests/aravis_fake_camera.rs`): fake GigE cameras on one port must
//! not run beside other tests.

mod architecture;
mod calibrate_cli;
mod dataset_cli;
mod detector;
mod error_messages;
mod eval_real;
mod eval_reference;
mod hsv_reference;
mod obstacles_cli;
mod obstacles_pipeline;
mod obstacles_rows;
mod obstacles_threads;
mod opencv_reference;
mod raw_reference;
mod real_frames;
mod run_replay;
mod scale_map_cli;
mod synth;
mod trained_models;
