//! The look of a frame: lighting, white balance, sensor noise, blur and
//! compression, plain or randomised.

use glam::Vec3;

use super::super::rng::Rng;

/// Lighting and sensor effects of one frame.
#[derive(Clone, Copy, Debug)]
pub struct Look {
    /// Overall exposure multiplier.
    pub exposure: f32,
    /// Per-channel gain of the light's colour temperature.
    pub white_balance: [f32; 3],
    /// Direction towards the main light (unit, z up).
    pub light_direction: Vec3,
    /// Share of light that is ambient (no shadow).
    pub ambient: f32,
    /// Gaussian sensor noise, 8-bit levels.
    pub noise_sigma: f32,
    /// Darkening at the image corners, 0..1.
    pub vignetting: f32,
    /// Horizontal motion blur length, pixels (0: none).
    pub motion_blur_px: u32,
    /// JPEG quality to pass the frame through (`None`: lossless).
    pub jpeg_quality: Option<u8>,
    /// Carpet hue variation (seed-dependent).
    pub carpet_tint: [f32; 3],
    /// Seed of the texture hash.
    pub texture_seed: u32,
    /// Tone curve: the 8-bit value is `255 · v^gamma` of the exposed linear
    /// value `v` (1: linear).
    pub gamma: f32,
    /// Gaussian defocus blur, pixels (0: sharp).
    pub defocus_sigma_px: f32,
    /// Low-frequency colour noise (blotches about 8 px across), 8-bit levels
    /// per channel (0: none).
    pub chroma_noise: f32,
    /// A sensor this many times coarser: the frame is averaged over blocks
    /// of this side and interpolated back (1: none).
    pub sensor_divisor: u32,
}

pub(super) fn colour(r: u8, g: u8, b: u8) -> [f32; 3] {
    [r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0]
}

/// An 8-bit sRGB colour as the renderer's 0..1 triple.
pub fn rgb(r: u8, g: u8, b: u8) -> [f32; 3] {
    colour(r, g, b)
}

impl Look {
    /// Even hall lighting, little noise, no blur or JPEG: the fixtures' look.
    pub fn plain() -> Self {
        Self {
            exposure: 1.0,
            white_balance: [1.0; 3],
            light_direction: Vec3::new(0.3, 0.2, 0.93).normalize(),
            ambient: 0.55,
            noise_sigma: 1.0,
            vignetting: 0.1,
            motion_blur_px: 0,
            jpeg_quality: None,
            carpet_tint: [1.0; 3],
            texture_seed: 11,
            gamma: 1.0,
            defocus_sigma_px: 0.0,
            chroma_noise: 0.0,
            sensor_divisor: 1,
        }
    }

    /// Domain randomisation of real cameras and venues (`synth
    /// --randomise`), each effect on its own share of frames, drawn from
    /// `rng` (a stream of its own, so the scene is the same with or without):
    /// - 35 %: a colour cast, green, blue, yellow or magenta, 8–30 %;
    /// - 40 %: a tone curve, gamma 0.65–1.5;
    /// - 20 %: hard sunlight: ambient light 0.08–0.2 (sharp, dark shadows)
    ///   and exposure × 1.3–1.9 (saturated highlights);
    /// - 15 %: under- (× 0.45–0.7) or overexposure (× 1.3–1.6);
    /// - 20 %: defocus, σ 0.6–1.8 px;
    /// - 30 %: chroma noise, 2–8 levels;
    /// - 20 %: a coarser sensor, blocks of 2 (3 in a quarter of those),
    ///   interpolated back;
    /// - 30 %: the compression of a head camera's stream, JPEG quality 35–70.
    pub fn randomise(&mut self, rng: &mut Rng) {
        if rng.chance(0.35) {
            let strength = rng.range(0.08, 0.3);
            let cast = match rng.below(4) {
                0 => [1.0 - strength / 2.0, 1.0 + strength, 1.0 - strength / 2.0],
                1 => [1.0 - strength / 2.0, 1.0, 1.0 + strength],
                2 => [1.0 + strength, 1.0 + strength, 1.0 - strength],
                _ => [1.0 + strength, 1.0 - strength / 2.0, 1.0 + strength],
            };
            for (gain, cast) in self.white_balance.iter_mut().zip(cast) {
                *gain *= cast;
            }
        }
        if rng.chance(0.4) {
            self.gamma = rng.range(0.65, 1.5);
        }
        if rng.chance(0.2) {
            self.ambient = rng.range(0.08, 0.2);
            self.exposure *= rng.range(1.3, 1.9);
        }
        if rng.chance(0.15) {
            self.exposure *= if rng.chance(0.5) {
                rng.range(0.45, 0.7)
            } else {
                rng.range(1.3, 1.6)
            };
        }
        if rng.chance(0.2) {
            self.defocus_sigma_px = rng.range(0.6, 1.8);
        }
        if rng.chance(0.3) {
            self.chroma_noise = rng.range(2.0, 8.0);
        }
        if rng.chance(0.2) {
            self.sensor_divisor = if rng.chance(0.25) { 3 } else { 2 };
        }
        if rng.chance(0.3) {
            self.jpeg_quality = Some(35 + rng.below(36) as u8);
        }
    }
}
