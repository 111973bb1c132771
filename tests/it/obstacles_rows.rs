//! The streaming detector (frame delivered row by row, no frame buffer)
//! gives the whole-frame result on every fixture frame: the same points in
//! the same order, objects, clusters and free space, for several strip
//! heights; and with the firmware's buffers (320×240) on the frame it
//! streams.

use pitchvision_core::obstacle::drivers::rows::{
    detect_rows, ImageRows, RowsBuffers, RowsLayout, RowsWorkspace320x240, FIELD_CELLS_320X240,
};
use pitchvision_core::obstacle::stages::field_model::FieldModelStorage;
use pitchvision_core::obstacle::stages::row_clusters::ColumnEnds;
use pitchvision_core::obstacle::{
    workspace_bytes, workspace_words, Grid320x240, ObstacleConfig, ObstacleWorkspace, Obstacles,
};
use pitchvision_core::scale_map::ScaleGrid;
use pitchvision_core::CameraGeometry;
use pitchvision_host::camera_info::load_camera;
use pitchvision_host::image_file::{load_rgb, RgbImage};
use pitchvision_host::obstacles::{HostObstacles, ObstacleRunner};
use pitchvision_host::pose_file::load_pose;
use pitchvision_testkit::{fixture, fixture_frames};

/// Provisional labels of the streaming test's tables.
const LABELS: usize = 8192;

#[test]
fn rows_give_the_whole_frames_result_on_every_fixture_frame() {
    let frames = fixture_frames();
    assert!(frames.len() >= 19, "{} frames", frames.len());
    let config = ObstacleConfig::default();
    let mut grid = Box::new(ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(1440, 1088) }>::new());
    for path in &frames {
        let sidecar = path.with_extension("json");
        let geometry =
            CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
        let rgb = load_rgb(path).unwrap();
        let frame = rgb.view();
        let (width, height) = (frame.width(), frame.height());
        let whole = ObstacleRunner::new(width, height)
            .detect(&frame, &geometry, &config)
            .unwrap();
        // 80 px: above the dead threshold of the widest line a fixture
        // camera sees.
        for strip_rows in [1, 16, 64] {
            let layout = RowsLayout {
                strip_rows,
                bound: 400,
            };
            let mut bytes = vec![0u8; layout.bytes(width, config.opening_radius)];
            let mut words = vec![0u16; layout.words(width, LABELS)];
            let mut ends: Vec<ColumnEnds> = vec![ColumnEnds::new(); width as usize];
            let buffers = RowsBuffers::split(
                &layout,
                width,
                config.opening_radius,
                &mut bytes,
                &mut words,
                &mut ends,
            )
            .unwrap();
            let mut streamed = Box::new(HostObstacles::default());
            detect_rows(
                &mut ImageRows::new(&frame),
                &geometry,
                &config,
                &layout,
                &mut *grid,
                buffers,
                None,
                &mut streamed,
            )
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let what = format!("{} in strips of {strip_rows}", path.display());
            assert_eq!(streamed.points, whole.points, "{what}");
            assert_eq!(streamed.dropped_points, whole.dropped_points, "{what}");
            assert_eq!(streamed.objects, whole.objects, "{what}");
            assert_eq!(streamed.clusters, whole.clusters, "{what}");
            assert_eq!(streamed.free_space, whole.free_space, "{what}");
        }
    }
}

/// The frame the firmware streams from flash, and its camera and pose.
fn firmware_frame() -> (RgbImage, CameraGeometry) {
    let path = fixture("frames/robots_near_320x240.png");
    let sidecar = path.with_extension("json");
    let geometry =
        CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
    (load_rgb(&path).unwrap(), geometry)
}

#[test]
fn the_firmwares_buffers_give_the_whole_frames_result_on_its_frame() {
    // The firmware's workspace (its static buffers and layout) and output,
    // on the frame it streams from flash.
    let (rgb, geometry) = firmware_frame();
    let frame = rgb.view();
    let config = ObstacleConfig::default();
    let whole = ObstacleRunner::new(320, 240)
        .detect(&frame, &geometry, &config)
        .unwrap();
    let mut workspace = Box::new(RowsWorkspace320x240::new());
    let mut grid = Box::new(Grid320x240::new());
    let mut streamed = Obstacles::<256, 36>::new();
    workspace
        .detect(
            &mut *grid,
            &mut ImageRows::new(&frame),
            &geometry,
            &config,
            None,
            &mut streamed,
        )
        .unwrap();
    assert!(whole.points.len() > 40, "{} points", whole.points.len());
    assert_eq!(&streamed.points[..], &whole.points[..]);
    assert_eq!(&streamed.objects[..], &whole.objects[..]);
    assert_eq!(streamed.clusters, whole.clusters);
}

#[test]
fn the_firmwares_field_model_lags_one_frame_and_then_equals_the_whole_frames() {
    // The firmware's default: the field model, which the row driver applies
    // from the frame before. On a frame streamed twice, the first is
    // filtered with the configured thresholds and the second equals the
    // whole-frame driver with storage of the same size.
    let (rgb, geometry) = firmware_frame();
    let frame = rgb.view();
    let config = ObstacleConfig::adaptive();
    let mut whole_workspace = ObstacleWorkspace::with_storage(
        vec![0u8; workspace_bytes(320, 240)],
        vec![0u16; workspace_words(320, 240, 4096)],
    );
    let mut whole_model = Box::new(FieldModelStorage::<FIELD_CELLS_320X240>::new());
    let mut whole = Obstacles::<256, 36>::new();
    whole_workspace
        .detect(
            &mut *Box::new(Grid320x240::new()),
            &frame,
            &geometry,
            &config,
            Some(whole_model.parts()),
            &mut whole,
        )
        .unwrap();
    let mut workspace = Box::new(RowsWorkspace320x240::new());
    let mut model = Box::new(FieldModelStorage::<FIELD_CELLS_320X240>::new());
    let mut grid = Box::new(Grid320x240::new());
    let mut streamed = Obstacles::<256, 36>::new();
    let mut stream = |streamed: &mut Obstacles<256, 36>| {
        workspace
            .detect(
                &mut *grid,
                &mut ImageRows::new(&frame),
                &geometry,
                &config,
                Some(model.parts()),
                streamed,
            )
            .unwrap()
    };
    stream(&mut streamed);
    assert_eq!(streamed.field_model, None);
    stream(&mut streamed);
    assert!(whole.field_model.is_some());
    assert_eq!(streamed.field_model, whole.field_model);
    assert_eq!(streamed.green, whole.green);
    assert!(whole.points.len() > 40, "{} points", whole.points.len());
    assert_eq!(&streamed.points[..], &whole.points[..]);
    assert_eq!(&streamed.objects[..], &whole.objects[..]);
    assert_eq!(streamed.clusters, whole.clusters);
}
