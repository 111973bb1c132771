//! The obstacle pipeline on the co-processor, no heap, every buffer static.
//!
//! By default the row-by-row pipeline ([`pitchvision_core::obstacle::drivers::rows`]):
//! the camera interface delivers the frame row by row into two row buffers
//! ([`camera::FlashCamera`], DCMI-style: one row is read while the next is
//! filled), and the detector keeps only windows of rows, the labelling's
//! carried state and the output; no frame buffer. The memory map is the
//! 128 KiB DTCM of an STM32H7 (`memory-dtcm.x`), so the link fails if the
//! buffers do not fit. With the `whole-frame` feature, the whole-frame
//! pipeline with its frame buffer and stage images, in 1 MiB of SRAM
//! (`memory-axi.x`), for comparison.
//!
//! The frame is the `robots_near_320x240` fixture, decoded into flash at
//! build time, with its pose (0.55 m, pitched 30° down); the pose would
//! arrive from the main computer each frame. The results go to `black_box`
//! so that the linker keeps the whole pipeline.
#![no_std]
#![no_main]

mod camera;

use core::hint::black_box;
use core::panic::PanicInfo;

use cortex_m_rt::entry;
use pitchvision_core::obstacle::{Grid320x240, Obstacles};
use pitchvision_core::{CameraGeometry, CameraModel, CameraPose, Distortion, Intrinsics};
use static_cell::ConstStaticCell;

const WIDTH: u32 = 320;
const HEIGHT: u32 = 240;

/// Points and bearing bins of the result.
type Result320x240 = Obstacles<256, 36>;

static OBSTACLES: ConstStaticCell<Result320x240> = ConstStaticCell::new(Obstacles::new());
static GRID: ConstStaticCell<Grid320x240> = ConstStaticCell::new(Grid320x240::new());

/// The camera of `fixtures/cameras/wide_320x240.yaml`, at the fixture
/// frame's pose.
fn geometry(pitch_rad: f32) -> Option<CameraGeometry> {
    let intrinsics = Intrinsics {
        fx: 155.5,
        fy: 155.5,
        cx: 159.5,
        cy: 119.5,
        width: WIDTH,
        height: HEIGHT,
    };
    let lens = Distortion::PlumbBob {
        k1: -0.28,
        k2: 0.07,
        p1: 4e-4,
        p2: -3e-4,
        k3: -0.004,
    };
    let camera = CameraModel::new(intrinsics, lens).ok()?;
    let pose = CameraPose::from_height_and_angles(0.55, 0.0, pitch_rad, 0.0).ok()?;
    Some(CameraGeometry::new(camera, pose))
}

/// The frame's pitch, 30° down.
const PITCH_RAD: f32 = 30.0 * core::f32::consts::PI / 180.0;

#[cfg(not(feature = "whole-frame"))]
mod pipeline {
    use pitchvision_core::obstacle::drivers::rows::{RowsWorkspace320x240, FIELD_CELLS_320X240};
    use pitchvision_core::obstacle::stages::field_model::FieldModelStorage;
    use pitchvision_core::obstacle::ObstacleConfig;
    use static_cell::ConstStaticCell;

    use super::camera::{FlashCamera, RowBuffers};
    use super::{Grid320x240, Result320x240};

    // Const-initialised cells: the buffers are zeroed .bss, never built on
    // the stack.
    static WORKSPACE: ConstStaticCell<RowsWorkspace320x240> =
        ConstStaticCell::new(RowsWorkspace320x240::new());
    static ROWS: ConstStaticCell<RowBuffers> = ConstStaticCell::new(RowBuffers::new());
    // The field model, kept from frame to frame: each frame is filtered
    // with the model of the one before.
    static FIELD_MODEL: ConstStaticCell<FieldModelStorage<FIELD_CELLS_320X240>> =
        ConstStaticCell::new(FieldModelStorage::new());

    pub fn run(grid: &mut Grid320x240, out: &mut Result320x240) -> ! {
        let workspace = WORKSPACE.take();
        let field_model = FIELD_MODEL.take();
        let mut camera = FlashCamera::new(ROWS.take());
        // The opening the workspace was sized for (radius 1, the default),
        // and the field model.
        let config = ObstacleConfig::adaptive();
        loop {
            let Some(geometry) = super::geometry(core::hint::black_box(super::PITCH_RAD)) else {
                continue;
            };
            camera.start_frame();
            let result = workspace.detect(
                grid,
                &mut camera,
                &geometry,
                &config,
                Some(field_model.parts()),
                out,
            );
            super::report(&result, out);
        }
    }
}

#[cfg(feature = "whole-frame")]
mod pipeline {
    use pitchvision_core::obstacle::drivers::rows::FIELD_CELLS_320X240;
    use pitchvision_core::obstacle::stages::field_model::FieldModelStorage;
    use pitchvision_core::obstacle::{ObstacleConfig, Workspace320x240};
    use pitchvision_core::Image;
    use static_cell::ConstStaticCell;

    use super::camera::FRAME;
    use super::{Grid320x240, Result320x240, HEIGHT, WIDTH};

    const FRAME_BYTES: usize = (WIDTH * HEIGHT * 3) as usize;

    // Const-initialised cells: the buffers are zeroed .bss, never built on
    // the stack.
    static FRAME_BUFFER: ConstStaticCell<[u8; FRAME_BYTES]> =
        ConstStaticCell::new([0; FRAME_BYTES]);
    static WORKSPACE: ConstStaticCell<Workspace320x240> =
        ConstStaticCell::new(Workspace320x240::new());
    static FIELD_MODEL: ConstStaticCell<FieldModelStorage<FIELD_CELLS_320X240>> =
        ConstStaticCell::new(FieldModelStorage::new());

    pub fn run(grid: &mut Grid320x240, out: &mut Result320x240) -> ! {
        let frame = FRAME_BUFFER.take();
        let workspace = WORKSPACE.take();
        let field_model = FIELD_MODEL.take();
        let config = ObstacleConfig::adaptive();
        loop {
            let Some(geometry) = super::geometry(core::hint::black_box(super::PITCH_RAD)) else {
                continue;
            };
            // The camera's DMA would fill the frame buffer.
            frame.copy_from_slice(FRAME);
            let Ok(image) = Image::with_layout(&frame[..], WIDTH, HEIGHT, 3, (WIDTH * 3) as usize)
            else {
                continue;
            };
            let result = workspace.detect(
                grid,
                &image,
                &geometry,
                &config,
                Some(field_model.parts()),
                out,
            );
            super::report(&result, out);
        }
    }
}

/// Hands the result to `black_box` (a board would send it to the main
/// computer).
fn report<E>(result: &Result<(), E>, out: &Result320x240) {
    black_box((
        result.is_ok(),
        out.points.len(),
        out.clusters,
        out.free_space.nearest_m[0],
    ));
}

#[entry]
fn main() -> ! {
    pipeline::run(GRID.take(), OBSTACLES.take())
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {
        cortex_m::asm::bkpt();
    }
}
