//! The green filter's lookup tables: a [`GreenLut`] (one bit per colour for
//! one set of thresholds) and an [`HsTable`] (every colour's hue and
//! saturation, for any thresholds). Both are built into the caller's
//! storage and equal the direct conversion by construction.

use super::{rgb_to_hsv, GreenThresholds};

/// Words of a [`GreenLut`]: one bit per 24-bit colour, 2 MiB.
pub const LUT_WORDS: usize = (1 << 24) / 32;

/// A bit-packed lookup table over the whole RGB cube: bit `(b << 16) | (g << 8) | r`
/// is set when the colour is green (red in the low byte: the bytes of an RGB
/// pixel read little-endian, so the usual byte order needs no swap). 2 MiB ([`LUT_WORDS`] `u32`s) in a
/// container of the caller's (a `Vec` on the host, a `static` buffer on a
/// board), built once per threshold change; it equals the direct filter by
/// construction and remembers the thresholds it was built for.
pub struct GreenLut<C> {
    bits: C,
    thresholds: GreenThresholds,
}

impl<C: AsRef<[u32]> + AsMut<[u32]>> GreenLut<C> {
    /// Builds the table into `storage`, which must hold [`LUT_WORDS`] words.
    pub fn build(thresholds: &GreenThresholds, mut storage: C) -> Option<Self> {
        let words = storage.as_mut().get_mut(..LUT_WORDS)?;
        for (word_index, word) in words.iter_mut().enumerate() {
            let mut bits = 0u32;
            for bit in 0..32 {
                let colour = (word_index * 32 + bit) as u32;
                let (r, g, b) = (colour as u8, (colour >> 8) as u8, (colour >> 16) as u8);
                bits |= (thresholds.is_green(r, g, b) as u32) << bit;
            }
            *word = bits;
        }
        Some(Self {
            bits: storage,
            thresholds: *thresholds,
        })
    }
}

impl<C: AsRef<[u32]>> GreenLut<C> {
    /// The thresholds the table was built for.
    pub fn thresholds(&self) -> &GreenThresholds {
        &self.thresholds
    }

    /// The table's words, its size known (`None`: storage short of
    /// [`LUT_WORDS`], which [`Self::build`] refuses).
    pub(crate) fn words(&self) -> Option<&[u32; LUT_WORDS]> {
        lut_words(self.bits.as_ref())
    }

    /// A borrowed view of the table.
    pub fn view(&self) -> GreenLut<&[u32]> {
        GreenLut {
            bits: self.bits.as_ref(),
            thresholds: self.thresholds,
        }
    }

    /// Whether an RGB colour is green.
    #[inline(always)]
    pub fn is_green(&self, r: u8, g: u8, b: u8) -> bool {
        let colour = ((b as usize) << 16) | ((g as usize) << 8) | r as usize;
        self.bits
            .as_ref()
            .get(colour >> 5)
            .is_some_and(|word| word >> (colour & 31) & 1 == 1)
    }
}

/// The first [`LUT_WORDS`] of `words` as the table's array (`None`: fewer).
pub(crate) fn lut_words(words: &[u32]) -> Option<&[u32; LUT_WORDS]> {
    words
        .get(..LUT_WORDS)
        .and_then(|words| words.try_into().ok())
}

/// Entries of an [`HsTable`]: one per 24-bit colour, 32 MiB of `u16`s.
pub const HS_TABLE_ENTRIES: usize = 1 << 24;

/// Every colour's OpenCV hue and saturation, precomputed: entry
/// `(b << 16) | (g << 8) | r` (the index of [`GreenLut`]) is `h << 8 | s`.
/// Unlike a [`GreenLut`] it does not depend on the thresholds, so frames
/// whose thresholds change (estimated field colour) are filtered with one
/// lookup and three range tests per pixel ([`super::green_mask_hs`]), and a
/// [`GreenLut`] for new thresholds is built from it without converting
/// colours ([`GreenLut::build_from`]). Value is `max(r, g, b)`, computed
/// per pixel. Host-sized: a board keeps the direct filter.
pub struct HsTable<C> {
    entries: C,
}

impl<C: AsRef<[u16]> + AsMut<[u16]>> HsTable<C> {
    /// Fills `storage`, which must hold [`HS_TABLE_ENTRIES`] entries.
    pub fn build(mut storage: C) -> Option<Self> {
        let entries = storage.as_mut().get_mut(..HS_TABLE_ENTRIES)?;
        for (colour, entry) in entries.iter_mut().enumerate() {
            let hsv = rgb_to_hsv(colour as u8, (colour >> 8) as u8, (colour >> 16) as u8);
            *entry = (hsv.h as u16) << 8 | hsv.s as u16;
        }
        Some(Self { entries: storage })
    }
}

impl<C: AsRef<[u16]>> HsTable<C> {
    /// A borrowed view of the table.
    pub fn view(&self) -> HsTable<&[u16]> {
        HsTable {
            entries: self.entries.as_ref(),
        }
    }

    /// The full table, or `None` if the storage is short.
    pub(super) fn entries(&self) -> Option<&[u16; HS_TABLE_ENTRIES]> {
        self.entries
            .as_ref()
            .get(..HS_TABLE_ENTRIES)
            .and_then(|entries| <&[u16; HS_TABLE_ENTRIES]>::try_from(entries).ok())
    }
}

impl<C: AsRef<[u32]> + AsMut<[u32]>> GreenLut<C> {
    /// [`Self::build`] from an [`HsTable`]: the same bits, without
    /// converting a colour. `None` if either storage is short.
    pub fn build_from<T: AsRef<[u16]>>(
        hs: &HsTable<T>,
        thresholds: &GreenThresholds,
        mut storage: C,
    ) -> Option<Self> {
        let entries = hs.entries()?;
        let words = storage.as_mut().get_mut(..LUT_WORDS)?;
        let test = RangeTest::new(thresholds);
        for (index, (word, colours)) in words.iter_mut().zip(entries.chunks_exact(32)).enumerate() {
            let base = index as u32 * 32;
            let mut bits = 0u32;
            for (bit, &entry) in colours.iter().enumerate() {
                bits |= (test.passes(entry, value_of(base + bit as u32)) as u32) << bit;
            }
            *word = bits;
        }
        Some(Self {
            bits: storage,
            thresholds: *thresholds,
        })
    }
}

/// `max(r, g, b)` of a colour index `(b << 16) | (g << 8) | r`.
#[inline(always)]
pub(super) fn value_of(colour: u32) -> u8 {
    (colour as u8)
        .max((colour >> 8) as u8)
        .max((colour >> 16) as u8)
}

/// The thresholds as wrapping range tests: `x` is in `min..=max` exactly
/// when `x - min` (mod 256) is at most `max - min`; thresholds with a
/// bound pair out of order hold no colour, as in [`GreenThresholds::contains`].
#[derive(Clone, Copy)]
pub(super) struct RangeTest {
    ordered: bool,
    h_min: u8,
    h_span: u8,
    s_min: u8,
    s_span: u8,
    v_min: u8,
    v_span: u8,
}

impl RangeTest {
    pub(super) fn new(t: &GreenThresholds) -> Self {
        Self {
            ordered: t.h_min <= t.h_max && t.s_min <= t.s_max && t.v_min <= t.v_max,
            h_min: t.h_min,
            h_span: t.h_max.wrapping_sub(t.h_min),
            s_min: t.s_min,
            s_span: t.s_max.wrapping_sub(t.s_min),
            v_min: t.v_min,
            v_span: t.v_max.wrapping_sub(t.v_min),
        }
    }

    /// Whether a colour with table entry `h << 8 | s` and value `v` passes.
    #[inline(always)]
    pub(super) fn passes(&self, entry: u16, v: u8) -> bool {
        self.passes_hue_saturation(entry) & self.passes_value(v)
    }

    /// Whether the hue and saturation of table entry `h << 8 | s` pass.
    #[inline(always)]
    pub(super) fn passes_hue_saturation(&self, entry: u16) -> bool {
        let (h, s) = ((entry >> 8) as u8, entry as u8);
        (h.wrapping_sub(self.h_min) <= self.h_span) & (s.wrapping_sub(self.s_min) <= self.s_span)
    }

    /// Whether value `v` passes (and the thresholds hold any colour).
    #[inline(always)]
    pub(super) fn passes_value(&self, v: u8) -> bool {
        self.ordered & (v.wrapping_sub(self.v_min) <= self.v_span)
    }
}
