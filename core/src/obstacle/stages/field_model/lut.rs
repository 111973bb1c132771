//! The field model's lookup table ([`FieldLut`]): the seed's
//! [`GreenLut`] with the frame's field colours set, so that a pixel of a
//! square with a field corner is decided by one lookup, as on the fixed
//! thresholds' path, instead of the seed's table and then the field's.
//!
//! A field colour is a cell of the 5-bit colour cube ([`super::table`]):
//! 8 × 8 × 8 colours, which in the [`GreenLut`]'s layout (bit
//! `b << 16 | g << 8 | r`) are 8 neighbouring bits of 64 words. The table
//! is kept in step frame by frame: the cells the last frame set and this
//! one does not get the seed's bits back, the new ones are set, and the
//! rest is not touched (the fixture frames' fields hold 94 to 212 cells,
//! so an update writes some 10 000 to 30 000 words of the 524 288). A seed
//! table of other thresholds is copied whole first.

use super::table::TABLE_WORDS;
use crate::obstacle::stages::colour::{GreenLut, GreenThresholds, LutTest, LUT_WORDS};

/// The memory of a [`FieldLut`]: the table's words (a container of the
/// caller's, [`LUT_WORDS`] of them, 2 MiB), the seed it holds and the
/// field colours set in it.
pub struct FieldLutStorage<C> {
    words: C,
    seed: Option<GreenThresholds>,
    applied: [u32; TABLE_WORDS],
}

/// A [`FieldLutStorage`] as the drivers borrow it ([`crate::obstacle::Buffers::field_lut`]).
pub struct FieldLut<'a> {
    words: &'a mut [u32],
    seed: &'a mut Option<GreenThresholds>,
    applied: &'a mut [u32; TABLE_WORDS],
}

impl<C: AsRef<[u32]> + AsMut<[u32]>> FieldLutStorage<C> {
    /// Storage over `words`, which must hold [`LUT_WORDS`] (else `None`);
    /// it holds no table until the first [`FieldLut::update`].
    pub fn new(words: C) -> Option<Self> {
        if words.as_ref().len() < LUT_WORDS {
            return None;
        }
        Some(Self {
            words,
            seed: None,
            applied: [0; TABLE_WORDS],
        })
    }

    /// The storage as the drivers take it.
    pub fn table(&mut self) -> FieldLut<'_> {
        FieldLut {
            words: self.words.as_mut(),
            seed: &mut self.seed,
            applied: &mut self.applied,
        }
    }
}

impl FieldLut<'_> {
    /// Brings the table to `seed`'s bits with the field colours `colours`
    /// (a [`super::FieldModel`]'s) set, and returns its test: a colour is
    /// green in it where `seed` or `colours` holds it. `None` where either
    /// table is short of [`LUT_WORDS`].
    pub fn update<S: AsRef<[u32]>>(
        &mut self,
        seed: &GreenLut<S>,
        colours: &[u32; TABLE_WORDS],
    ) -> Option<LutTest<'_>> {
        let words = self
            .words
            .get_mut(..LUT_WORDS)
            .and_then(|words| <&mut [u32; LUT_WORDS]>::try_from(words).ok())?;
        let seed_words = seed.words()?;
        if *self.seed != Some(*seed.thresholds()) {
            words.copy_from_slice(seed_words);
            self.applied.fill(0);
            *self.seed = Some(*seed.thresholds());
        }
        for (cube_word, (applied, &wanted)) in self.applied.iter_mut().zip(colours).enumerate() {
            let (gone, new) = (*applied & !wanted, wanted & !*applied);
            for_each_bit(gone, |blue| {
                for_cell(cube_word, blue, |word, bits| {
                    if let (Some(out), Some(&seed)) = (words.get_mut(word), seed_words.get(word)) {
                        *out = (*out & !bits) | (seed & bits);
                    }
                })
            });
            for_each_bit(new, |blue| {
                for_cell(cube_word, blue, |word, bits| {
                    if let Some(out) = words.get_mut(word) {
                        *out |= bits;
                    }
                })
            });
            *applied = wanted;
        }
        LutTest::of_words(&words[..])
    }
}

/// Calls `visit` with each set bit's index.
#[inline(always)]
fn for_each_bit(mut bits: u32, mut visit: impl FnMut(u32)) {
    while bits != 0 {
        visit(bits.trailing_zeros());
        bits &= bits - 1;
    }
}

/// The 64 [`GreenLut`] words of the 5-bit cell at `cube_word` (its red and
/// green, [`super::table`]'s word) and `blue` (its bit), with the mask of
/// its 8 bits in each: red `8·r5 .. 8·r5 + 8` is the word's bits
/// `8·(r5 mod 4) ..` and word offset `r5 / 4`; green adds `g << 3`, blue
/// `b << 11`.
#[inline(always)]
fn for_cell(cube_word: usize, blue: u32, mut visit: impl FnMut(usize, u32)) {
    let (r5, g5, b5) = (cube_word >> 5, cube_word & 31, blue as usize);
    let bits = 0xffu32 << (8 * (r5 & 3));
    for b in 8 * b5..8 * b5 + 8 {
        for g in 8 * g5..8 * g5 + 8 {
            // Below LUT_WORDS for every cell (at most 7 | 255 << 3 | 255 << 11).
            visit((r5 >> 2) | g << 3 | b << 11, bits);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::vec;

    use super::*;
    use crate::obstacle::stages::colour::{ColourTest, GREEN};
    use crate::obstacle::stages::field_model::table;

    /// Field colours of the 5-bit cube from a few colours (each cell set
    /// as the table's build would, without the widening).
    fn colours(of: &[[u8; 3]]) -> [u32; TABLE_WORDS] {
        let mut colours = [0u32; TABLE_WORDS];
        for &[r, g, b] in of {
            colours[((r as usize >> 3) << 5) | (g as usize >> 3)] |= 1 << (b >> 3);
        }
        colours
    }

    /// Every colour of the cube against its definition: green in the
    /// table where the seed's thresholds or the field's colours hold it.
    fn check(test: &LutTest<'_>, seed: &GreenThresholds, field: &[u32; TABLE_WORDS]) {
        for colour in 0..1u32 << 24 {
            let (r, g, b) = (colour as u8, (colour >> 8) as u8, (colour >> 16) as u8);
            let expected = seed.is_green(r, g, b) || table::contains(field, r, g, b);
            assert_eq!(test.test(colour) == GREEN, expected, "{r} {g} {b}");
        }
    }

    #[test]
    fn the_table_is_the_seed_or_the_field_colours_frame_after_frame() {
        let first = GreenThresholds::default();
        let second = GreenThresholds {
            h_min: 40,
            ..GreenThresholds::default()
        };
        let seeds = [first, second].map(|t| GreenLut::build(&t, vec![0u32; LUT_WORDS]).unwrap());
        let mut storage = FieldLutStorage::new(vec![0u32; LUT_WORDS]).unwrap();
        // Cells with colours the seed holds and does not, at the cube's
        // corners and edges (red 0 and 255, every byte of a word's bits).
        let a = colours(&[[40, 140, 50], [0, 0, 0], [255, 255, 255], [200, 200, 200]]);
        let b = colours(&[[40, 140, 50], [60, 30, 250], [8, 255, 16], [255, 0, 0]]);
        for (seed, field) in [
            (0, &a),
            (0, &b),
            (0, &[0; TABLE_WORDS]),
            (1, &a),
            (1, &b),
            (0, &b),
        ] {
            let mut table = storage.table();
            let test = table.update(&seeds[seed], field).unwrap();
            check(&test, seeds[seed].thresholds(), field);
        }
        // Short storage is refused, not read past.
        assert!(FieldLutStorage::new(vec![0u32; LUT_WORDS - 1]).is_none());
    }
}
