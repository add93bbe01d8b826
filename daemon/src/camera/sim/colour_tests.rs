//! The simulated colour image: the gown's print, lit, at the pixel where the skin it is printed
//! on is, as the back twists.

use super::*;
use crate::camera::sim::shading::shade;
use crate::camera::sim::{Axes, SpeedLevel, WaistMotion};
use crate::camera::{CameraBackend, FrameSlot};

#[test]
fn the_print_moves_with_the_skin_as_the_back_twists() {
    let body =
        BodyConfig { motion: WaistMotion::table1(Axes::Both, SpeedLevel::Higher), ..BodyConfig::default() };
    let cfg = SimConfig { body, ..SimConfig::default() };
    let mut cam = SimCamera::new(&cfg);
    let i = cam.intrinsics();
    let mut slot = FrameSlot::new(i.width, i.height);
    // Frame 0 and frame 450 (15 s: several degrees of twist and bow).
    for seq in [0u64, 450] {
        cam.skip_to(seq);
        let info = cam.next_frame(&mut slot).unwrap();
        assert!(info.has_colour);
        let pose = cam.body().surface_at(cam.time_of(seq));
        let shape = &cam.body().shape;
        let ([u0, u1], [v0, v1]) = shape.uv_bounds();
        let (mut err, mut wrong, mut n) = (0.0f64, 0.0f64, 0usize);
        for a in 1..40 {
            for b in 1..40 {
                let (u, v) = (u0 + (u1 - u0) * a as f64 / 40.0, v0 + (v1 - v0) * b as f64 / 40.0);
                if shape_label(&pose, u, v) != 13 {
                    continue;
                }
                let p = pose.point(u, v);
                let (x, y) = (i.fx as f64 * p.x / p.z + i.ppx as f64, i.fy as f64 * p.y / p.z + i.ppy as f64);
                let k = y.round() as usize * i.width as usize + x.round() as usize;
                // Visible (the nearest surface there) and not at a depth edge.
                if (slot.depth[k] as f64 * 1e-3 - p.z).abs() > 0.01 {
                    continue;
                }
                // The side the camera sees.
                let nrm = pose.normal(u, v);
                let facing = if nrm.dot(&p.coords) > 0.0 { -nrm } else { nrm };
                let seen = slot.colour[3 * k] as f64 / 255.0;
                let expect = shape.print.albedo(u, v) as f64 * shade(facing.into()) as f64;
                let elsewhere = shape.print.albedo(u + 0.02, v) as f64 * shade(facing.into()) as f64;
                err += (seen - expect).abs();
                wrong += (seen - elsewhere).abs();
                n += 1;
            }
        }
        let (err, wrong) = (err / n as f64, wrong / n as f64);
        println!("frame {seq}: {n} points, colour − print {err:.4}, against the print 2 cm aside {wrong:.4}");
        assert!(n > 500, "{n}");
        assert!(err < 0.03 && wrong > 3.0 * err, "{err} {wrong}");
    }
}

fn shape_label(pose: &super::BodyPose, u: f64, v: f64) -> i8 {
    use crate::camera::sim::Patch;
    pose.label(u, v)
}
