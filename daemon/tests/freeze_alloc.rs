//! The frozen-camera detector runs on every captured frame: it allocates nothing.

use strokerd::pipeline::freeze::FreezeDetector;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn a_thousand_frames_allocate_nothing() {
    let mut frames = [vec![0u16; 848 * 480], vec![0u16; 848 * 480]];
    frames[1][12345] = 7;
    let mut d = FreezeDetector::default();
    let (repeats, allocs) =
        alloc_counter::count_in(|| (0..1000).filter(|i| d.repeated(&frames[(i / 2) % 2])).count());
    assert_eq!(allocs, 0);
    assert_eq!(repeats, 500, "every second frame repeats the one before");
}
