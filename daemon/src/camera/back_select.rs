//! Which of a frame's smooth regions the geometric fallback takes for the back, and why none
//! when none looks like one.
//!
//! The flood fill ([`super::geometric_mask`]) cuts the depth image into smooth regions; the
//! largest of them used to be taken for the back, and in front of a wall inside the depth range
//! that was the wall (the tracker then refused a model 1.6 m wide with a capacity error no user
//! could act on), and behind an arm across the back it was one of the back's two pieces. A back
//! is recognised here by what it looks like instead: its size in square metres, its place in
//! the image, its being in front of the room, and its continuity with the last frame's back.
//! Each rule is a small function below; [`select`] combines them. Nothing here allocates.

use thiserror::Error;

/// How far (m) a pixel's depth may move between two frames and still be the same surface:
/// a back moves millimetres in 33 ms, an occluder over it is decimetres nearer.
pub const CONTINUITY_DEPTH_M: f32 = 0.04;

/// Share of a region's pixels that must have been the back in the last frame (at the same
/// depth) for the region to be a piece of it.
pub const CONTINUE_SHARE: f64 = 0.5;

/// Share of the last frame's back that the pieces found again must cover together.
pub const MATCH_SHARE: f64 = 0.4;

/// How much nearer (m) than the background a region must be not to be part of it.
pub const BACKGROUND_MARGIN_M: f64 = 0.15;

/// The weight of a region at the background's depth against one in front of it.
pub const BACKGROUND_WEIGHT: f64 = 0.25;

/// What a back looks like to the fallback (`[mask] geometric_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackLooks {
    /// Smallest area facing the camera taken for a back (m²).
    pub min_area_m2: f32,
    /// Largest such area (m²).
    pub max_area_m2: f32,
    /// Fewest pixels of the back (its pieces together).
    pub min_pixels: u32,
}

/// One smooth region of a frame, as the flood fill measured it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Region {
    /// Pixels in it.
    pub pixels: u32,
    /// Its area facing the camera (m²), [`area_m2`] of its pixels.
    pub area_m2: f64,
    /// Its mean depth (m).
    pub depth_m: f64,
    /// Its centroid (pixel column, row).
    pub centre: [f64; 2],
    /// Its pixels that were the back in the last frame, at the same depth within
    /// [`CONTINUITY_DEPTH_M`].
    pub continued: u32,
    /// Whether the selection labels it as the back.
    pub chosen: bool,
}

/// Why the fallback labelled nothing in a frame: no surface in range looks like a back.
///
/// Codes (the camera's 600 block, 610–619) are stable: never renumber, only append.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum NoBack {
    /// No pixel with depth lies inside the depth range and ROI.
    #[error(
        "no back in range: no pixel has depth between {min_depth_m} and {max_depth_m} m ([mask] \
         min_depth_m, max_depth_m) inside the image or [mask] roi"
    )]
    NothingInRange {
        /// `[mask] min_depth_m`.
        min_depth_m: f32,
        /// `[mask] max_depth_m`.
        max_depth_m: f32,
    },
    /// Surfaces in range, none of a back's size.
    #[error(
        "no back-sized surface in range: largest region {largest_m2:.2} m² at {depth_m:.2} m, a back is \
         {min_m2}-{max_m2} m² ([mask] geometric_min_area_m2, geometric_max_area_m2); {}",
        advice(*largest_m2, *max_m2)
    )]
    NoBackSized {
        /// Area of the largest region (m²).
        largest_m2: f64,
        /// Its mean depth (m).
        depth_m: f64,
        /// `[mask] geometric_min_area_m2`.
        min_m2: f32,
        /// `[mask] geometric_max_area_m2`.
        max_m2: f32,
    },
    /// A surface of a back's size, but seen by too few pixels (far away).
    #[error(
        "the back-sized surface at {depth_m:.2} m ({area_m2:.2} m²) has {pixels} pixels, fewer than [mask] \
         geometric_min_pixels = {min_pixels}"
    )]
    TooFewPixels {
        /// Its mean depth (m).
        depth_m: f64,
        /// Its area (m²).
        area_m2: f64,
        /// Its pixels.
        pixels: u32,
        /// `[mask] geometric_min_pixels`.
        min_pixels: u32,
    },
}

/// What to do when the largest region of a frame is not a back's size.
fn advice(largest_m2: f64, max_m2: f32) -> &'static str {
    if largest_m2 > max_m2 as f64 {
        "a larger surface is the room (a wall, the floor, furniture joined to the person): bring [mask] \
         max_depth_m nearer than it or set [mask] roi to the person"
    } else {
        "only smaller surfaces: the person is out of [mask] min_depth_m..max_depth_m or [mask] roi, or \
         their surface breaks up at [mask] geometric_max_step_m"
    }
}

impl NoBack {
    /// Stable numeric code (610–619).
    pub fn code(&self) -> u16 {
        match self {
            NoBack::NothingInRange { .. } => 610,
            NoBack::NoBackSized { .. } => 611,
            NoBack::TooFewPixels { .. } => 612,
        }
    }
}

/// What the selection did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Selection {
    /// The regions marked `chosen`, found again from the last frame's back.
    Continued,
    /// One region, chosen on this frame alone.
    Fresh,
    /// None: why.
    None(NoBack),
}

/// The area (m²) facing the camera of pixels whose depths squared sum to `sum_z2` (m²): each
/// pixel at depth z sees z²/(fx·fy). Why: a pixel's footprint grows as z², so a pixel count
/// tells how much of the image a surface fills, not how large it is — a wall at 1.6 m and a
/// back at 0.8 m can fill the same pixels.
pub fn area_m2(sum_z2: f64, fx: f32, fy: f32) -> f64 {
    sum_z2 / (fx as f64 * fy as f64)
}

/// Whether `area_m2` is a back's. Why: a back seen from behind is about 0.1–0.35 m² (with the
/// arms and hips the fill joins to it, more); a wall, the floor or a desk in range is square
/// metres, a hand or a cup hundredths.
pub fn is_back_sized(area_m2: f64, looks: &BackLooks) -> bool {
    area_m2 >= looks.min_area_m2 as f64 && area_m2 <= looks.max_area_m2 as f64
}

/// 1 at the centre of `rect` ([x0, y0, x1, y1) in pixels) down to 0 at its corners. Why: the
/// operator (or the HSR's head) aims the camera at the person; furniture and doors beside the
/// person lie toward the edges.
pub fn centrality(centre: [f64; 2], rect: [f64; 4]) -> f64 {
    let half = [(rect[2] - rect[0]) / 2.0, (rect[3] - rect[1]) / 2.0];
    let mid = [rect[0] + half[0], rect[1] + half[1]];
    let d = [(centre[0] - mid[0]) / half[0].max(1.0), (centre[1] - mid[1]) / half[1].max(1.0)];
    (1.0 - (d[0] * d[0] + d[1] * d[1]).sqrt() / std::f64::consts::SQRT_2).clamp(0.0, 1.0)
}

/// The depth (m) of the room behind the person: the farthest region of at least a back's
/// smallest area, when another such region lies in front of it. Why: the wall is the farthest
/// large surface in range, and it is only "behind" something when there is something in front
/// (a back alone in range, the wall beyond it, is the farthest surface itself).
pub fn background_depth(regions: &[Region], looks: &BackLooks) -> Option<f64> {
    let large = || regions.iter().filter(|r| r.area_m2 >= looks.min_area_m2 as f64);
    let far = large().map(|r| r.depth_m).fold(f64::NEG_INFINITY, f64::max);
    let in_front = large().any(|r| r.depth_m < far - BACKGROUND_MARGIN_M);
    in_front.then_some(far)
}

/// Whether `r` lies at the background's depth. Why: the person cuts the wall into pieces (the
/// strip between an arm and the torso, a corner above a shoulder) that can be a back's size;
/// they stand at the wall's depth, the back in front of it.
pub fn is_background(r: &Region, background_m: Option<f64>) -> bool {
    background_m.is_some_and(|b| r.depth_m >= b - BACKGROUND_MARGIN_M)
}

/// Whether `r` is a piece of the last frame's back. Why: frame to frame the back moves
/// millimetres, so most of its pixels are still the back at the same depth, however an
/// occluder cut it; an arm across it covers the back's pixels at another depth and does not
/// continue it, and the wall beside it was never the back.
pub fn continues_back(r: &Region) -> bool {
    r.pixels > 0 && r.continued as f64 >= CONTINUE_SHARE * r.pixels as f64
}

/// Whether pieces continuing `continued` of the last back's `previous` pixels, `pixels` and
/// `area_m2` together, are the back again. Why: the pieces of a back split by an occluder are
/// still the back when together they cover a good part of what it was and are not larger than a
/// back; a sliver that continues is not enough to label it.
pub fn pieces_match(continued: u64, previous: u32, pixels: u64, area_m2: f64, looks: &BackLooks) -> bool {
    previous > 0
        && continued as f64 >= MATCH_SHARE * previous as f64
        && pixels >= looks.min_pixels as u64
        && area_m2 <= looks.max_area_m2 as f64
}

/// A back-sized region's claim to be the back on this frame alone: its centrality, a quarter of
/// it at the background's depth. Why: two regions can both be a back's size (a person and a
/// door); the one in front of the room near the middle of the view is the person.
pub fn fresh_score(r: &Region, rect: [f64; 4], background_m: Option<f64>) -> f64 {
    let weight = if is_background(r, background_m) { BACKGROUND_WEIGHT } else { 1.0 };
    weight * (1e-3 + centrality(r.centre, rect))
}

/// What [`select`] looks at besides the regions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Pixels labelled in the last frame (0 = none, or the first frame).
    pub previous: u32,
    /// The searched rectangle (the ROI or the image), [x0, y0, x1, y1) in pixels.
    pub rect: [f64; 4],
    /// The depth range searched (m).
    pub range: (f32, f32),
    /// The largest region of the frame by area, kept in `regions` or not (for the reason).
    pub largest: Option<Region>,
}

/// Marks the back among `regions` (`chosen`). The pieces continuing the last frame's back are
/// kept when together they match it; otherwise the best back-sized region of this frame alone;
/// otherwise none, and why.
pub fn select(regions: &mut [Region], frame: &Frame, looks: &BackLooks) -> Selection {
    let (previous, rect) = (frame.previous, frame.rect);
    regions.iter_mut().for_each(|r| r.chosen = false);
    let (mut continued, mut pixels, mut area) = (0u64, 0u64, 0.0);
    for r in regions.iter().filter(|r| continues_back(r)) {
        (continued, pixels, area) =
            (continued + r.continued as u64, pixels + r.pixels as u64, area + r.area_m2);
    }
    if pieces_match(continued, previous, pixels, area, looks) {
        regions.iter_mut().filter(|r| continues_back(r)).for_each(|r| r.chosen = true);
        return Selection::Continued;
    }
    let background = background_depth(regions, looks);
    let best = regions
        .iter_mut()
        .filter(|r| r.pixels >= looks.min_pixels && is_back_sized(r.area_m2, looks))
        .map(|r| (fresh_score(r, rect, background), r))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((_, r)) = best {
        r.chosen = true;
        return Selection::Fresh;
    }
    Selection::None(why_none(regions, frame, looks))
}

/// Why no region was taken: nothing in range, the largest region (by area) not a back's size,
/// or a back-sized one seen by too few pixels.
fn why_none(regions: &[Region], frame: &Frame, looks: &BackLooks) -> NoBack {
    let sized = regions
        .iter()
        .chain(&frame.largest)
        .filter(|r| is_back_sized(r.area_m2, looks))
        .max_by(|a, b| a.pixels.cmp(&b.pixels));
    if let Some(r) = sized {
        return NoBack::TooFewPixels {
            depth_m: r.depth_m,
            area_m2: r.area_m2,
            pixels: r.pixels,
            min_pixels: looks.min_pixels,
        };
    }
    match frame.largest {
        Some(r) => NoBack::NoBackSized {
            largest_m2: r.area_m2,
            depth_m: r.depth_m,
            min_m2: looks.min_area_m2,
            max_m2: looks.max_area_m2,
        },
        None => NoBack::NothingInRange { min_depth_m: frame.range.0, max_depth_m: frame.range.1 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LOOKS: BackLooks = BackLooks { min_area_m2: 0.05, max_area_m2: 0.7, min_pixels: 100 };
    const RECT: [f64; 4] = [0.0, 0.0, 848.0, 480.0];

    fn frame(previous: u32, regions: &[Region]) -> Frame {
        let largest = regions.iter().copied().max_by(|a, b| a.area_m2.total_cmp(&b.area_m2));
        Frame { previous, rect: RECT, range: (0.2, 2.0), largest }
    }

    fn region(pixels: u32, area_m2: f64, depth_m: f64, centre: [f64; 2]) -> Region {
        Region { pixels, area_m2, depth_m, centre, ..Region::default() }
    }

    #[test]
    fn each_rule_says_what_it_should() {
        assert!((area_m2(2.0, 425.0, 425.0) - 2.0 / 180_625.0).abs() < 1e-12, "two pixels at 1 m");
        assert!(is_back_sized(0.2, &LOOKS) && !is_back_sized(1.9, &LOOKS) && !is_back_sized(0.01, &LOOKS));
        assert!((centrality([424.0, 240.0], RECT) - 1.0).abs() < 1e-9);
        assert!(centrality([0.0, 0.0], RECT) < 1e-9);
        let (back, wall) =
            (region(40_000, 0.25, 1.0, [424.0, 240.0]), region(90_000, 1.9, 1.6, [424.0, 100.0]));
        assert_eq!(background_depth(&[back, wall], &LOOKS), Some(1.6));
        assert_eq!(background_depth(&[back], &LOOKS), None, "a back alone is not its own background");
        assert!(is_background(&wall, Some(1.6)) && !is_background(&back, Some(1.6)));
        assert!(continues_back(&Region { continued: 600, ..region(1000, 0.1, 1.0, [0.0; 2]) }));
        assert!(!continues_back(&Region { continued: 400, ..region(1000, 0.1, 1.0, [0.0; 2]) }));
        assert!(pieces_match(500, 1000, 600, 0.2, &LOOKS) && !pieces_match(300, 1000, 600, 0.2, &LOOKS));
        assert!(!pieces_match(500, 0, 600, 0.2, &LOOKS), "no last back, nothing to continue");
    }

    #[test]
    fn the_back_in_front_of_a_wall_beats_the_wall_and_a_door_at_its_depth() {
        let mut rs = [
            region(90_000, 1.9, 1.6, [424.0, 100.0]),  // the wall
            region(40_000, 0.25, 1.0, [430.0, 260.0]), // the back
            region(9_000, 0.3, 1.58, [424.0, 250.0]),  // a piece of wall between arm and torso
        ];
        let f = frame(0, &rs);
        assert_eq!(select(&mut rs, &f, &LOOKS), Selection::Fresh);
        assert_eq!(rs.map(|r| r.chosen), [false, true, false]);
    }

    #[test]
    fn pieces_that_continue_the_last_back_are_kept_together() {
        let mut rs = [
            Region { continued: 14_000, ..region(15_000, 0.1, 1.0, [424.0, 150.0]) }, // top
            Region { continued: 2_000, ..region(6_000, 0.05, 0.8, [424.0, 240.0]) },  // the bar
            Region { continued: 13_500, ..region(14_000, 0.09, 1.0, [424.0, 330.0]) }, // bottom
        ];
        let f = frame(36_000, &rs);
        assert_eq!(select(&mut rs, &f, &LOOKS), Selection::Continued);
        assert_eq!(rs.map(|r| r.chosen), [true, false, true]);
    }

    #[test]
    fn nothing_like_a_back_is_said_in_words_with_a_code() {
        let mut wall = [region(200_000, 1.9, 1.6, [424.0, 240.0])];
        let f = frame(0, &wall);
        let Selection::None(e) = select(&mut wall, &f, &LOOKS) else { panic!("chose the wall") };
        assert_eq!(e.code(), 611);
        let text = e.to_string();
        assert!(
            text.starts_with("no back-sized surface in range: largest region 1.90 m² at 1.60 m"),
            "{text}"
        );
        assert!(
            text.contains("a larger surface is the room") && text.contains("[mask] max_depth_m"),
            "{text}"
        );
        let mut cups = [region(2_000, 0.01, 0.6, [424.0, 240.0])];
        let f = frame(0, &cups);
        let Selection::None(e) = select(&mut cups, &f, &LOOKS) else { panic!("chose a cup") };
        assert!(e.to_string().contains("only smaller surfaces"), "{e}");
        let Selection::None(e) = select(&mut [], &frame(0, &[]), &LOOKS) else { panic!() };
        assert_eq!((e.code(), e.to_string().contains("between 0.2 and 2 m")), (610, true), "{e}");
        let mut far = [region(50, 0.1, 3.0, [424.0, 240.0])];
        let f = frame(0, &far);
        let Selection::None(e) = select(&mut far, &f, &LOOKS) else { panic!() };
        assert_eq!(e.code(), 612);
        assert!(e.to_string().contains("geometric_min_pixels = 100"), "{e}");
    }
}
