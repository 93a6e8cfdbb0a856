//! Per-thread heap accounting, so the harness can bound the memory one input costs.
//!
//! Why per thread: a test binary runs its tests on several threads at once; a global counter
//! would charge one reader for another's allocations. Memory freed on another thread than it
//! was allocated on is credited to the freeing thread (readers do not do that; the counters
//! are signed so it cannot wrap).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::io::Write;

thread_local! {
    static CURRENT: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
    /// Largest single request allowed on this thread (bytes); `usize::MAX` outside a case.
    static LIMIT: Cell<usize> = const { Cell::new(usize::MAX) };
    /// The case running on this thread, for the message when a request is refused.
    static CASE: Cell<(&'static str, u64)> = const { Cell::new(("", 0)) };
}

/// The system allocator with per-thread counters of live and peak bytes. Install it in a test
/// binary with `#[global_allocator] static A: fuzzkit::CountingAlloc = fuzzkit::CountingAlloc;`.
///
/// During a case, a single request above the target's memory limit is refused (null), which
/// aborts the process with the allocation-failure message; the allocator first writes the
/// target and case index to stderr so the input can be regenerated. A refused request is a
/// reader that trusts a size declared in the file: the fix is a cap in the reader.
pub struct CountingAlloc;

fn track(delta: isize) {
    let _ = CURRENT.try_with(|c| {
        let now = c.get() + delta;
        c.set(now);
        let _ = PEAK.try_with(|p| {
            if now > p.get() {
                p.set(now)
            }
        });
    });
}

fn over_limit(size: usize) -> bool {
    let limit = LIMIT.try_with(|l| l.get()).unwrap_or(usize::MAX);
    if size <= limit {
        return false;
    }
    let (name, case) = CASE.try_with(|c| c.get()).unwrap_or(("?", 0));
    // No allocation here: a fixed buffer and an unbuffered stderr.
    let mut buf = [0u8; 256];
    let mut cursor = std::io::Cursor::new(&mut buf[..]);
    let _ = writeln!(
        cursor,
        "fuzzkit: target '{name}' case {case} asked for {size} bytes in one allocation \
         (limit {limit}); reproduce with ENDONAV_FUZZ_ONLY={case}"
    );
    let n = cursor.position() as usize;
    let _ = std::io::stderr().write_all(&buf[..n]);
    true
}

// SAFETY: every method forwards to `System` with the caller's layout and pointer unchanged;
// the bookkeeping touches only const-initialised thread-locals without destructors and never
// allocates or unwinds.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if over_limit(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded unchanged (see the impl's comment).
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            track(layout.size() as isize);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if over_limit(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded unchanged.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            track(layout.size() as isize);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged.
        unsafe { System.dealloc(ptr, layout) };
        track(-(layout.size() as isize));
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if over_limit(new_size) {
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded unchanged.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            track(new_size as isize - layout.size() as isize);
        }
        p
    }
}

/// Starts accounting a case on this thread: peak := current, the single-request limit set.
pub(crate) fn begin_case(name: &'static str, case: u64, limit_bytes: usize) {
    let now = CURRENT.with(|c| c.get());
    PEAK.with(|p| p.set(now));
    LIMIT.with(|l| l.set(limit_bytes));
    CASE.with(|c| c.set((name, case)));
}

/// Ends a case: lifts the limit and returns the peak growth in bytes since [`begin_case`]
/// (0 when the binary does not install [`CountingAlloc`]).
pub(crate) fn end_case(start_current: isize) -> usize {
    LIMIT.with(|l| l.set(usize::MAX));
    let peak = PEAK.with(|p| p.get());
    (peak - start_current).max(0) as usize
}

/// Live bytes on this thread now (0 without [`CountingAlloc`]).
pub(crate) fn current() -> isize {
    CURRENT.with(|c| c.get())
}
