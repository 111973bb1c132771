//! The green filter's RGB → HSV against OpenCV's `cvtColor(COLOR_RGB2HSV)`
//! on a dense sample of the colour cube (values written once by
//! `fixtures/reference/make_hsv_reference.py`).

use pitchvision_core::obstacle::stages::colour::{rgb_to_hsv, Hsv};
use pitchvision_testkit::{fixture, read_npy_u8};

#[test]
fn hsv_equals_opencv_exactly() {
    let (rows, columns, data) = read_npy_u8(&fixture("reference/hsv_opencv.npy"));
    assert_eq!(columns, 6);
    assert!(rows > 160_000);
    let mut differences = 0;
    for row in data.chunks_exact(6) {
        let ours = rgb_to_hsv(row[0], row[1], row[2]);
        let opencv = Hsv {
            h: row[3],
            s: row[4],
            v: row[5],
        };
        if ours != opencv {
            differences += 1;
            eprintln!("rgb {:?}: ours {ours:?}, OpenCV {opencv:?}", &row[..3]);
        }
    }
    assert_eq!(
        differences, 0,
        "{differences} of {rows} colours differ from OpenCV"
    );
}
