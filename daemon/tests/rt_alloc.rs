//! Zero heap allocations on the control thread's per-cycle path of the rt plumbing: the periodic
//! timer's `wait`, the deadline check and the health publication, counted on this thread by the
//! shared counting allocator.

use strokerd::rt::{ControlHealth, PeriodicTimer, now_ns};

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn a_thousand_waits_allocate_nothing() {
    let mut timer = PeriodicTimer::new(100_000).unwrap();
    let health = ControlHealth::new();
    // Warm-up: the first clock and sleep calls (vDSO lookup) happen outside the count.
    for _ in 0..10 {
        timer.wait();
    }
    let ((misses, skipped), allocs) = alloc_counter::count_in(|| {
        let (mut misses, mut skipped) = (0u64, 0u64);
        for _ in 0..1000 {
            let wake = timer.wait();
            skipped += wake.skipped;
            let done = now_ns();
            let missed = timer.deadline_missed(done);
            misses += u64::from(missed);
            health.record(done, !missed, true);
        }
        (misses, skipped)
    });
    assert_eq!(allocs, 0, "allocations in 1000 cycles ({misses} misses, {skipped} skipped)");
    assert_eq!(timer.sleep_errors(), 0);
}
