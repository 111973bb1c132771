//! Reading a target's parameters out of the fuzzer's bytes.
//!
//! Numbers are read through a tag byte so that both sides of every check
//! are reached: most tags give a value spread over the range a target
//! names (`lo..=hi` from the next two bytes), the top ones give the values
//! that break naive code (NaN, ±∞, ±0, the extremes of `f32`). The seeds
//! write values with [`encode_value`], its inverse on the spread tags.
//! Past the end every read gives zero.

/// Tags at and above this one select [`SPECIALS`].
pub const SPECIAL_TAG: u8 = 240;

/// The values of the special tags, in order.
pub const SPECIALS: [f32; 16] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    0.0,
    -0.0,
    f32::MAX,
    f32::MIN,
    f32::MIN_POSITIVE,
    -f32::MIN_POSITIVE,
    f32::EPSILON,
    1.0,
    -1.0,
    1e-30,
    1e30,
    -1e30,
    0.5,
];

/// A cursor over the fuzzer's bytes.
pub struct Bytes<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Bytes<'a> {
    /// Reads from the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, at: 0 }
    }

    /// The next byte (0 past the end).
    pub fn byte(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at = self.at.saturating_add(1);
        b
    }

    /// The next two bytes, little-endian.
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.byte(), self.byte()])
    }

    /// The next four bytes as an `f32`'s bits (any value, NaN included).
    pub fn raw_f32(&mut self) -> f32 {
        f32::from_bits(u32::from_le_bytes([
            self.byte(),
            self.byte(),
            self.byte(),
            self.byte(),
        ]))
    }

    /// A number: a special value, or one spread over `lo..=hi`.
    pub fn value(&mut self, lo: f32, hi: f32) -> f32 {
        let tag = self.byte();
        if tag >= SPECIAL_TAG {
            return SPECIALS[usize::from(tag - SPECIAL_TAG)];
        }
        lo + (hi - lo) * f32::from(self.u16()) / f32::from(u16::MAX)
    }

    /// The bytes not read yet.
    pub fn rest(&self) -> &'a [u8] {
        self.data.get(self.at..).unwrap_or(&[])
    }
}

/// The bytes [`Bytes::value`] reads back as the value of `lo..=hi`
/// nearest `v` (clamped to the range).
pub fn encode_value(v: f32, lo: f32, hi: f32) -> [u8; 3] {
    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    let q = (t * f32::from(u16::MAX)).round() as u16;
    let [a, b] = q.to_le_bytes();
    [0, a, b]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_read_back_within_a_step() {
        for v in [-3.0f32, 0.0, 0.37, 1.5, 2.0] {
            let bytes = encode_value(v, -1.0, 2.0);
            let back = Bytes::new(&bytes).value(-1.0, 2.0);
            assert!(
                (back - v.clamp(-1.0, 2.0)).abs() <= 3.0 / 65535.0,
                "{v} -> {back}"
            );
        }
        let mut specials = Bytes::new(&[240, 241, 255]);
        assert!(specials.value(0.0, 1.0).is_nan());
        assert_eq!(specials.value(0.0, 1.0), f32::INFINITY);
        assert_eq!(specials.value(0.0, 1.0), 0.5);
        assert_eq!(specials.value(0.0, 1.0), 0.0, "past the end");
    }
}
