//! The paper's stages, each a pure kernel over rows or an image view, with
//! its own tests, in pipeline order:
//! 1. [`colour`]: RGB → HSV (OpenCV's 8-bit convention) → inclusive
//!    thresholds → green mask; or, by default in the tools, the
//!    [`field_model`] of the frame, seeded by the thresholds
//!    [`field_colour`] estimates;
//! 2. [`opening`]: erode, then dilate the green mask, which removes specks
//!    of fake green on objects;
//! 3. [`distance`]: two-pass 5-7-11 chamfer distance from every non-green
//!    pixel to the nearest green one, whole or bounded to a window of rows;
//! 4. [`threshold`], line removal: a pixel survives where its distance
//!    exceeds `√2 · L/2 + margin`, against the scale grid's line-width map;
//! 5. [`clusters`]: 8-connected clusters of the survivors, over the whole
//!    label image, or row by row ([`row_clusters`]) where no label image
//!    is kept;
//! 6. [`points`]: each cluster's lowest pixel per column, walked down to the
//!    object's boundary and projected to the ground; then [`objects`]:
//!    shadow points and one object per cluster.
//!
//! A stage knows nothing of how it is scheduled: the drivers
//! ([`super::drivers`]) call these kernels on a whole frame, on strips or
//! on a stream of rows. Every kernel returns [`super::ObstacleError`] and
//! never panics or allocates.

pub mod clusters;
pub mod colour;
pub mod distance;
pub mod field_colour;
pub mod field_model;
pub mod objects;
pub mod opening;
pub mod points;
pub mod row_clusters;
pub mod threshold;

use colour::{GreenLut, HsTable, HsTest, LutTest, GREEN};
use field_colour::{FieldColour, GreenSource};
use field_model::FieldModel;
use opening::MorphologyScratch;

use super::{ObstacleConfig, ObstacleError};
use crate::image::Image;

/// What stage 1 uses beside the frame: the settings, this frame's
/// thresholds, their tables and, in [`super::GreenMode::Auto`], the field
/// model.
#[derive(Clone, Copy)]
pub(crate) struct GreenFilter<'a> {
    pub(crate) config: &'a ObstacleConfig,
    pub(crate) green: FieldColour,
    pub(crate) green_lut: Option<&'a GreenLut<&'a [u32]>>,
    pub(crate) hs_table: Option<&'a HsTable<&'a [u16]>>,
    pub(crate) model: Option<FieldModel<'a>>,
    /// The model's lookup table ([`field_model::FieldLut::update`]) for
    /// `green_lut` and `model`: with both, one lookup a pixel.
    pub(crate) field_lut: Option<LutTest<'a>>,
}

/// Stage 1 on rows of the frame from `first_y` down. The lookup table
/// serves the thresholds it was built for; estimated ones that differ take
/// the hue–saturation table, else the direct conversion (all three give the
/// same mask). A lookup table built for other thresholds than the
/// configured fixed ones is an error. With a field model, which decides by
/// position and colour, the test runs inside its one pass
/// ([`field_model::FieldModel::filter`], the mask of
/// [`field_model::FieldModel::apply`] on the test's).
pub(crate) fn green_filter<CF: AsRef<[u8]>, CM: AsRef<[u8]> + AsMut<[u8]>>(
    frame: &Image<CF, u8>,
    first_y: u32,
    filter: &GreenFilter<'_>,
    mask: &mut Image<CM, u8>,
) -> Result<(), ObstacleError> {
    let GreenFilter {
        config,
        green,
        green_lut,
        hs_table,
        model,
        field_lut,
    } = *filter;
    let thresholds = green.thresholds;
    let order = config.channel_order;
    let lut = match green_lut {
        Some(lut) if *lut.thresholds() == thresholds => Some(lut),
        Some(_) if green.source == GreenSource::Fixed => return Err(ObstacleError::LutMismatch),
        _ => None,
    };
    let Some(model) = model else {
        return match (lut, hs_table) {
            (Some(lut), _) => colour::green_mask_lut(frame, lut, order, mask),
            (_, Some(table)) => colour::green_mask_hs(frame, table, &thresholds, order, mask),
            _ => colour::green_mask(frame, &thresholds, order, mask),
        };
    };
    colour::check_sizes(frame, mask)?;
    match (lut, hs_table) {
        (Some(lut), _) => match field_lut {
            Some(field) => {
                model.filter_with_table(frame, first_y, order, &LutTest::of(lut)?, &field, mask)
            }
            None => model.filter(frame, first_y, order, &LutTest::of(lut)?, mask),
        },
        (_, Some(table)) => model.filter(
            frame,
            first_y,
            order,
            &HsTest::of(table, &thresholds)?,
            mask,
        ),
        _ => model.filter(frame, first_y, order, &thresholds, mask),
    }
    Ok(())
}

/// Stage 2 with the config's element and radius on a mask, with `temp` as
/// its second mask.
pub(crate) fn open<CM, CT>(
    config: &ObstacleConfig,
    mask: &mut Image<CM, u8>,
    temp: &mut Image<CT, u8>,
    scratch: MorphologyScratch<'_>,
) -> Result<(), ObstacleError>
where
    CM: AsRef<[u8]> + AsMut<[u8]>,
    CT: AsRef<[u8]> + AsMut<[u8]>,
{
    opening::open(
        mask,
        temp,
        config.opening_element,
        config.opening_radius,
        GREEN,
        scratch,
    )
}
