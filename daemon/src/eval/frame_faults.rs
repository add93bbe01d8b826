//! What the tracker-side fault classes do to a captured frame (depth and labels), before the
//! self-filter and the tracker see it.

use super::faults::{FaultClass, Params};
use crate::camera::FrameSlot;
use rt_core::Real;
use rt_core::extract::TORSO_BACK;

/// Applies `class` (magnitude `p`) to `slot`, the wall `wall_mm` behind the person; true when
/// the frame was changed (an affected frame: its sample is the fault's first observable one).
/// Classes that act elsewhere (control inputs, samples, dropped or frozen frames) leave it.
pub fn corrupt(class: FaultClass, p: &Params, wall_mm: u16, slot: &mut FrameSlot) -> bool {
    let w = slot.width as usize;
    match class {
        FaultClass::SegmenterOutage => slot.labels.fill(-1),
        FaultClass::PersonLeaves => {
            for (d, l) in slot.depth.iter_mut().zip(slot.labels.iter_mut()) {
                if *l >= 0 {
                    *d = wall_mm;
                    *l = -1;
                }
            }
        }
        FaultClass::SuddenMove => {
            let shift = (p.magnitude * 1000.0) as i32 * if p.aux < 0.5 { -1 } else { 1 };
            for (d, l) in slot.depth.iter_mut().zip(slot.labels.iter()) {
                if *l >= 0 && *d > 0 {
                    *d = (i32::from(*d) + shift).clamp(1, 65535) as u16;
                }
            }
        }
        FaultClass::ZeroDepthPatch | FaultClass::Towel | FaultClass::ArmAcross => {
            let Some(b) = back_box(&slot.labels, w) else { return false };
            match class {
                FaultClass::ZeroDepthPatch => {
                    let r = sub_rect(b, p.magnitude, p.magnitude, p.aux);
                    fill(slot, r, 0, None);
                }
                FaultClass::Towel => {
                    let r = sub_rect(b, p.magnitude, p.magnitude, p.aux);
                    // From the back's median depth under the towel, as for arm_across: the
                    // nearest pixel labelled as the back is often the robot's own arm.
                    let back = median_back(slot, r);
                    let d = back.saturating_sub((30.0 + 70.0 * p.aux) as u16).max(1);
                    fill(slot, r, d, Some(TORSO_BACK));
                }
                _ => {
                    let (x0, _, x1, _) = b;
                    let r0 = sub_rect(b, 1.0, p.magnitude, p.aux);
                    let r = (x0.saturating_sub(10), r0.1, (x1 + 10).min(w - 1), r0.3);
                    // From the back's median depth in those rows, not its nearest pixel: the
                    // simulated segmenter labels the robot's own arm as the back, and a band
                    // placed in front of the arm (0.21 m from the camera on seed 1) covered
                    // nothing of the back.
                    let back = median_back(slot, r);
                    let d = back.saturating_sub((80.0 + 70.0 * p.aux) as u16).max(1);
                    fill(slot, r, d, Some(TORSO_BACK));
                }
            }
        }
        _ => return false,
    }
    true
}

/// The back's bounding box (x0, y0, x1, y1) in the labels, if any pixel is the back.
fn back_box(labels: &[i8], w: usize) -> Option<(usize, usize, usize, usize)> {
    let mut b: Option<(usize, usize, usize, usize)> = None;
    for (i, _) in labels.iter().enumerate().filter(|(_, l)| **l == TORSO_BACK) {
        let (x, y) = (i % w, i / w);
        b = Some(match b {
            None => (x, y, x, y),
            Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
        });
    }
    b
}

/// A rectangle of `share` of the box per side, placed by `aux` (0..1) within it.
fn sub_rect(
    b: (usize, usize, usize, usize),
    share_w: Real,
    share_h: Real,
    aux: Real,
) -> (usize, usize, usize, usize) {
    let (x0, y0, x1, y1) = b;
    let (bw, bh) = ((x1 - x0 + 1) as Real, (y1 - y0 + 1) as Real);
    let (w, h) = ((bw * share_w).ceil(), (bh * share_h).ceil());
    let ox = x0 as Real + (bw - w).max(0.0) * aux;
    let oy = y0 as Real + (bh - h).max(0.0) * (1.0 - aux);
    (ox as usize, oy as usize, (ox + w) as usize, (oy + h) as usize)
}

/// Median non-zero depth of the back's pixels in `r` (mm; 1000 when there are none).
fn median_back(slot: &FrameSlot, r: (usize, usize, usize, usize)) -> u16 {
    let w = slot.width as usize;
    let mut d: Vec<u16> = (r.1..=r.3.min(slot.height as usize - 1))
        .flat_map(|y| (r.0..=r.2.min(w - 1)).map(move |x| y * w + x))
        .filter(|&i| slot.labels[i] == TORSO_BACK && slot.depth[i] > 0)
        .map(|i| slot.depth[i])
        .collect();
    if d.is_empty() {
        return 1000;
    }
    let mid = d.len() / 2;
    *d.select_nth_unstable(mid).1
}

/// Sets every pixel of `r` to `depth` and, if given, `label`.
fn fill(slot: &mut FrameSlot, r: (usize, usize, usize, usize), depth: u16, label: Option<i8>) {
    let w = slot.width as usize;
    for y in r.1..=r.3.min(slot.height as usize - 1) {
        for x in r.0..=r.2.min(w - 1) {
            let i = y * w + x;
            slot.depth[i] = depth;
            if let Some(l) = label {
                slot.labels[i] = l;
            }
        }
    }
}
