//! A camera interface that delivers a frame from flash row by row, as a
//! DCMI with double-buffered line DMA does: two row buffers, one holding
//! the row the detector reads while the other receives the next row. On a
//! board the fill is the DMA's and `next_row` waits for its line interrupt;
//! here the fill is a copy from the frame in flash.

#[cfg(not(feature = "whole-frame"))]
use pitchvision_core::obstacle::drivers::rows::LineSource;

use super::{HEIGHT, WIDTH};

const ROW_BYTES: usize = (WIDTH * 3) as usize;

/// The fixture frame, 320×240 RGB, decoded at build time (in flash).
pub static FRAME: &[u8; ROW_BYTES * HEIGHT as usize] =
    include_bytes!(concat!(env!("OUT_DIR"), "/frame.rgb"));

/// The two row buffers the interface fills in turn.
#[cfg(not(feature = "whole-frame"))]
pub struct RowBuffers([[u8; ROW_BYTES]; 2]);

#[cfg(not(feature = "whole-frame"))]
impl RowBuffers {
    /// Zeroed buffers (a `static` initialiser).
    pub const fn new() -> Self {
        Self([[0; ROW_BYTES]; 2])
    }
}

/// The frame ended: every row was delivered.
#[cfg(not(feature = "whole-frame"))]
#[derive(Debug)]
pub struct FrameEnded;

/// The frame in flash as a line source.
#[cfg(not(feature = "whole-frame"))]
pub struct FlashCamera<'a> {
    rows: &'a mut RowBuffers,
    /// The next row to deliver.
    next: u32,
}

#[cfg(not(feature = "whole-frame"))]
impl<'a> FlashCamera<'a> {
    /// An interface filling `rows`.
    pub fn new(rows: &'a mut RowBuffers) -> Self {
        Self { rows, next: HEIGHT }
    }

    /// Starts a frame: the first row arrives in buffer 0.
    pub fn start_frame(&mut self) {
        self.fill(0);
        self.next = 0;
    }

    /// The transfer of `row` into its buffer (the DMA's job on a board).
    fn fill(&mut self, row: u32) {
        let start = row as usize * ROW_BYTES;
        if let Some(source) = FRAME.get(start..start + ROW_BYTES) {
            self.rows.0[row as usize % 2].copy_from_slice(source);
        }
    }
}

#[cfg(not(feature = "whole-frame"))]
impl LineSource for FlashCamera<'_> {
    type Error = FrameEnded;

    fn next_row(&mut self) -> Result<&[u8], FrameEnded> {
        let row = self.next;
        if row >= HEIGHT {
            return Err(FrameEnded);
        }
        // The next row goes into the other buffer while this one is read.
        if row + 1 < HEIGHT {
            self.fill(row + 1);
        }
        self.next += 1;
        Ok(&self.rows.0[row as usize % 2])
    }
}
