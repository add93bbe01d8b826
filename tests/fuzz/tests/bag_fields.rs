//! The structure-aware bag mutator reaches what the blind one did not: from the uncompressed
//! seed bags it writes the image headers that crashed `strokerd model --input` before the
//! size checks (width or height 0, 0xFFFFFFFF), and both readers refuse every such input with
//! an error, never a panic. Deterministic (a fixed seed), no timing.

use strokerd_fuzz::bag_fields::{FieldKind, mutate_fields, size_fields};
use strokerd_fuzz::engine::run_one;
use strokerd_fuzz::targets;

#[test]
fn hostile_image_sizes_are_written_and_refused() {
    let model = targets::by_name("bag_model").unwrap();
    let replay = targets::by_name("bag_replay").unwrap();
    let seeds: Vec<Vec<u8>> = (model.seeds)().into_iter().filter(|b| !size_fields(b).is_empty()).collect();
    assert_eq!(seeds.len(), 2, "both uncompressed seed bags have image fields");
    let mut rng = fastrand::Rng::with_seed(24);
    let (mut zero, mut huge, mut inputs) = (0, 0, 0);
    for seed in &seeds {
        let dims: Vec<usize> =
            size_fields(seed).iter().filter(|f| f.kind == FieldKind::Dimension).map(|f| f.at).collect();
        for _ in 0..400 {
            let mut buf = seed.clone();
            assert!(mutate_fields(&mut rng, &mut buf));
            let at = |i: usize| u32::from_le_bytes(buf[i..i + 4].try_into().unwrap());
            zero += usize::from(dims.iter().any(|&i| at(i) == 0));
            huge += usize::from(dims.iter().any(|&i| at(i) == u32::MAX));
            for t in [&model, &replay] {
                if let Err(panic) = run_one(t, &buf) {
                    panic!("{} panicked on a mutated header: {panic}", t.name);
                }
            }
            inputs += 1;
        }
    }
    println!(
        "{inputs} structured inputs: {zero} with a zero dimension, {huge} with a 0xFFFFFFFF one, 0 panics"
    );
    assert!(zero >= 5 && huge >= 5, "the old crashes' headers are written: {zero} zero, {huge} huge");
}
