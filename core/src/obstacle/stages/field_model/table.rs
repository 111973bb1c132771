//! The field's colours: a bit per colour of 5 bits a channel (32 768 bits,
//! 4 KiB). A colour enters where a field cell has it; its 26 neighbours in
//! that cube enter where two field cells have it (a colour seen once may be
//! noise, one seen twice is the field's and so are its near shades).
//!
//! Bit `(r >> 3) << 10 | (g >> 3) << 5 | (b >> 3)`: a word is a line of the
//! cube along blue, so the widening is shifts along blue and ORs of
//! neighbouring words along green and red.

/// Words of the table.
pub const TABLE_WORDS: usize = 1 << 10;

fn index(r: u8, g: u8, b: u8) -> (usize, u32) {
    (((r as usize >> 3) << 5) | (g as usize >> 3), b as u32 >> 3)
}

/// Whether `colours` holds a colour.
pub(super) fn contains(colours: &[u32; TABLE_WORDS], r: u8, g: u8, b: u8) -> bool {
    let (word, bit) = index(r, g, b);
    colours[word] >> bit & 1 != 0
}

/// Fills `colours` with those of the thumbnail's cells whose `flags` have
/// `field`, widened as the module says; `twice` is scratch.
pub(super) fn build(
    thumbnail: &[[u8; 3]],
    flags: &[u8],
    field: u8,
    colours: &mut [u32; TABLE_WORDS],
    twice: &mut [u32; TABLE_WORDS],
) {
    colours.fill(0);
    twice.fill(0);
    for (&[r, g, b], _) in thumbnail
        .iter()
        .zip(flags)
        .filter(|(_, &flags)| flags & field != 0)
    {
        let (word, bit) = index(r, g, b);
        twice[word] |= colours[word] & (1 << bit);
        colours[word] |= 1 << bit;
    }
    // Widen `twice` by one step each way: along blue within each word, then
    // along green (neighbouring words), then along red (neighbouring
    // planes of 32 words), each in place with a copy of the line before.
    for word in twice.iter_mut() {
        *word |= (*word << 1) | (*word >> 1);
    }
    for plane in twice.chunks_exact_mut(32) {
        let mut before = 0u32;
        for g in 0..32 {
            let here = plane[g];
            let after = plane.get(g + 1).copied().unwrap_or(0);
            plane[g] = before | here | after;
            before = here;
        }
    }
    let mut before = [0u32; 32];
    for r in 0..32 {
        let start = r * 32;
        let mut here = [0u32; 32];
        here.copy_from_slice(&twice[start..start + 32]);
        for g in 0..32 {
            let after = twice.get(start + 32 + g).copied().unwrap_or(0);
            twice[start + g] = before[g] | here[g] | after;
        }
        before = here;
    }
    for (colour, widened) in colours.iter_mut().zip(twice.iter()) {
        *colour |= widened;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table by brute force: every colour against every field sample.
    fn brute(samples: &[[u8; 3]]) -> impl Fn(u8, u8, u8) -> bool + '_ {
        move |r, g, b| {
            let q = |[r, g, b]: [u8; 3]| [r >> 3, g >> 3, b >> 3];
            let c = q([r, g, b]);
            let seen = |target: [u8; 3]| samples.iter().filter(|&&s| q(s) == target).count();
            if seen(c) > 0 {
                return true;
            }
            samples.iter().any(|&s| {
                let s = q(s);
                (0..3).all(|i| s[i].abs_diff(c[i]) <= 1) && seen(s) >= 2
            })
        }
    }

    #[test]
    fn the_table_equals_the_brute_force_rule() {
        let samples = [
            [40, 140, 50],
            [41, 141, 49],
            [200, 200, 200],
            [0, 0, 0],
            [0, 1, 2],
            [255, 255, 255],
            [255, 250, 248],
            [100, 8, 250],
        ];
        let flags = [1u8; 8];
        let (mut colours, mut twice) = ([0u32; TABLE_WORDS], [0u32; TABLE_WORDS]);
        build(&samples, &flags, 1, &mut colours, &mut twice);
        let expected = brute(&samples);
        for r in (0..=255u8).step_by(4) {
            for g in (0..=255u8).step_by(4) {
                for b in 0..=255u8 {
                    assert_eq!(
                        contains(&colours, r, g, b),
                        expected(r, g, b),
                        "{r} {g} {b}"
                    );
                }
            }
        }
        // Cells without the flag add nothing.
        build(&samples, &[0u8; 8], 1, &mut colours, &mut twice);
        assert!(colours.iter().all(|&w| w == 0));
    }
}
