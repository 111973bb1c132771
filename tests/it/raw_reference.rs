//! Raw camera formats → RGB8 against OpenCV's `cvtColor` (values written once
//! by `fixtures/reference/make_raw_reference.py`): Bayer demosaicing for all
//! four GenICam patterns on an odd-sized random mosaic, borders included, and
//! YUYV over every (U, V) pair. Both must be bit-identical.

use pitchvision_core::pixel_format::{to_rgb, BayerPattern, RawFormat};
use pitchvision_core::Image;
use pitchvision_testkit::{fixture, read_npy_u8};

fn convert(format: RawFormat, raw: &[u8], width: u32, height: u32) -> Vec<u8> {
    let bytes = format.bytes_per_pixel();
    let view = Image::with_layout(raw, width, height, bytes, (width * bytes) as usize).unwrap();
    let mut out = vec![0u8; 3 * (width * height) as usize];
    let mut rgb = Image::with_layout(&mut out[..], width, height, 3, 3 * width as usize).unwrap();
    to_rgb(format, &view, &mut rgb).unwrap();
    out
}

fn count_differences(ours: &[u8], opencv: &[u8], what: &str) -> usize {
    assert_eq!(ours.len(), opencv.len());
    let differences = ours.iter().zip(opencv).filter(|(a, b)| a != b).count();
    if differences > 0 {
        let first = ours.iter().zip(opencv).position(|(a, b)| a != b).unwrap();
        eprintln!(
            "{what}: first difference at byte {first}: ours {}, OpenCV {}",
            ours[first], opencv[first]
        );
    }
    differences
}

#[test]
fn bayer_demosaic_equals_opencv_exactly() {
    let (height, width, mosaic) = read_npy_u8(&fixture("reference/bayer_input.npy"));
    let (rows, columns, expected) = read_npy_u8(&fixture("reference/bayer_opencv.npy"));
    assert_eq!((rows, columns), (4 * height, 3 * width));
    let block = height * width * 3;
    for (index, pattern) in [
        BayerPattern::Rggb,
        BayerPattern::Grbg,
        BayerPattern::Gbrg,
        BayerPattern::Bggr,
    ]
    .into_iter()
    .enumerate()
    {
        let ours = convert(
            RawFormat::Bayer(pattern),
            &mosaic,
            width as u32,
            height as u32,
        );
        let opencv = &expected[index * block..(index + 1) * block];
        assert_eq!(count_differences(&ours, opencv, &format!("{pattern:?}")), 0);
    }
}

#[test]
fn yuyv_equals_opencv_exactly() {
    let (rows, columns, expected) = read_npy_u8(&fixture("reference/yuyv_opencv.npy"));
    assert_eq!((rows, columns), (256, 512 * 3));
    let mut yuyv = Vec::with_capacity(256 * 512 * 2);
    for u in 0..256u32 {
        for v in 0..256u32 {
            let y0 = (7 * u + 13 * v) % 256;
            let y1 = (3 * u + 5 * v + 128) % 256;
            yuyv.extend([y0 as u8, u as u8, y1 as u8, v as u8]);
        }
    }
    let ours = convert(RawFormat::Yuyv, &yuyv, 512, 256);
    assert_eq!(count_differences(&ours, &expected, "YUYV"), 0);
}
