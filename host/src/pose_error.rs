//! Deterministic camera-pose errors for `pitchvision eval`: the pose of every
//! test frame shifted before the S channel is built (and the detections are
//! placed), to measure how the RGB-S detector degrades when the robot's
//! kinematics are off. A walking humanoid's pose carries several degrees of
//! error (calibration, IMU drift, the gait's pitch swing).
//!
//! Fixed offsets apply to every frame; seeded Gaussian noise is drawn per
//! frame from the seed and the frame's index in the split, so a run is
//! repeatable and two models see the same errors. The yaw and the camera's
//! horizontal position are kept.
//!
//! The same errors build perturbed S planes for training
//! (`pitchvision dataset s-planes --pose-copies K`), so a model can learn
//! to tolerate them.

use clap::Args;
use pitchvision_core::CameraPose;
use serde::Serialize;

use crate::synth::rng::Rng;

/// The errors added to each frame's pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PoseError {
    /// Added to the pitch of every frame, degrees (positive: more down).
    pub pitch_deg: f32,
    /// Added to the roll, degrees.
    pub roll_deg: f32,
    /// Multiplies the camera height.
    pub height_scale: f32,
    /// Per-frame Gaussian noise: its seed and standard deviations.
    pub noise: Option<PoseNoise>,
}

/// Per-frame Gaussian pose noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PoseNoise {
    /// Seed of the draws (with the frame's index).
    pub seed: u64,
    /// Standard deviation of the pitch error, degrees.
    pub pitch_sigma_deg: f32,
    /// Standard deviation of the roll error, degrees.
    pub roll_sigma_deg: f32,
    /// Standard deviation of the height error, metres.
    pub height_sigma_m: f32,
    /// Standard deviation of the height error as a share of the frame's
    /// height (added to `height_sigma_m`; one draw scales both).
    pub height_sigma_rel: f32,
}

/// The command-line flags of a [`PoseError`] (`eval`, `dataset s-planes`).
#[derive(Clone, Debug, Args)]
pub struct PoseErrorArgs {
    /// Pose error: added to every frame's pitch before S is built, degrees.
    #[arg(long, default_value_t = 0.0)]
    pub pitch_error_deg: f32,
    /// Pose error: added to every frame's roll, degrees.
    #[arg(long, default_value_t = 0.0)]
    pub roll_error_deg: f32,
    /// Pose error: multiplies every frame's camera height.
    #[arg(long, default_value_t = 1.0)]
    pub height_scale: f32,
    /// Pose error: seed of per-frame Gaussian noise (with the sigmas below).
    #[arg(long)]
    pub pose_noise_seed: Option<u64>,
    /// Standard deviation of the per-frame pitch noise, degrees.
    #[arg(long, default_value_t = 0.0, requires = "pose_noise_seed")]
    pub pitch_sigma_deg: f32,
    /// Standard deviation of the per-frame roll noise, degrees.
    #[arg(long, default_value_t = 0.0, requires = "pose_noise_seed")]
    pub roll_sigma_deg: f32,
    /// Standard deviation of the per-frame height noise, metres.
    #[arg(long, default_value_t = 0.0, requires = "pose_noise_seed")]
    pub height_sigma_m: f32,
    /// Standard deviation of the per-frame height noise, as a share of the
    /// height (0.05: 5 %).
    #[arg(long, default_value_t = 0.0, requires = "pose_noise_seed")]
    pub height_sigma_rel: f32,
}

impl PoseErrorArgs {
    /// The error the flags describe (not yet checked: [`PoseError::check`]).
    pub fn pose_error(&self) -> PoseError {
        PoseError {
            pitch_deg: self.pitch_error_deg,
            roll_deg: self.roll_error_deg,
            height_scale: self.height_scale,
            noise: self.pose_noise_seed.map(|seed| PoseNoise {
                seed,
                pitch_sigma_deg: self.pitch_sigma_deg,
                roll_sigma_deg: self.roll_sigma_deg,
                height_sigma_m: self.height_sigma_m,
                height_sigma_rel: self.height_sigma_rel,
            }),
        }
    }
}

impl PoseError {
    /// No error.
    pub const NONE: Self = Self {
        pitch_deg: 0.0,
        roll_deg: 0.0,
        height_scale: 1.0,
        noise: None,
    };

    /// Whether it changes any pose.
    pub fn is_none(&self) -> bool {
        self.pitch_deg == 0.0
            && self.roll_deg == 0.0
            && self.height_scale == 1.0
            && self.noise.is_none()
    }

    /// Whether every number is finite, the scale positive and the
    /// deviations not negative.
    pub fn check(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.pitch_deg.is_finite() && self.roll_deg.is_finite(),
            "pose error angles must be finite"
        );
        anyhow::ensure!(
            self.height_scale.is_finite() && self.height_scale > 0.0,
            "--height-scale must be a positive number, not {}",
            self.height_scale
        );
        if let Some(noise) = self.noise {
            for (name, sigma) in [
                ("--pitch-sigma-deg", noise.pitch_sigma_deg),
                ("--roll-sigma-deg", noise.roll_sigma_deg),
                ("--height-sigma-m", noise.height_sigma_m),
                ("--height-sigma-rel", noise.height_sigma_rel),
            ] {
                anyhow::ensure!(
                    sigma.is_finite() && sigma >= 0.0,
                    "{name} must be a non-negative number, not {sigma}"
                );
            }
        }
        Ok(())
    }

    /// `pose` with the error of frame `index` added.
    pub fn apply(&self, pose: &CameraPose, index: usize) -> anyhow::Result<CameraPose> {
        if self.is_none() {
            return Ok(*pose);
        }
        let (yaw, pitch, roll) = pose.angles();
        let (mut pitch_deg, mut roll_deg) = (
            pitch.to_degrees() + self.pitch_deg,
            roll.to_degrees() + self.roll_deg,
        );
        let mut height = pose.height_m() * self.height_scale;
        if let Some(noise) = self.noise {
            let mut rng = Rng::new(noise.seed).derive(index as u64);
            pitch_deg += noise.pitch_sigma_deg * rng.normal();
            roll_deg += noise.roll_sigma_deg * rng.normal();
            let sigma = noise.height_sigma_m + noise.height_sigma_rel * height;
            height += sigma * rng.normal();
        }
        let turned = CameraPose::from_height_and_angles(
            height,
            yaw,
            pitch_deg.to_radians(),
            roll_deg.to_radians(),
        )?;
        let mut translation = pose.camera_to_ground().translation();
        translation.z = height;
        Ok(CameraPose::from_transform(
            turned.camera_to_ground().rotation(),
            translation,
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_move_pitch_roll_and_height_and_keep_the_rest() {
        let pose = CameraPose::from_height_and_angles(0.5, 0.3, 0.4, -0.05).unwrap();
        let error = PoseError {
            pitch_deg: 5.0,
            roll_deg: -2.0,
            height_scale: 2.0,
            noise: None,
        };
        let moved = error.apply(&pose, 7).unwrap();
        let (yaw, pitch, roll) = moved.angles();
        assert!((yaw - 0.3).abs() < 1e-5);
        assert!((pitch - (0.4 + 5f32.to_radians())).abs() < 1e-5);
        assert!((roll - (-0.05 - 2f32.to_radians())).abs() < 1e-5);
        assert!((moved.height_m() - 1.0).abs() < 1e-6);
        assert_eq!(PoseError::NONE.apply(&pose, 7).unwrap(), pose);
    }

    #[test]
    fn noise_is_repeatable_per_frame_and_of_its_deviation() {
        let pose = CameraPose::from_height_and_angles(0.5, 0.0, 0.5, 0.0).unwrap();
        let error = PoseError {
            noise: Some(PoseNoise {
                seed: 3,
                pitch_sigma_deg: 2.0,
                roll_sigma_deg: 0.0,
                height_sigma_m: 0.0,
                height_sigma_rel: 0.0,
            }),
            ..PoseError::NONE
        };
        assert_eq!(
            error.apply(&pose, 1).unwrap(),
            error.apply(&pose, 1).unwrap()
        );
        assert_ne!(
            error.apply(&pose, 1).unwrap(),
            error.apply(&pose, 2).unwrap()
        );
        let errors: Vec<f32> = (0..2000)
            .map(|i| (error.apply(&pose, i).unwrap().angles().1 - 0.5).to_degrees())
            .collect();
        let mean = errors.iter().sum::<f32>() / errors.len() as f32;
        let sd =
            (errors.iter().map(|e| (e - mean).powi(2)).sum::<f32>() / errors.len() as f32).sqrt();
        assert!(
            mean.abs() < 0.15 && (sd - 2.0).abs() < 0.15,
            "mean {mean}, sd {sd}"
        );
    }

    #[test]
    fn relative_height_noise_scales_with_the_height() {
        let pose = CameraPose::from_height_and_angles(0.8, 0.0, 0.5, 0.0).unwrap();
        let error = PoseError {
            noise: Some(PoseNoise {
                seed: 4,
                pitch_sigma_deg: 0.0,
                roll_sigma_deg: 0.0,
                height_sigma_m: 0.0,
                height_sigma_rel: 0.05,
            }),
            ..PoseError::NONE
        };
        let heights: Vec<f32> = (0..2000)
            .map(|i| error.apply(&pose, i).unwrap().height_m())
            .collect();
        let mean = heights.iter().sum::<f32>() / heights.len() as f32;
        let sd =
            (heights.iter().map(|h| (h - mean).powi(2)).sum::<f32>() / heights.len() as f32).sqrt();
        // 5 % of 0.8 m.
        assert!(
            (mean - 0.8).abs() < 0.004 && (sd - 0.04).abs() < 0.004,
            "mean {mean}, sd {sd}"
        );
    }

    #[test]
    fn bad_errors_are_refused() {
        let below = PoseError {
            height_scale: -1.0,
            ..PoseError::NONE
        };
        assert!(below.check().is_err());
        let pose = CameraPose::from_height_and_angles(0.5, 0.0, 0.5, 0.0).unwrap();
        let sunk = PoseError {
            noise: Some(PoseNoise {
                seed: 1,
                pitch_sigma_deg: 0.0,
                roll_sigma_deg: 0.0,
                height_sigma_m: 100.0,
                height_sigma_rel: 0.0,
            }),
            ..PoseError::NONE
        };
        // Some frame's height goes below the field: an error, not a panic.
        assert!((0..50).any(|i| sunk.apply(&pose, i).is_err()));
    }
}
