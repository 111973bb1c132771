//! The obstacle detector with its pixel stages in strips on threads gives
//! the serial result: on every fixture frame, both green modes, 1 to 4
//! threads, the same points in the same order, objects, clusters, free
//! space, survivors and labels, and the same opened mask.

use pitchvision_core::obstacle::{GreenMode, ObstacleConfig};
use pitchvision_core::{CameraGeometry, Image};
use pitchvision_host::camera_info::load_camera;
use pitchvision_host::image_file::load_rgb;
use pitchvision_host::obstacles::{HostObstacles, ObstacleRunner};
use pitchvision_host::pose_file::load_pose;
use pitchvision_testkit::fixture_frames;

/// Runs each runner on the frame; the results and stage images.
fn detect_all(
    runners: &mut [ObstacleRunner],
    frame: &Image<&[u8], u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
) -> Vec<(HostObstacles, Vec<u16>, Vec<u8>)> {
    runners
        .iter_mut()
        .map(|runner| {
            let found = runner.detect(frame, geometry, config).unwrap();
            let workspace = runner.workspace();
            (
                found,
                workspace.labels().to_vec(),
                workspace.mask().to_vec(),
            )
        })
        .collect()
}

#[test]
fn threads_give_the_serial_result_on_every_fixture_frame() {
    let frames = fixture_frames();
    assert!(frames.len() >= 19, "{} frames", frames.len());
    // Runners on 1 to 4 threads per frame size, fed the same frames in the
    // same order (the field colour tracker carries over from frame to frame).
    let mut runners: Vec<((u32, u32), Vec<ObstacleRunner>)> = Vec::new();
    for path in &frames {
        let sidecar = path.with_extension("json");
        let geometry =
            CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
        let rgb = load_rgb(path).unwrap();
        let frame = rgb.view();
        let size = (frame.width(), frame.height());
        let index = match runners.iter().position(|(s, _)| *s == size) {
            Some(index) => index,
            None => {
                let auto = ObstacleConfig {
                    green_mode: GreenMode::Auto,
                    ..ObstacleConfig::default()
                };
                let set = (1..=4)
                    .map(|threads| {
                        let mut runner = ObstacleRunner::new(size.0, size.1);
                        runner.use_tables(&auto);
                        runner.set_threads(threads);
                        assert_eq!(runner.threads(), threads);
                        runner
                    })
                    .collect();
                runners.push((size, set));
                runners.len() - 1
            }
        };
        for green_mode in [GreenMode::Fixed, GreenMode::Auto] {
            let config = ObstacleConfig {
                green_mode,
                ..ObstacleConfig::default()
            };
            let results = detect_all(&mut runners[index].1, &frame, &geometry, &config);
            let (serial, labels, mask) = &results[0];
            for (k, (found, strip_labels, strip_mask)) in results.iter().enumerate().skip(1) {
                let what = format!("{} {green_mode:?} {} threads", path.display(), k + 1);
                assert_eq!(found.points, serial.points, "{what}");
                assert_eq!(found.objects, serial.objects, "{what}");
                assert_eq!(found.clusters, serial.clusters, "{what}");
                assert_eq!(found.free_space, serial.free_space, "{what}");
                assert_eq!(found.band_start_row, serial.band_start_row, "{what}");
                assert_eq!(found.green, serial.green, "{what}");
                assert!(strip_labels == labels, "{what}: labels");
                assert!(strip_mask == mask, "{what}: opened mask");
            }
        }
    }
}
