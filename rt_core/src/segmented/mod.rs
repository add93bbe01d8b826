//! Piecewise-rigid refinement along the spine, run after the global ICP each frame.
//!
//! A twisting back is not rigid: the shoulders turn more than the hips, so the one global T of
//! [`crate::icp`] cannot fit both ends. Here P is cut into K bands along the spine axis (the
//! stroke path's start and direction, [`bands`]), each band gets its own rigid transform T_k,
//! started at the global T and refined for a few iterations by hat-weighted point-to-point fits
//! with a smoothness term tying neighbours at their shared boundary ([`refine`]); each band's
//! bend is then smoothed along the spine ([`spatial`]), and a path sample at axis coordinate s is
//! moved with the blend of the two nearest bands ([`blend`]).
//!
//! Worst case per frame, all config values: `iterations` (≤ 10) association passes ×
//! `max_points` queries × (1 cell lookup + `max_candidates` distance evaluations of the
//! refinement's own [`ModelIndex`]) — one query per q per pass, no search over bands — plus
//! `iterations` × K (≤ 8) 3×3 SVDs, `iterations` × 2(K − 1) × 9 anchor pseudo-pairs and
//! `iterations` × 2(K − 1) spine ties ([`spine`]), and once per frame K straight-line fits over
//! at most 5 bands ([`spatial`]). With the defaults (3 iterations, 6 000 points) that is 18 000
//! queries. Zero heap allocations per
//! frame: nothing is allocated after [`SegmentedTracker::new`] (the per-band state is fixed-size
//! arrays on the stack).

pub mod band_map;
pub mod bands;
pub mod blend;
pub mod config;
pub mod layout;
pub mod photometric;
#[cfg(test)]
mod photometric_tests;
pub mod refine;
pub mod spatial;
pub mod spine;
#[cfg(test)]
mod tests;

use crate::error::Error;
use crate::icp::Objective;
use crate::interlock::rotation_angle;
use crate::nn_index::{IndexConfig, ModelIndex};
use crate::{Point, Real, Vector};
pub use bands::{Axis, MAX_SEGMENTS};
pub use blend::SegmentedPose;
use blend::blend;
pub use config::{SegmentedConfig, SegmentedReport};
use layout::Layout;
use nalgebra::Isometry3;
use photometric::{ColourInput, PhotoReport, Photometric};
use refine::{OutlinePairs, Pass, Search, associate, solve};
use spatial::smooth_bends;
use spine::{SpinePoint, spine_points};

/// The deformation is carried into the next frame only when this share of Q paired …
const CARRY_MIN_FITNESS: Real = 0.5;
/// … and no band turned further than this from the global T (degrees) …
const CARRY_MAX_DEG: Real = 30.0;
/// … nor moved its centroid further than this (m).
const CARRY_MAX_M: Real = 0.1;
/// Below this every band's update is rounding: stop iterating.
const STILL_RAD: Real = 1e-9;
/// See [`STILL_RAD`] (m, at the band centroid).
const STILL_M: Real = 1e-9;

/// The refinement: its own model index over P (threshold `threshold_m`) and the band layout.
#[derive(Debug, Clone)]
pub struct SegmentedTracker {
    cfg: SegmentedConfig,
    index: ModelIndex,
    layout: Layout,
    /// P's normals (point to plane only; empty otherwise).
    normals: Vec<Vector>,
    /// Each band's deformation relative to the global T at the last frame, D_k = T⁻¹ T_k: the
    /// next frame starts from T' D_k. A twist builds up over seconds and each frame's few
    /// iterations only move a band part of the way along the smooth back; carried over, the
    /// bands converge over frames instead of restarting from the rigid fit every frame.
    deform: [Isometry3<Real>; MAX_SEGMENTS],
    /// Index over the model's outline (None until [`SegmentedTracker::set_outline`]).
    outline: Option<ModelIndex>,
    /// Each boundary's point on the spine ([`spine`]; none without normals).
    spine: [Option<SpinePoint>; MAX_SEGMENTS],
    /// The photometric term (None until [`SegmentedTracker::set_appearance`]).
    photo: Option<Photometric>,
    /// The association's search buffers.
    search: Search,
}

/// P must be non-empty and finite.
fn check_model(p: &[Point]) -> Result<(), Error> {
    if p.is_empty() {
        return Err(Error::Empty { what: "model cloud for the segmented refinement" });
    }
    if !p.iter().all(crate::cloud::is_finite) {
        return Err(Error::NonFinite { what: "model point" });
    }
    Ok(())
}

impl SegmentedTracker {
    /// Lays out the bands over P (`p`, the model cloud in its own frame) along the spine axis
    /// (`axis_origin`, `axis_dir` in P's frame: the stroke path's start and direction, upper back
    /// toward lower) and builds the index over P with `index`'s cell size and caps and τ =
    /// `cfg.threshold_m`. `normals` are P's (one per point) for the point-to-plane objective and
    /// ignored for point to point. Allocates: this is the construction phase.
    pub fn new(
        cfg: &SegmentedConfig,
        p: &[Point],
        normals: &[Vector],
        axis_origin: Point,
        axis_dir: Vector,
        index: &IndexConfig,
    ) -> Result<Self, Error> {
        cfg.validate()?;
        check_model(p)?;
        let index = ModelIndex::build(&IndexConfig { max_distance_m: cfg.threshold_m, ..*index }, p)?;
        Self::with_index(cfg, p, normals, axis_origin, axis_dir, index)
    }

    /// As [`SegmentedTracker::new`] with an index already built over `p` (the global ICP's,
    /// when its threshold is `cfg.threshold_m`): building one is most of a model's start-up
    /// cost, and the evaluation starts a model per trial. Errors when the index's threshold
    /// differs from `cfg.threshold_m`. Allocates: this is the construction phase.
    pub fn with_index(
        cfg: &SegmentedConfig,
        p: &[Point],
        normals: &[Vector],
        axis_origin: Point,
        axis_dir: Vector,
        index: ModelIndex,
    ) -> Result<Self, Error> {
        cfg.validate()?;
        check_model(p)?;
        if (index.max_distance_m() - cfg.threshold_m).abs() > 1e-12 {
            return Err(Error::InvalidConfig {
                key: "segmented.threshold_m",
                value: cfg.threshold_m,
                allowed: "the threshold the given index was built with",
            });
        }
        let plane = cfg.objective == Objective::PointToPlane;
        if plane && normals.len() != p.len() {
            return Err(Error::InputSize {
                what: "model normals for the segmented refinement",
                got: normals.len(),
                expected: p.len(),
            });
        }
        if plane && !normals.iter().all(|n| n.iter().all(|x| x.is_finite())) {
            return Err(Error::NonFinite { what: "model normal" });
        }
        let axis = Axis::new(axis_origin, axis_dir)?;
        let layout = Layout::new(p, axis, cfg.segments)?;
        let normals = if plane { normals.to_vec() } else { Vec::new() };
        let spine =
            if plane { spine_points(p, &normals, &layout, cfg.spine_depth_m) } else { [None; MAX_SEGMENTS] };
        Ok(Self {
            spine,
            cfg: *cfg,
            index,
            layout,
            normals,
            deform: [Isometry3::identity(); MAX_SEGMENTS],
            outline: None,
            photo: None,
            search: Search::new(cfg.max_points, cfg.outline_max_points),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &SegmentedConfig {
        &self.cfg
    }

    /// Drops the carried deformation: the next frame starts every band at the global T (as
    /// after a lost track).
    pub fn forget_deformation(&mut self) {
        self.deform = [Isometry3::identity(); MAX_SEGMENTS];
        if let Some(ph) = self.photo.as_mut() {
            ph.reset();
        }
    }

    /// Gives the photometric term the model's appearance: `model` is the frame P (`p`, the
    /// cloud this tracker was built over) was built from, with its colour (P's frame is its
    /// camera frame). Does nothing when
    /// `cfg.photo_weight` is 0 or the objective is point to point. Allocates: call at start-up.
    pub fn set_appearance(&mut self, model: &ColourInput, p: &[Point]) -> Result<(), Error> {
        if !self.wants_appearance() {
            return Ok(());
        }
        let (w, g, n) = (self.cfg.photo_weight, self.cfg.photo_min_gradient, self.cfg.photo_max_points);
        self.photo = Some(Photometric::new(model, p, &self.layout, w, g, n)?);
        Ok(())
    }

    /// Whether the photometric term is configured (`cfg.photo_weight` > 0 with point to plane):
    /// whether [`SegmentedTracker::set_appearance`] has anything to set.
    pub fn wants_appearance(&self) -> bool {
        self.cfg.photo_weight > 0.0 && self.cfg.objective == Objective::PointToPlane
    }

    /// The photometric term's brightness offsets, the other state a frame carries into the
    /// next (None when the term is off); [`SegmentedTracker::set_brightness_offsets`] puts
    /// them back.
    pub fn brightness_offsets(&self) -> Option<[Real; MAX_SEGMENTS]> {
        self.photo.as_ref().map(Photometric::offsets)
    }

    /// Puts back offsets saved with [`SegmentedTracker::brightness_offsets`].
    pub fn set_brightness_offsets(&mut self, offsets: &[Real; MAX_SEGMENTS]) {
        if let Some(ph) = self.photo.as_mut() {
            ph.set_offsets(offsets);
        }
    }

    /// Model points the photometric term uses (0 when it is off).
    pub fn photo_points(&self) -> usize {
        self.photo.as_ref().map_or(0, Photometric::len)
    }

    /// The deformation carried into the next frame ([`SegmentedTracker::set_deformation`]).
    pub fn deformation(&self) -> [Isometry3<Real>; MAX_SEGMENTS] {
        self.deform
    }

    /// Puts back a carried deformation saved with [`SegmentedTracker::deformation`]: a
    /// benchmark repeats one frame's step from the same state.
    pub fn set_deformation(&mut self, deform: &[Isometry3<Real>; MAX_SEGMENTS]) {
        self.deform = *deform;
    }

    /// The map of Q into P's frame the next frame's bands start from (the carried deformation
    /// on `global`, the warm-start T): what the model-support test should use on a bending back.
    pub fn start_map(&self, global: &Isometry3<Real>) -> band_map::BandMap {
        let start: [Isometry3<Real>; MAX_SEGMENTS] = std::array::from_fn(|k| global * self.deform[k]);
        band_map::BandMap::new(&self.layout, global, &start)
    }

    /// Every band at `t`, with this tracker's bands and axis (the rigid fallback).
    pub fn rigid_pose(&self, t: &Isometry3<Real>) -> SegmentedPose {
        SegmentedPose::uniform(t, &self.layout.bands, &self.layout.axis)
    }

    /// Gives the model's outline (P's frame: the edge points of the frame P was built from,
    /// [`crate::boundary::outline`]) for the outline term (`cfg.outline_weight` > 0); builds its
    /// index (allocates: call at start-up).
    pub fn set_outline(&mut self, edges: &[Point]) -> Result<(), Error> {
        let cfg = IndexConfig { max_distance_m: self.cfg.outline_threshold_m, ..IndexConfig::default() };
        self.outline = Some(ModelIndex::build(&cfg, edges)?);
        Ok(())
    }

    /// Whether the outline term has the model's outline ([`SegmentedTracker::set_outline`]):
    /// without it a frame's outline points are not used.
    pub fn has_outline(&self) -> bool {
        self.outline.is_some()
    }

    /// Refines the global T (`global`, from ICP on the same Q) band by band into `out`.
    /// Disabled: `out` is the rigid pose and the report shows 0 iterations. On an error `out`
    /// holds the rigid pose at `global` (or is untouched when `q` or `global` is rejected).
    pub fn step(
        &mut self,
        q: &[Point],
        global: &Isometry3<Real>,
        out: &mut SegmentedPose,
    ) -> Result<SegmentedReport, Error> {
        self.step_outlined(q, &[], global, out)
    }

    /// [`SegmentedTracker::step`] with this frame's outline points (`edges`, camera frame,
    /// [`crate::boundary::outline`]), paired with the model's ([`SegmentedTracker::set_outline`])
    /// when `cfg.outline_weight` > 0. At most `cfg.outline_max_points` of them.
    pub fn step_outlined(
        &mut self,
        q: &[Point],
        edges: &[Point],
        global: &Isometry3<Real>,
        out: &mut SegmentedPose,
    ) -> Result<SegmentedReport, Error> {
        self.step_coloured(q, edges, None, global, out)
    }

    /// [`SegmentedTracker::step_outlined`] with this frame's colour image for the photometric
    /// term (used once [`SegmentedTracker::set_appearance`] gave the model's; ignored without).
    pub fn step_coloured(
        &mut self,
        q: &[Point],
        edges: &[Point],
        colour: Option<&ColourInput>,
        global: &Isometry3<Real>,
        out: &mut SegmentedPose,
    ) -> Result<SegmentedReport, Error> {
        if let Some(c) = colour {
            c.check()?;
        }
        if edges.len() > self.cfg.outline_max_points {
            return Err(Error::Capacity {
                what: "segmented outline points (segmented.outline_max_points)",
                got: edges.len(),
                capacity: self.cfg.outline_max_points,
            });
        }
        if q.len() > self.cfg.max_points {
            return Err(Error::Capacity {
                what: "segmented target points (segmented.max_points)",
                got: q.len(),
                capacity: self.cfg.max_points,
            });
        }
        if !is_finite_iso(global) {
            return Err(Error::NonFinite { what: "segmented global transform" });
        }
        *out = self.rigid_pose(global);
        let n = self.layout.bands.count;
        let mut cur: [Isometry3<Real>; MAX_SEGMENTS] = std::array::from_fn(|k| global * self.deform[k]);
        let mut next = cur;
        let (mut iterations, mut sparse) = (0, 0);
        let tau2 = self.cfg.threshold_m * self.cfg.threshold_m;
        let mut pass: Option<Pass> = None;
        let plane = self.cfg.objective == Objective::PointToPlane;
        let normals = plane.then_some((self.normals.as_slice(), &self.cfg.kernel));
        let outline = match (&self.outline, self.cfg.outline_weight > 0.0 && !edges.is_empty()) {
            (Some(index), true) => Some(OutlinePairs {
                index,
                points: edges,
                weight: self.cfg.outline_weight,
                tau2: self.cfg.outline_threshold_m * self.cfg.outline_threshold_m,
            }),
            _ => None,
        };
        let mut photo = PhotoReport::default();
        while self.cfg.enabled && iterations < self.cfg.iterations {
            let mut ps = associate(
                &self.index,
                &self.layout,
                global,
                &cur,
                q,
                tau2,
                normals,
                outline.as_ref(),
                &mut self.search,
                iterations > 0,
            );
            if let (Some(ph), Some(img), true) = (self.photo.as_mut(), colour, plane) {
                let centres: [Point; MAX_SEGMENTS] =
                    std::array::from_fn(|k| cur[k] * self.layout.centroids[k]);
                photo = ph.add_rows(img, &cur, &centres, &mut ps.plane);
            }
            sparse = solve(&self.layout, &ps, &cur, &self.cfg, &self.spine, &mut next);
            pass = Some(ps);
            iterations += 1;
            let (rot, lin) = deviation(&self.layout, &cur, &next);
            cur = next;
            if rot < STILL_RAD && lin < STILL_M {
                break;
            }
        }
        if !cur[..n].iter().all(is_finite_iso) {
            self.forget_deformation();
            return Err(Error::NonFinite { what: "segmented band transform" });
        }
        // Each band's bend relative to T, low-passed over frames (`bend_smoothing`), is what is
        // reported and carried.
        let inv = global.inverse();
        let f = self.cfg.bend_smoothing;
        for ((d, t), c) in self.deform.iter_mut().zip(cur.iter_mut()).zip(&self.layout.centroids).take(n) {
            if f < 1.0 {
                *d = blend(d, &(inv * *t), f, c);
                *t = global * *d;
            } else {
                *d = inv * *t;
            }
        }
        // What the path and the marker move with: the bends smoothed along the spine
        // ([`spatial`]), or the bands as fitted; the carried bends stay each band's own.
        if self.cfg.spatial_smoothing > 0.0 {
            let pairs = pass.as_ref().map_or([0; MAX_SEGMENTS], |ps| ps.pairs);
            let smoothed = smooth_bends(
                &self.deform,
                &self.layout.centroids,
                &self.layout.bands,
                &pairs,
                self.cfg.spatial_smoothing,
            );
            for (k, d) in smoothed.iter().enumerate().take(n) {
                out.set(k, global * *d);
            }
        } else {
            for (k, t) in cur.iter().enumerate().take(n) {
                out.set(k, *t);
            }
        }
        let (rot, lin) = deviation(&self.layout, &[*global; MAX_SEGMENTS], &cur);
        let finite = q.iter().filter(|x| crate::cloud::is_finite(x)).count();
        let mut rep = SegmentedReport {
            iterations,
            pairs_per_band: [0; MAX_SEGMENTS],
            rmse_per_band_m: [0.0; MAX_SEGMENTS],
            sparse_bands: sparse,
            max_deviation_deg: rot.to_degrees(),
            max_deviation_m: lin,
            fitness: 0.0,
            q_points: finite,
            non_finite: q.len() - finite,
            photo,
        };
        if let Some(ps) = pass {
            rep.pairs_per_band = ps.pairs;
            for k in 0..n {
                rep.rmse_per_band_m[k] =
                    if ps.pairs[k] == 0 { 0.0 } else { (ps.sse[k] / ps.pairs[k] as Real).sqrt() };
            }
            let pairs: usize = ps.pairs.iter().sum();
            rep.fitness = if finite == 0 { 0.0 } else { pairs as Real / finite as Real };
        }
        // A poor match (the back lost, a foreign object) or an implausible bend is not carried
        // into the next frame.
        if rep.fitness < CARRY_MIN_FITNESS
            || rep.max_deviation_deg > CARRY_MAX_DEG
            || rep.max_deviation_m > CARRY_MAX_M
        {
            self.forget_deformation();
        }
        Ok(rep)
    }
}

/// Largest rotation angle (rad) of b_k relative to a_k and largest displacement of a band's
/// centroid c_k between them, ‖b_k c_k − a_k c_k‖ (m), over the K bands.
fn deviation(
    layout: &Layout,
    a: &[Isometry3<Real>; MAX_SEGMENTS],
    b: &[Isometry3<Real>; MAX_SEGMENTS],
) -> (Real, Real) {
    (0..layout.bands.count).fold((0.0, 0.0), |(r, m), k| {
        let c = layout.centroids[k];
        (
            r.max(rotation_angle(&(a[k].rotation.inverse() * b[k].rotation))),
            m.max((b[k] * c - a[k] * c).norm()),
        )
    })
}

fn is_finite_iso(t: &Isometry3<Real>) -> bool {
    t.translation.vector.iter().chain(t.rotation.coords.iter()).all(|x| x.is_finite())
}
