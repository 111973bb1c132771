//! The obstacle pipeline on the co-processor: a 320×240 RGB frame buffer (the
//! camera's DMA target on a real board) and the detector's workspace, both in
//! static RAM, no heap. The pose would arrive from the main computer each
//! frame; here it is fixed, and the results are handed to `black_box` so that
//! the linker keeps the whole pipeline.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::panic::PanicInfo;

use cortex_m_rt::entry;
use pitchvision_core::obstacle::{Grid320x240, ObstacleConfig, Obstacles, Workspace320x240};
use pitchvision_core::{CameraGeometry, CameraModel, CameraPose, Distortion, Image, Intrinsics};
use static_cell::ConstStaticCell;

const WIDTH: u32 = 320;
const HEIGHT: u32 = 240;

const FRAME_BYTES: usize = (WIDTH * HEIGHT * 3) as usize;

// Const-initialised cells: the buffers are zeroed .bss, never built on the stack.
static FRAME: ConstStaticCell<[u8; FRAME_BYTES]> = ConstStaticCell::new([0; FRAME_BYTES]);
static WORKSPACE: ConstStaticCell<Workspace320x240> = ConstStaticCell::new(Workspace320x240::new());
static OBSTACLES: ConstStaticCell<Obstacles<256, 36>> = ConstStaticCell::new(Obstacles::new());
static GRID: ConstStaticCell<Grid320x240> = ConstStaticCell::new(Grid320x240::new());

#[entry]
fn main() -> ! {
    let frame = FRAME.take();
    let workspace = WORKSPACE.take();
    let obstacles = OBSTACLES.take();
    let grid = GRID.take();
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
    let config = ObstacleConfig::default();
    loop {
        let (Ok(camera), Ok(pose)) = (
            CameraModel::new(intrinsics, lens),
            CameraPose::from_height_and_angles(0.55, 0.0, black_box(0.6), 0.0),
        ) else {
            continue;
        };
        let geometry = CameraGeometry::new(camera, pose);
        let Ok(image) = Image::with_layout(&frame[..], WIDTH, HEIGHT, 3, (WIDTH * 3) as usize)
        else {
            continue;
        };
        let result = workspace.detect(grid, &image, &geometry, &config, obstacles);
        black_box((
            &result,
            obstacles.points.len(),
            obstacles.free_space.nearest_m[0],
        ));
        black_box(&mut frame[..]);
    }
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {
        cortex_m::asm::bkpt();
    }
}
