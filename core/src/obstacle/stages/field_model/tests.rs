use std::boxed::Box;
use std::vec::Vec;

use super::*;
use crate::camera::{CameraModel, Distortion, Intrinsics};
use crate::coords::Point2;
use crate::obstacle::stages::colour::green_mask;
use crate::pose::CameraPose;
use crate::projection::CameraGeometry;

const WIDTH: u32 = 256;
const HEIGHT: u32 = 192;
const CARPET: [u8; 3] = [40, 140, 50];
/// Washed-out carpet: no hue, whiter than any seed.
const SUNLIT: [u8; 3] = [226, 228, 220];
/// A robot under a blue cast: farther from the sunlit white than
/// [`MERGE_DISTANCE`].
const ROBOT: [u8; 3] = [190, 200, 236];
const LINE: [u8; 3] = [235, 235, 235];

fn geometry() -> CameraGeometry {
    let intrinsics = Intrinsics {
        fx: 200.0,
        fy: 200.0,
        cx: 127.5,
        cy: 95.5,
        width: WIDTH,
        height: HEIGHT,
    };
    let camera = CameraModel::new(intrinsics, Distortion::None).unwrap();
    let pose = CameraPose::from_height_and_angles(0.5, 0.0, 25f32.to_radians(), 0.0).unwrap();
    CameraGeometry::new(camera, pose)
}

/// What a pixel shows.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Truth {
    Sky,
    Carpet,
    Sunlit,
    Line,
    Robot,
}

/// A field with a sunlit band 1.2–1.8 m ahead, a 0.1 m line at 1.0 m, and
/// a 0.3 m wide robot at 2.2 m on the band's far side, taller than the
/// camera. Carpet pixels carry ±3 of noise.
fn scene(with_robot: bool) -> (Vec<u8>, Vec<Truth>) {
    let geometry = geometry();
    let foot = |y: f32| {
        geometry
            .ground_to_pixel(crate::coords::Point3::new(2.2, y, 0.0))
            .unwrap()
    };
    let (left, right) = (foot(0.15), foot(-0.15));
    let (mut data, mut truth) = (Vec::new(), Vec::new());
    let mut state = 7u32;
    for v in 0..HEIGHT {
        for u in 0..WIDTH {
            let ground = geometry.pixel_to_ground(Point2::new(u as f32, v as f32));
            let robot = with_robot
                && (u as f32) >= left.x()
                && (u as f32) <= right.x()
                && (v as f32) <= left.y();
            let what = match ground {
                _ if robot => Truth::Robot,
                Err(_) => Truth::Sky,
                Ok(p) if (1.2..1.8).contains(&p.x()) => Truth::Sunlit,
                Ok(p) if (1.0..1.1).contains(&p.x()) => Truth::Line,
                Ok(_) => Truth::Carpet,
            };
            let colour = match what {
                Truth::Sky => [90, 90, 200],
                Truth::Carpet => CARPET,
                Truth::Sunlit => SUNLIT,
                Truth::Line => LINE,
                Truth::Robot => ROBOT,
            };
            for c in colour {
                state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                let noise = ((state >> 16) % 7) as i32 - 3;
                data.push((c as i32 + noise).clamp(0, 255) as u8);
            }
            truth.push(what);
        }
    }
    (data, truth)
}

fn first_row() -> u32 {
    (0..HEIGHT)
        .find(|&v| {
            geometry()
                .pixel_to_ground(Point2::new(0.0, v as f32))
                .is_ok()
        })
        .unwrap()
}

/// The seed mask, then the model applied to it.
fn masks(
    data: &[u8],
    storage: &mut FieldModelStorage<HOST_CELLS>,
) -> (Vec<u8>, Vec<u8>, FieldColour) {
    let image = Image::with_layout(data, WIDTH, HEIGHT, 3, 3 * WIDTH as usize).unwrap();
    let mut parts = storage.parts();
    parts.start(WIDTH, HEIGHT, Some(first_row()));
    parts.sample_frame(&image, ChannelOrder::Rgb);
    let seed = parts.build(&geometry(), &GreenThresholds::default(), |seed| seed);
    let mut mask = std::vec![0u8; (WIDTH * HEIGHT) as usize];
    green_mask(
        &image,
        &seed.thresholds,
        ChannelOrder::Rgb,
        &mut Image::new(&mut mask[..], WIDTH, HEIGHT).unwrap(),
    )
    .unwrap();
    let seed_mask = mask.clone();
    let model = parts.model().expect("a model");
    model.apply(
        &image,
        0,
        ChannelOrder::Rgb,
        &mut Image::new(&mut mask[..], WIDTH, HEIGHT).unwrap(),
    );
    (seed_mask, mask, seed)
}

/// Share of the pixels of one truth, away from the others by `margin`
/// pixels, that `mask` calls green.
fn green_share(mask: &[u8], truth: &[Truth], what: Truth, margin: i32) -> f64 {
    let at = |u: i32, v: i32| {
        (0..WIDTH as i32).contains(&u)
            && (0..HEIGHT as i32).contains(&v)
            && truth[(v * WIDTH as i32 + u) as usize] == what
    };
    let (mut green, mut total) = (0, 0);
    for v in 0..HEIGHT as i32 {
        for u in 0..WIDTH as i32 {
            let inner =
                (-margin..=margin).all(|dv| (-margin..=margin).all(|du| at(u + du, v + dv)));
            if inner {
                total += 1;
                green += (mask[(v * WIDTH as i32 + u) as usize] == GREEN) as u32;
            }
        }
    }
    assert!(total > 0, "no {what:?} pixels");
    green as f64 / total as f64
}

#[test]
fn sunlit_carpet_joins_the_field_and_the_robot_on_it_does_not() {
    let (data, truth) = scene(true);
    let mut storage = Box::new(FieldModelStorage::<HOST_CELLS>::new());
    let (seed, mask, _) = masks(&data, &mut storage);
    assert_eq!(green_share(&seed, &truth, Truth::Sunlit, 0), 0.0);
    assert!(green_share(&mask, &truth, Truth::Sunlit, 0) > 0.99);
    assert!(green_share(&mask, &truth, Truth::Carpet, 0) > 0.99);
    assert_eq!(green_share(&mask, &truth, Truth::Robot, 0), 0.0);
    // The line is thin on the ground: not admitted, not green.
    assert_eq!(green_share(&mask, &truth, Truth::Line, 1), 0.0);
    assert_eq!(green_share(&mask, &truth, Truth::Sky, 0), 0.0);
    assert_eq!(storage.parts().summary().admitted_regions, 1);
}

#[test]
fn a_robot_of_the_sunlit_colour_away_from_it_stays_an_obstacle() {
    // The robot in the carpet's colour of the band: the colour is the
    // field's, but the robot's cells are not, so only its rim, next to
    // carpet cells, can pass.
    let (mut data, truth) = scene(true);
    for (pixel, &what) in data.chunks_exact_mut(3).zip(&truth) {
        if what == Truth::Robot {
            pixel.copy_from_slice(&SUNLIT);
        }
    }
    let mut storage = Box::new(FieldModelStorage::<HOST_CELLS>::new());
    let (_, mask, _) = masks(&data, &mut storage);
    let step = storage.parts().model().unwrap().layout().step as i32;
    assert_eq!(green_share(&mask, &truth, Truth::Robot, 2 * step), 0.0);
}

#[test]
fn without_sunlight_the_model_keeps_the_seed_on_the_field() {
    // No band: the seed mask below the first ground row is kept.
    let (mut data, truth) = scene(false);
    for (pixel, &what) in data.chunks_exact_mut(3).zip(&truth) {
        if what == Truth::Sunlit {
            pixel.copy_from_slice(&CARPET);
        }
    }
    let mut storage = Box::new(FieldModelStorage::<HOST_CELLS>::new());
    let (seed, mask, found) = masks(&data, &mut storage);
    assert!(matches!(
        found.source,
        crate::obstacle::stages::field_colour::GreenSource::Estimated { .. }
    ));
    let first = first_row() as usize * WIDTH as usize;
    assert_eq!(seed[first..], mask[first..]);
    assert_eq!(storage.parts().summary().admitted_regions, 0);
}

#[test]
fn apply_equals_its_definition_pixel_by_pixel() {
    let (data, _) = scene(true);
    let mut storage = Box::new(FieldModelStorage::<HOST_CELLS>::new());
    let (seed, mask, _) = masks(&data, &mut storage);
    let parts = storage.parts();
    let model = parts.model().unwrap();
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            let i = (y * WIDTH + x) as usize;
            let [r, g, b] = [data[3 * i], data[3 * i + 1], data[3 * i + 2]];
            let expected =
                model.near_field(x, y) && (seed[i] == GREEN || model.is_field_colour(r, g, b));
            assert_eq!(mask[i] == GREEN, expected, "({x}, {y})");
        }
    }
    // Applied to a window of rows, the same rows come out.
    let image = Image::with_layout(&data[..], WIDTH, HEIGHT, 3, 3 * WIDTH as usize).unwrap();
    let window = image.rows_from(100).unwrap();
    let mut part = seed[100 * WIDTH as usize..].to_vec();
    let rows = HEIGHT - 100;
    model.apply(
        &window,
        100,
        ChannelOrder::Rgb,
        &mut Image::new(&mut part[..], WIDTH, rows).unwrap(),
    );
    assert_eq!(part[..], mask[100 * WIDTH as usize..]);
}

#[test]
fn the_layout_never_exceeds_the_storage() {
    for (width, height, first) in [(640, 480, 0), (1440, 1088, 0), (320, 240, 10), (7, 5000, 0)] {
        for capacity in [16, 2048, HOST_CELLS] {
            if let Some(layout) = Layout::new(width, height, first, capacity) {
                assert!(layout.cells() <= capacity, "{layout:?}");
                assert!(layout.columns * layout.step >= width);
                assert!(layout.first_row + layout.rows * layout.step >= height);
            }
        }
    }
    let layout = Layout::new(640, 480, 0, HOST_CELLS).unwrap();
    assert_eq!((layout.step, layout.columns, layout.rows), (10, 65, 49));
    assert_eq!(layout.sample_row(20), Some(2));
    assert_eq!(layout.sample_row(21), None);
    // The last row sits on the frame's last.
    assert_eq!(layout.sample_row(479), Some(48));
    assert_eq!(layout.sample_row(480), None);
    assert_eq!(Layout::new(640, 480, 480, HOST_CELLS), None);
}

proptest::proptest! {
    /// Any frame, pose and first row: no panic, the mask is binary, and
    /// nothing above the first ground row is green.
    #[test]
    fn any_frame_and_pose_is_handled(
        pixels in proptest::collection::vec(proptest::num::u8::ANY, 3 * 48 * 36),
        block in proptest::collection::vec(proptest::num::u8::ANY, 3),
        pitch_deg in -10.0f32..80.0,
        first in 0u32..40,
    ) {
        let (width, height) = (48u32, 36u32);
        let mut data = pixels;
        for pixel in data[3 * 48 * 12..].chunks_exact_mut(3) {
            pixel.copy_from_slice(&block);
        }
        let intrinsics = Intrinsics { fx: 40.0, fy: 40.0, cx: 23.5, cy: 17.5, width, height };
        let camera = CameraModel::new(intrinsics, Distortion::None).unwrap();
        let pose = CameraPose::from_height_and_angles(0.5, 0.0, pitch_deg.to_radians(), 0.0).unwrap();
        let geometry = CameraGeometry::new(camera, pose);
        let image = Image::with_layout(&data[..], width, height, 3, 3 * width as usize).unwrap();
        let mut storage = Box::new(FieldModelStorage::<64>::new());
        let mut parts = storage.parts();
        parts.start(width, height, Some(first));
        parts.sample_frame(&image, ChannelOrder::Rgb);
        let seed = parts.build(&geometry, &GreenThresholds::default(), |seed| seed);
        proptest::prop_assert!(seed.thresholds.is_valid());
        if let Some(model) = parts.model() {
            let mut mask = std::vec![GREEN; (width * height) as usize];
            model.apply(&image, 0, ChannelOrder::Rgb, &mut Image::new(&mut mask[..], width, height).unwrap());
            let first_row = model.layout().first_row as usize;
            proptest::prop_assert!(mask[..first_row * width as usize].iter().all(|&m| m == NOT_GREEN));
            proptest::prop_assert!(mask.iter().all(|&m| m == GREEN || m == NOT_GREEN));
            // The one-pass filter gives the seed's mask with the model
            // applied, for either byte order, on the whole frame and on a
            // window of its rows.
            for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
                fn view(mask: &mut [u8], width: u32, height: u32) -> Image<&mut [u8], u8> {
                    Image::new(mask, width, height).unwrap()
                }
                let mut reference = std::vec![0u8; (width * height) as usize];
                green_mask(&image, &seed.thresholds, order, &mut view(&mut reference, width, height)).unwrap();
                model.apply(&image, 0, order, &mut view(&mut reference, width, height));
                let mut fused = std::vec![7u8; (width * height) as usize];
                model.filter(&image, 0, order, &seed.thresholds, &mut view(&mut fused, width, height));
                proptest::prop_assert_eq!(&fused, &reference);
                let from = height / 2;
                let window = image.rows_from(from).unwrap();
                let mut part = std::vec![7u8; (width * (height - from)) as usize];
                model.filter(&window, from, order, &seed.thresholds, &mut Image::new(&mut part[..], width, height - from).unwrap());
                proptest::prop_assert_eq!(&part[..], &reference[(from * width) as usize..]);
            }
        }
    }
}

#[test]
fn drawn_cells_are_the_field_cells_nearest_each_pixel() {
    let (data, _) = scene(true);
    let mut storage = Box::new(FieldModelStorage::<HOST_CELLS>::new());
    masks(&data, &mut storage);
    let parts = storage.parts();
    let model = parts.model().unwrap();
    let layout = model.layout();
    let mut drawn = std::vec![0u8; (WIDTH * HEIGHT) as usize];
    model.draw_cells(&mut Image::new(&mut drawn[..], WIDTH, HEIGHT).unwrap());
    // Brute force: the cell whose pixel is nearest, ties to the later one.
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            let expected = y >= layout.first_row && {
                let nearest = |v: u32, origin: u32, cells: u32, last: u32| {
                    (0..cells)
                        .rev()
                        .min_by_key(|&c| (origin + c * layout.step).min(last).abs_diff(v))
                        .unwrap()
                };
                model.is_field_cell(
                    nearest(x, 0, layout.columns, WIDTH - 1),
                    nearest(y, layout.first_row, layout.rows, HEIGHT - 1),
                )
            };
            assert_eq!(
                drawn[(y * WIDTH + x) as usize] == GREEN,
                expected,
                "({x}, {y})"
            );
        }
    }
}

#[test]
fn the_one_pass_filter_equals_the_seed_mask_and_the_model_for_every_test() {
    use crate::obstacle::stages::colour::{
        GreenLut, HsTable, HsTest, LutTest, HS_TABLE_ENTRIES, LUT_WORDS,
    };
    let (data, _) = scene(true);
    let mut storage = Box::new(FieldModelStorage::<HOST_CELLS>::new());
    let (_, reference, seed) = masks(&data, &mut storage);
    let parts = storage.parts();
    let model = parts.model().unwrap();
    let image = Image::with_layout(&data[..], WIDTH, HEIGHT, 3, 3 * WIDTH as usize).unwrap();
    let lut = GreenLut::build(&seed.thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
    let hs = HsTable::build(std::vec![0u16; HS_TABLE_ENTRIES]).unwrap();
    let hs_view = hs.view();
    fn run(test: impl Fn(&mut Image<&mut [u8], u8>)) -> Vec<u8> {
        let mut mask = std::vec![7u8; (WIDTH * HEIGHT) as usize];
        test(&mut Image::new(&mut mask[..], WIDTH, HEIGHT).unwrap());
        mask
    }
    let order = ChannelOrder::Rgb;
    let direct = run(|out| model.filter(&image, 0, order, &seed.thresholds, out));
    let looked_up = run(|out| model.filter(&image, 0, order, &LutTest::of(&lut).unwrap(), out));
    let hs_test = HsTest::of(&hs_view, &seed.thresholds).unwrap();
    let through_hs = run(|out| model.filter(&image, 0, order, &hs_test, out));
    let mut field = FieldLutStorage::new(std::vec![0u32; LUT_WORDS]).unwrap();
    let mut table = field.table();
    let field_test = table.update(&lut, model.colours()).unwrap();
    let seed_test = LutTest::of(&lut).unwrap();
    let with_table =
        run(|out| model.filter_with_table(&image, 0, order, &seed_test, &field_test, out));
    assert!(direct == reference && looked_up == reference && through_hs == reference);
    assert!(with_table == reference);
}

/// `#` non-green, `.` green: the row after [`keep_joined`] on `span`.
fn joined(row: &str, span: core::ops::Range<usize>) -> std::string::String {
    let mut out: Vec<u8> = row
        .bytes()
        .map(|b| if b == b'.' { GREEN } else { NOT_GREEN })
        .collect();
    keep_joined(&mut out, span);
    out.iter()
        .map(|&m| if m == GREEN { '.' } else { '#' })
        .collect()
}

#[test]
fn seed_runs_join_the_green_beside_them_along_the_row() {
    // Span 4..12: the run touching green pixel 12 is kept, the specks
    // joined to nothing are not (pixel 4 next to green 3 is non-green).
    assert_eq!(joined("....##..#.#.....", 4..12), "....#######.....");
    // The run from the span's start joined to green pixel 3.
    assert_eq!(joined("......##..#.....", 4..10), "......#####.....");
    // No green on either side: nothing in the span is green.
    assert_eq!(joined("#..#", 1..3), "####");
    // Green through: unchanged.
    assert_eq!(joined("......", 1..5), "......");
    // At the row's ends: nothing beside the span there.
    assert_eq!(joined("..#..", 0..5), "#####");
    assert_eq!(joined("..#..", 0..4), "###..");
}
