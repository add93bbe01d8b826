//! Behaviour of the synthetic frame: determinism, label layout, depths, noise statistics.

use super::*;

fn render(cfg: &SynthConfig) -> SynthFrame {
    SynthBack::try_new(cfg).unwrap().render()
}

fn count(f: &SynthFrame, label: i8) -> usize {
    f.labels.iter().filter(|&&l| l == label).count()
}

#[test]
fn same_seed_same_frame_other_seed_other_back() {
    let cfg = SynthConfig { seed: 7, ..Default::default() };
    let a = render(&cfg);
    assert_eq!(a, render(&cfg));
    let b = render(&SynthConfig { seed: 8, ..Default::default() });
    assert_ne!(a.depth, b.depth);
    assert_eq!(a.depth.len(), 848 * 480);
    assert_eq!(a.intrinsics.fx, 425.0);
    assert_eq!(a.depth_scale, 0.001);
}

#[test]
fn labels_are_plausible_and_back_depths_in_range() {
    for seed in [0, 1, 2] {
        let f = render(&SynthConfig { seed, ..Default::default() });
        let back = count(&f, TORSO_BACK);
        // 0.40 m × 0.60 m (shoulders to hips) at 1.0–1.1 m with fx = 425 px covers ~36k pixels;
        // the brief's "> 50k" would need a ~0.85 m distance or a 20 % larger back.
        assert!((30_000..45_000).contains(&back), "seed {seed}: {back} back pixels");
        for l in
            [labels::LEFT_UPPER_ARM_BACK, labels::RIGHT_UPPER_ARM_BACK, labels::LEFT_FACE, labels::RIGHT_FACE]
        {
            assert!(count(&f, l) > 1_000, "seed {seed}: label {l} has {} pixels", count(&f, l));
        }
        assert!(count(&f, labels::BACKGROUND) > 100_000);
        let mut valid_back = 0;
        for (d, l) in f.depth.iter().zip(&f.labels) {
            if *d == 0 {
                continue;
            }
            let z = *d as f64 * 0.001;
            match *l {
                TORSO_BACK => {
                    valid_back += 1;
                    assert!((0.85..=1.25).contains(&z), "back depth {z}");
                }
                labels::LEFT_UPPER_ARM_BACK | labels::RIGHT_UPPER_ARM_BACK => {
                    assert!((0.9..=1.25).contains(&z))
                }
                labels::BACKGROUND => assert!((2.3..=2.7).contains(&z), "wall depth {z}"),
                _ => {}
            }
        }
        // About 2 % i.i.d. dropouts plus the grazing sides.
        let kept = valid_back as f64 / back as f64;
        assert!((0.85..0.985).contains(&kept), "seed {seed}: {kept} of back pixels have depth");
    }
}

#[test]
fn noise_statistics_match_the_config_on_the_flat_wall() {
    let noisy = SynthConfig { seed: 3, ..Default::default() };
    let clean = SynthConfig { noise_1m: 0.0, ..noisy.clone() };
    let (a, b) = (render(&noisy), render(&clean));
    // Same seed and dropout: the same pixels drop out, only the noise differs.
    assert_eq!(
        a.depth.iter().map(|&d| d == 0).collect::<Vec<_>>(),
        b.depth.iter().map(|&d| d == 0).collect::<Vec<_>>()
    );
    let rms = |label: i8| {
        let diffs: Vec<f64> = (0..a.depth.len())
            .filter(|&i| a.labels[i] == label && a.depth[i] != 0)
            .map(|i| (a.depth[i] as f64 - b.depth[i] as f64) * 0.001)
            .collect();
        (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt()
    };
    // Wall at 2.5 m: 0.0015 · 2.5² = 9.4 mm (quantisation adds ~0.4 mm in quadrature).
    let wall = rms(labels::BACKGROUND);
    assert!((0.0085..0.0105).contains(&wall), "wall rms {wall}");
    // Back at ~1.0–1.1 m: ~1.5–1.8 mm.
    let back = rms(TORSO_BACK);
    assert!((0.0012..0.0025).contains(&back), "back rms {back}");
}

#[test]
fn back_is_centred_and_the_mask_is_needed() {
    let f = render(&SynthConfig::default());
    let (w, h) = (848usize, 480usize);
    // The centre pixel is back, at ~1 m.
    assert_eq!(f.labels[(h / 2) * w + w / 2], TORSO_BACK);
    // The arms overlap the back's depth range: depth alone cannot separate them.
    let range = |label: i8| {
        let z: Vec<u16> = (0..f.depth.len())
            .filter(|&i| f.labels[i] == label && f.depth[i] != 0)
            .map(|i| f.depth[i])
            .collect();
        (*z.iter().min().unwrap(), *z.iter().max().unwrap())
    };
    let (b0, b1) = range(TORSO_BACK);
    let (a0, a1) = range(labels::LEFT_UPPER_ARM_BACK);
    assert!(a0 < b1 && a1 > b0, "arm {a0}..{a1} vs back {b0}..{b1}");
}

#[test]
fn invalid_config_names_the_key() {
    let bad = SynthConfig { wall_m: 1.2, ..Default::default() };
    assert!(matches!(SynthBack::try_new(&bad), Err(Error::InvalidConfig { key: "synth.wall_m", .. })));
    let bad = SynthConfig { fx: 0.0, ..Default::default() };
    assert!(matches!(SynthBack::try_new(&bad), Err(Error::InvalidConfig { key: "camera.fx", .. })));
}
