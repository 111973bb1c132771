//! Tests of the colour stage.

use super::*;

#[test]
fn tables_match_opencv_definitions() {
    // cvRound((255 << 12) / i) and cvRound((180 << 12) / (6 i)), in f64.
    for i in 1..256 {
        let s = ((255u32 << 12) as f64 / i as f64).round() as i32;
        let h = ((180u32 << 12) as f64 / (6.0 * i as f64)).round() as i32;
        assert_eq!(SATURATION_DIVISORS[i], s, "{i}");
        assert_eq!(HUE_DIVISORS[i], h, "{i}");
    }
}

#[test]
fn primaries_and_greys() {
    assert_eq!(
        rgb_to_hsv(255, 0, 0),
        Hsv {
            h: 0,
            s: 255,
            v: 255
        }
    );
    assert_eq!(
        rgb_to_hsv(0, 0, 255),
        Hsv {
            h: 120,
            s: 255,
            v: 255
        }
    );
    assert_eq!(
        rgb_to_hsv(255, 255, 0),
        Hsv {
            h: 30,
            s: 255,
            v: 255
        }
    );
    assert_eq!(rgb_to_hsv(0, 0, 0), Hsv { h: 0, s: 0, v: 0 });
    assert_eq!(rgb_to_hsv(200, 200, 200).s, 0);
}

#[test]
fn bgr_order_swaps_red_and_blue() {
    assert_eq!(ChannelOrder::Bgr.split(&[1, 2, 3]), (3, 2, 1));
    assert_eq!(ChannelOrder::Rgb.split(&[1, 2, 3]), (1, 2, 3));
}

#[test]
fn lookup_table_equals_the_direct_filter_over_the_whole_cube() {
    let thresholds = GreenThresholds::default();
    let lut = GreenLut::build(&thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
    for colour in 0u32..1 << 24 {
        let (r, g, b) = ((colour >> 16) as u8, (colour >> 8) as u8, colour as u8);
        assert_eq!(
            lut.is_green(r, g, b),
            thresholds.is_green(r, g, b),
            "{r} {g} {b}"
        );
    }
    assert!(GreenLut::build(&thresholds, [0u32; 16]).is_none());
}

#[test]
fn mask_through_the_table_equals_the_direct_mask() {
    // Every colour of the cube, one red value per 256×256 frame (x = blue,
    // y = green), in both byte orders, with a row stride wider than the
    // row.
    let thresholds = GreenThresholds::default();
    let lut = GreenLut::build(&thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
    let stride = 256 * 3 + 5;
    let mut frame = std::vec![0u8; stride * 256];
    let (mut direct, mut looked_up) = (std::vec![0u8; 256 * 256], std::vec![0u8; 256 * 256]);
    for r in 0..=255u8 {
        for g in 0..256 {
            for b in 0..256 {
                frame[g * stride + b * 3..][..3].copy_from_slice(&[r, g as u8, b as u8]);
            }
        }
        // The full width (whole groups of four pixels) and one pixel
        // less (a group's tail of three).
        for width in [256, 255] {
            let image = Image::with_layout(&frame[..], width, 256, 3, stride).unwrap();
            let pixels = width as usize * 256;
            for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
                green_mask(
                    &image,
                    &thresholds,
                    order,
                    &mut Image::new(&mut direct[..pixels], width, 256).unwrap(),
                )
                .unwrap();
                green_mask_lut(
                    &image,
                    &lut,
                    order,
                    &mut Image::new(&mut looked_up[..pixels], width, 256).unwrap(),
                )
                .unwrap();
                assert!(direct == looked_up, "red {r}, width {width}, {order:?}");
            }
        }
    }
}

/// Thresholds the field-colour estimate can produce, one with a bound
/// pair out of order, and the extremes.
fn varied_thresholds() -> [GreenThresholds; 5] {
    let t = GreenThresholds::from_array;
    [
        GreenThresholds::DEFAULT,
        t([52, 73, 47, 255, 31, 228]),
        t([0, 180, 0, 255, 0, 255]),
        t([60, 60, 200, 200, 255, 255]),
        t([40, 80, 100, 60, 20, 255]),
    ]
}

#[test]
fn hs_table_filter_and_its_lookup_tables_equal_the_direct_filter() {
    let hs = HsTable::build(std::vec![0u16; HS_TABLE_ENTRIES]).unwrap();
    assert!(HsTable::build([0u16; 16]).is_none());
    for thresholds in varied_thresholds() {
        let direct = GreenLut::build(&thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
        let from_hs = GreenLut::build_from(&hs, &thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
        assert!(direct.words() == from_hs.words(), "{thresholds:?}");
    }
    // The mask, every colour of the cube as in the test above, both
    // byte orders, a tail of three pixels.
    let stride = 256 * 3 + 5;
    let mut frame = std::vec![0u8; stride * 256];
    let (mut direct, mut looked_up) = (std::vec![0u8; 256 * 256], std::vec![0u8; 256 * 256]);
    for r in (0..=255u8).step_by(3) {
        for g in 0..256 {
            for b in 0..256 {
                frame[g * stride + b * 3..][..3].copy_from_slice(&[r, g as u8, b as u8]);
            }
        }
        for (k, thresholds) in varied_thresholds().iter().enumerate() {
            let width = if k % 2 == 0 { 256 } else { 255 };
            let image = Image::with_layout(&frame[..], width, 256, 3, stride).unwrap();
            let pixels = width as usize * 256;
            for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
                let mut mask = Image::new(&mut direct[..pixels], width, 256).unwrap();
                green_mask(&image, thresholds, order, &mut mask).unwrap();
                let mut mask = Image::new(&mut looked_up[..pixels], width, 256).unwrap();
                green_mask_hs(&image, &hs.view(), thresholds, order, &mut mask).unwrap();
                assert!(direct == looked_up, "red {r}, {thresholds:?}, {order:?}");
            }
        }
    }
}

#[test]
fn thresholds_validate() {
    assert!(GreenThresholds::default().is_valid());
    let inverted = GreenThresholds {
        h_min: 90,
        h_max: 30,
        ..GreenThresholds::default()
    };
    assert!(!inverted.is_valid());
}

#[test]
fn every_colour_test_ignores_the_bits_above_a_colour_and_agrees() {
    let thresholds = GreenThresholds::DEFAULT;
    let lut = GreenLut::build(&thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
    let hs = HsTable::build(std::vec![0u16; HS_TABLE_ENTRIES]).unwrap();
    let hs_view = hs.view();
    let hs_test = HsTest::of(&hs_view, &thresholds).unwrap();
    let lut_test = LutTest::of(&lut).unwrap();
    // Field green (r 40, g 140, b 50), white, black; then with high bits set.
    for colour in [0x0032_8c28u32, 0x00eb_ebeb, 0] {
        let expected = thresholds.test(colour);
        for high in [0, 0x0100_0000, 0xff00_0000] {
            let index = colour | high;
            assert_eq!(
                (
                    thresholds.test(index),
                    lut_test.test(index),
                    hs_test.test(index)
                ),
                (expected, expected, expected),
                "{index:#x}"
            );
        }
    }
    assert_eq!(thresholds.test(0x0032_8c28), GREEN);
}
