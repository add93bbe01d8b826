//! Benchmark of the simulated D435 renderer: 300 frames (10 s at 30 fps) at 848x480 of a curved,
//! back-like patch (0.40 × 0.55 m at 1 m) rotating slowly, a robot-arm capsule crossing it and a
//! wall, with the default sensor model and typical label noise. Prints frames per second and the
//! median and worst frame time; the issue asks for > 60 fps (a 60 s scene in under 30 s). Then
//! the colour image of each frame ([`DepthRenderer::colour`]), timed on its own: its median and
//! worst, and its median as a share of the depth and label render's.
//!
//! `cargo bench -p strokerd --bench sim_render [-- --frames N]`

use rt_core::extract::TORSO_BACK;
use rt_core::{Point, Real};
use std::time::Instant;
use strokerd::camera::sim::curved_back::CurvedBack;
use strokerd::camera::sim::{DepthRenderer, LabelNoiseConfig, Primitive, RenderConfig};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let frames: usize =
        a.iter().position(|x| x == "--frames").and_then(|i| a.get(i + 1)?.parse().ok()).unwrap_or(300);
    let cfg = RenderConfig { labels: LabelNoiseConfig::typical(), ..RenderConfig::d435_848x480() };
    let mut r = DepthRenderer::new(&cfg);
    let n = (cfg.intrinsics.width * cfg.intrinsics.height) as usize;
    let (mut depth, mut labels, mut rgb) = (vec![0u16; n], vec![0i8; n], vec![0u8; 3 * n]);
    let mut times = Vec::with_capacity(frames);
    let mut colour_times = Vec::with_capacity(frames);
    let mut valid = 0u64;
    let start = Instant::now();
    for k in 0..frames {
        let t = k as Real / 30.0;
        let back = CurvedBack { yaw: (0.6 * t).to_radians() * 10.0, side_label: TORSO_BACK };
        let sx = -0.3 + 0.06 * t;
        let arm = Primitive::Capsule {
            a: Point::new(sx, 0.35, 0.75),
            b: Point::new(sx + 0.1, -0.05, 0.8),
            radius: 0.04,
            label: -1,
        };
        let t0 = Instant::now();
        let rep = r.render(&[&back], &[Primitive::wall(2.5), arm], k as u64, &mut depth, &mut labels);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        valid += rep.valid_pixels as u64;
        let t1 = Instant::now();
        r.colour(k as u64, &mut rgb);
        colour_times.push(t1.elapsed().as_secs_f64() * 1e3);
    }
    let total = start.elapsed().as_secs_f64();
    times.sort_by(f64::total_cmp);
    colour_times.sort_by(f64::total_cmp);
    println!(
        "sim_render 848x480: {frames} frames in {total:.2} s = {:.1} fps; median {:.2} ms, worst {:.2} ms; \
         mean valid pixels {:.0}; 60 s at 30 fps would take {:.1} s",
        frames as f64 / total,
        times[times.len() / 2],
        times[times.len() - 1],
        valid as f64 / frames as f64,
        1800.0 * total / frames as f64
    );
    let (cm, dm) = (colour_times[colour_times.len() / 2], times[times.len() / 2]);
    println!(
        "colour image: median {cm:.2} ms, worst {:.2} ms; median {:.0} % of the depth and label render's",
        colour_times[colour_times.len() - 1],
        100.0 * cm / dm
    );
}
