//! A counting global allocator for the tests that prove a stage allocates nothing after warm-up.
//!
//! Counts are kept per thread as well as in total, because the test harness runs tests on
//! parallel threads and a daemon test wants the count of one thread (control, tracker) alone.
//! Install it in a test binary with
//! `#[global_allocator] static A: alloc_counter::Counting = alloc_counter::Counting;`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

static TOTAL: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Const-initialised and without a destructor: touching it never allocates.
    static THREAD: Cell<usize> = const { Cell::new(0) };
}

/// Forwards to the system allocator and counts every allocation and reallocation.
pub struct Counting;

#[inline]
fn count() {
    TOTAL.fetch_add(1, Ordering::Relaxed);
    let _ = THREAD.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every method forwards its arguments unchanged to `System`, which upholds the
// GlobalAlloc contract; the counting touches only an atomic and a const thread-local Cell.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract for `alloc` is passed on unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: as for `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was returned by `System` for `layout` (all allocations go through here).
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: as for `dealloc`, and `new_size` is the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations made by the calling thread so far.
pub fn this_thread() -> usize {
    THREAD.try_with(Cell::get).unwrap_or(0)
}

/// Allocations made by all threads so far.
pub fn total() -> usize {
    TOTAL.load(Ordering::Relaxed)
}

/// Runs `f` and returns its result with the number of allocations the calling thread made in it.
pub fn count_in<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = this_thread();
    let r = f();
    (r, this_thread() - before)
}
