//! A global allocator that counts the allocations of each thread, for the
//! oracle "the core allocates nothing". A program that runs the targets
//! installs it:
//!
//! ```ignore
//! #[global_allocator]
//! static ALLOCATOR: pitchvision_fuzz::CountingAllocator = pitchvision_fuzz::CountingAllocator;
//! ```
//!
//! Where it is not installed, [`allocations_in`] says so instead of
//! counting nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use crate::Violation;

thread_local! {
    // Const-initialised: reading it never allocates.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// The system allocator, counting each thread's allocations and
/// reallocations.
pub struct CountingAllocator;

fn count() {
    // `try_with`: a thread's allocations after its locals are gone are not
    // counted (nothing under test runs then).
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: every call is passed to `System` unchanged; the count is a
// thread-local cell that neither allocates nor unwinds.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract is `System`'s.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// This thread's allocations so far.
fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Runs `f` and returns its result with the allocations it made on this
/// thread; an error if the counting allocator is not installed.
pub fn allocations_in<T>(f: impl FnOnce() -> T) -> Result<(T, u64), Violation> {
    let before = allocations();
    drop(std::hint::black_box(Box::new(0u8)));
    if allocations() == before {
        return Err(Violation(
            "the counting allocator is not installed (#[global_allocator])".into(),
        ));
    }
    let start = allocations();
    let value = f();
    Ok((value, allocations() - start))
}
