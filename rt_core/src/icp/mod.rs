//! ICP aligning the model cloud P to the current cloud Q (paper Section II-D), with a bounded
//! worst case.
//!
//! Correspondences: for every finite q in Q, the nearest p in P within the threshold τ, found by
//! querying the model's fixed [`ModelIndex`] at T⁻¹q (the index is built once, at model time;
//! nothing is built per frame). ‖q − T p‖ = ‖T⁻¹q − p‖ for a rigid T, so the pairs (p, q)
//! are exactly the nearest-within-τ pairs of Eq. (1), and N_K ≤ N_Q makes Eq. (2)'s fitness
//! N_K / N_Q a true fraction. Each iteration minimises Eq. (1), E(T) = Σ‖q − T p‖², in closed
//! form (Umeyama, [`umeyama`]) — the paper's method and the default — or, as options, takes a
//! point-to-plane Gauss-Newton step with P's normals ([`plane`]), with an optional robust kernel
//! ([`kernel`]). It stops when the change of fitness and inlier RMSE (Open3D's criteria) or the
//! change of T falls below its threshold, or at the iteration cap.
//!
//! Worst case per frame, all config values:
//!   (max_iterations + 1) association passes × max_points queries ×
//!   (1 cell lookup + index_max_candidates distance evaluations)
//! plus max_iterations 3×3 SVDs (or 6×6 Cholesky solves) and one 6×6 eigen-decomposition.
//! With the defaults (10 iterations, 6 000 points, 24 candidates) that is 11 × 6 000 queries of
//! at most 25 distance evaluations; the benchmark `icp_tracker` measures it on adversarial input.
//! Zero heap allocations per frame: every buffer is sized in [`Icp::new`].

pub mod covariance;
pub mod health;
pub mod kernel;
pub mod plane;
pub mod prior;
pub mod umeyama;

use crate::clock::Clock;
use crate::error::{Error, check_range};
use crate::nn_index::{IndexConfig, Memo, ModelIndex, Nearest};
use crate::{Point, Real, Vector};
pub use health::IcpReport;
use health::{min_eigenvalue, orthonormality_error};
pub use kernel::Kernel;
use kernel::weight;
use nalgebra::{Isometry3, Matrix6};
use plane::{PlaneSums, jacobian};
use umeyama::{PairSums, rigid_from_sums};

/// Which error each iteration minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// Eq. (1), point to point, closed form: the paper's method (default).
    PointToPoint,
    /// Point to plane with P's normals (faster convergence; slides on featureless surfaces).
    PointToPlane,
}

/// ICP parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpConfig {
    /// Correspondence search (threshold τ, cell size, per-query candidate cap).
    pub index: IndexConfig,
    /// The objective.
    pub objective: Objective,
    /// Robust kernel on the residuals.
    pub kernel: Kernel,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Stop when |Δ fitness| is below this and |Δ RMSE| below `relative_rmse` (Open3D: 1e-6).
    pub relative_fitness: Real,
    /// See `relative_fitness` (m).
    pub relative_rmse: Real,
    /// Or stop when one update rotates less than this (rad) …
    pub delta_rotation_rad: Real,
    /// … and translates less than this (m).
    pub delta_translation_m: Real,
    /// Fewer correspondences than this: no update (the pose would be noise).
    pub min_correspondences: usize,
    /// Largest Q the tracker passes (buffers are sized for it).
    pub max_points: usize,
    /// The point-to-plane step's motion prior ([`prior`]); zero = none.
    pub prior: prior::MotionPrior,
}

impl Default for IcpConfig {
    fn default() -> Self {
        Self {
            index: IndexConfig::default(),
            objective: Objective::PointToPoint,
            kernel: Kernel::None,
            // With a warm start at 30 fps ICP converges in 3–4 iterations; 10 leaves room for a
            // quick move while keeping the worst case (below) near 5 ms on the 2-core target.
            max_iterations: 10,
            relative_fitness: 1e-6,
            relative_rmse: 1e-6,
            delta_rotation_rad: 1e-6,
            delta_translation_m: 1e-7,
            min_correspondences: 30,
            // Q is thinned to this: on the bench back 13 k → 6 k points left the rotation error
            // vs ground truth unchanged (0.071° slow, 0.079° fast) at half the time.
            max_points: 6_000,
            prior: prior::MotionPrior::default(),
        }
    }
}

impl IcpConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        self.index.validate()?;
        check_range("icp.max_iterations", self.max_iterations as f64, 1.0, 1000.0, "1..=1000")?;
        check_range("icp.relative_fitness", self.relative_fitness, 0.0, 1.0, "0..=1")?;
        check_range("icp.relative_rmse", self.relative_rmse, 0.0, 1.0, "0..=1 m")?;
        check_range("icp.delta_rotation_rad", self.delta_rotation_rad, 0.0, 1.0, "0..=1 rad")?;
        check_range("icp.delta_translation_m", self.delta_translation_m, 0.0, 1.0, "0..=1 m")?;
        check_range("icp.min_correspondences", self.min_correspondences as f64, 3.0, 1e6, "3..=1000000")?;
        check_range("icp.max_points", self.max_points as f64, 1.0, 1e7, "1..=10000000")?;
        check_range("icp.motion_prior_rad_s", self.prior.rad_s, 0.0, 1.0, "0..=1 rad/s (0 = off)")?;
        check_range("icp.motion_prior_m_s", self.prior.m_s, 0.0, 1.0, "0..=1 m/s (0 = off)")?;
        match self.kernel {
            Kernel::None => Ok(()),
            Kernel::Huber { k } => check_range("icp.kernel_scale_m", k, 1e-5, 1.0, "1e-5..=1 m"),
            Kernel::GemanMcClure { sigma } => {
                check_range("icp.kernel_scale_m", sigma, 1e-5, 1.0, "1e-5..=1 m")
            }
        }
    }
}

/// Result of one association pass at a given T.
#[derive(Debug, Clone, Copy)]
struct Pass {
    pairs: PairSums,
    plane: PlaneSums,
    inliers: usize,
    sse: Real,
    finite: usize,
}

/// The tracker's aligner: the model index, P's normals and per-frame buffers.
#[derive(Debug, Clone)]
pub struct Icp {
    cfg: IcpConfig,
    index: ModelIndex,
    p: Vec<Point>,
    normals: Vec<Vector>,
    centroid: Point,
    rms_radius: Real,
    /// Model point matched by each q in the last pass (u32::MAX = none).
    corr: Vec<u32>,
    /// The last pass's search results, per q.
    found: Vec<Nearest>,
    /// What the searches of the passes over this frame's q left ([`Memo`]), per q.
    memo: Vec<Memo>,
    /// Time since the frame before (s): scales the motion prior ([`Icp::set_frame_interval`]).
    frame_interval_s: Real,
}

/// The frame interval assumed until one is set (s): the D435 at 30 fps.
const DEFAULT_FRAME_INTERVAL_S: Real = 1.0 / 30.0;

impl Icp {
    /// Builds the model index over P (`points`, with `normals` for point-to-plane and the
    /// health matrix) and sizes the per-frame buffers.
    pub fn new(cfg: &IcpConfig, points: &[Point], normals: &[Vector]) -> Result<Self, Error> {
        cfg.validate()?;
        if normals.len() != points.len() {
            return Err(Error::InputSize {
                what: "model normals",
                got: normals.len(),
                expected: points.len(),
            });
        }
        if !points.iter().all(crate::cloud::is_finite) {
            return Err(Error::NonFinite { what: "model point" });
        }
        let index = ModelIndex::build(&cfg.index, points)?;
        let n = points.len() as Real;
        let centroid = Point::from(points.iter().fold(Vector::zeros(), |a, p| a + p.coords) / n);
        let rms_radius =
            (points.iter().map(|p| (p - centroid).norm_squared()).sum::<Real>() / n).sqrt().max(1e-6);
        Ok(Self {
            cfg: *cfg,
            index,
            p: points.to_vec(),
            normals: normals.to_vec(),
            centroid,
            rms_radius,
            corr: Vec::with_capacity(cfg.max_points),
            found: Vec::with_capacity(cfg.max_points),
            memo: Vec::with_capacity(cfg.max_points),
            frame_interval_s: DEFAULT_FRAME_INTERVAL_S,
        })
    }

    /// The time between the frame the warm start came from and the next one (s): the motion
    /// prior lets the pose move by its rates times this.
    pub fn set_frame_interval(&mut self, dt_s: Real) {
        self.frame_interval_s = dt_s;
    }

    /// The configuration in use.
    pub fn config(&self) -> &IcpConfig {
        &self.cfg
    }

    /// The model index (for its build report).
    pub fn index(&self) -> &ModelIndex {
        &self.index
    }

    /// The model cloud P (model camera frame), as given to [`Icp::new`].
    pub fn model_points(&self) -> &[Point] {
        &self.p
    }

    /// P's normals, one per model point.
    pub fn model_normals(&self) -> &[Vector] {
        &self.normals
    }

    /// Aligns P to `q` starting from `init` (the previous frame's T for tracking).
    pub fn step(
        &mut self,
        q: &[Point],
        init: &Isometry3<Real>,
        clock: &dyn Clock,
    ) -> Result<IcpReport, Error> {
        if q.len() > self.cfg.max_points {
            return Err(Error::Capacity {
                what: "ICP target points (icp.max_points)",
                got: q.len(),
                capacity: self.cfg.max_points,
            });
        }
        if !init.translation.vector.iter().chain(init.rotation.coords.iter()).all(|x| x.is_finite()) {
            return Err(Error::NonFinite { what: "ICP initial transform" });
        }
        let (mut t_assoc, mut t_solve) = (0u64, 0u64);
        let mut t = *init;
        let c0 = clock.now_ns();
        let mut pass = self.associate(q, &t, false);
        t_assoc += clock.now_ns().saturating_sub(c0);
        let (mut iterations, mut converged) = (0, false);
        let (mut last_step_m, mut last_step_rad) = (0.0, 0.0);
        while iterations < self.cfg.max_iterations && pass.inliers >= self.cfg.min_correspondences {
            let c1 = clock.now_ns();
            let next = match self.cfg.objective {
                Objective::PointToPoint => rigid_from_sums(&pass.pairs),
                Objective::PointToPlane => {
                    let c = t * self.centroid;
                    let mut sums = pass.plane;
                    if self.cfg.prior.enabled() {
                        let e = prior::offset(&t, init, &c);
                        let sigma = self.cfg.prior.per_frame(self.frame_interval_s);
                        prior::add_prior(&mut sums, sigma, rmse(&pass).powi(2), &e);
                    }
                    sums.step(&t, &c)
                }
            };
            t_solve += clock.now_ns().saturating_sub(c1);
            let Some(next) = next else { break };
            iterations += 1;
            let (prev_fit, prev_rmse) = (fitness(&pass), rmse(&pass));
            let delta = next * t.inverse();
            let c = t * self.centroid;
            last_step_rad = delta.rotation.angle();
            last_step_m = (delta * c - c).norm() + last_step_rad * self.rms_radius;
            t = next;
            let c2 = clock.now_ns();
            pass = self.associate(q, &t, true);
            t_assoc += clock.now_ns().saturating_sub(c2);
            let small_change = (fitness(&pass) - prev_fit).abs() < self.cfg.relative_fitness
                && (rmse(&pass) - prev_rmse).abs() < self.cfg.relative_rmse;
            let small_motion = delta.rotation.angle() < self.cfg.delta_rotation_rad
                && delta.translation.vector.norm() < self.cfg.delta_translation_m;
            if small_change || small_motion {
                converged = true;
                break;
            }
        }
        let c3 = clock.now_ns();
        let (min_eig, covariance) = self.constraint(q, &t, pass.inliers, rmse(&pass));
        t_solve += clock.now_ns().saturating_sub(c3);
        let dev = orthonormality_error(&t);
        if !t.translation.vector.iter().chain(t.rotation.coords.iter()).all(|x| x.is_finite()) {
            return Err(Error::NonFinite { what: "ICP result transform" });
        }
        if dev.is_nan() || dev >= 1e-9 {
            return Err(Error::NotRigid { what: "ICP result transform", deviation: dev });
        }
        Ok(IcpReport {
            transform: t,
            fitness: fitness(&pass),
            fitness_open3d: if self.p.is_empty() { 0.0 } else { pass.inliers as Real / self.p.len() as Real },
            inlier_rmse: rmse(&pass),
            inliers: pass.inliers,
            q_points: pass.finite,
            non_finite: q.len() - pass.finite,
            iterations,
            converged,
            last_step_m,
            last_step_rad,
            min_eigenvalue: min_eig,
            covariance,
            pivot: t * self.centroid,
            time_associate_ns: t_assoc,
            time_solve_ns: t_solve,
        })
    }

    /// One correspondence pass at T: sums for the next solve, inlier count and error. `hinted`:
    /// the last pass was over the same `q`, its searches' memos apply.
    fn associate(&mut self, q: &[Point], t: &Isometry3<Real>, hinted: bool) -> Pass {
        let inv = t.inverse();
        let oq = t * self.centroid;
        let mut pass = Pass {
            pairs: PairSums::new(self.centroid.coords, oq.coords),
            plane: PlaneSums::default(),
            inliers: 0,
            sse: 0.0,
            finite: 0,
        };
        let plane = self.cfg.objective == Objective::PointToPlane;
        // Rotation matrices once per pass: a quaternion rotation per point costs twice as much.
        let (ri, ti) = (inv.rotation.to_rotation_matrix().into_inner(), inv.translation.vector);
        let tau2 = self.cfg.index.max_distance_m * self.cfg.index.max_distance_m;
        let x_of = |qi: &Point| crate::cloud::is_finite(qi).then(|| Point::from(ri * qi.coords + ti));
        // The index hands back the model point's stored position (single precision, 6e-8 m at
        // 1 m): no second access into P. All of Q's queries first (they overlap in memory).
        self.index.nearest_batch(q.iter().map(x_of), &mut self.memo, hinted, &mut self.found);
        self.corr.clear();
        for (qi, f) in q.iter().zip(&self.found) {
            if !crate::cloud::is_finite(qi) {
                self.corr.push(u32::MAX);
                continue;
            }
            pass.finite += 1;
            let Some((j, p, d2)) = f.get() else {
                self.corr.push(u32::MAX);
                continue;
            };
            if d2 > tau2 {
                self.corr.push(u32::MAX);
                continue;
            }
            self.corr.push(j);
            pass.inliers += 1;
            pass.sse += d2;
            if plane {
                let y = t * p;
                let n = t.rotation * self.normals[j as usize];
                let w = weight(&self.cfg.kernel, (y - qi).dot(&n));
                pass.plane.add(&y, &n, qi, &oq, w);
            } else {
                let w = weight(&self.cfg.kernel, d2.sqrt());
                pass.pairs.add(&p, qi, w);
            }
        }
        pass
    }

    /// Smallest eigenvalue of Σ J̃ J̃ᵀ / N_K over the last pass's pairs, J̃ = [(y − c) × n / L; n],
    /// and the covariance of T they give with the residual RMS `rmse_m` (covariance.rs).
    fn constraint(
        &self,
        q: &[Point],
        t: &Isometry3<Real>,
        inliers: usize,
        rmse_m: Real,
    ) -> (Real, Option<Matrix6<Real>>) {
        if inliers == 0 {
            return (0.0, None);
        }
        let c = t * self.centroid;
        let mut h = Matrix6::<Real>::zeros();
        for (qi, &j) in q.iter().zip(&self.corr) {
            if j == u32::MAX || !crate::cloud::is_finite(qi) {
                continue;
            }
            let y = t * self.p[j as usize];
            let n = t.rotation * self.normals[j as usize];
            let mut jr = jacobian(&y, &c, &n);
            for k in 0..3 {
                jr[k] /= self.rms_radius;
            }
            // J̃ J̃ᵀ is symmetric to the bit (each product is commutative): its lower triangle
            // accumulated (each entry (1·j_c)·j_r, the multiplication by one exact), the upper
            // copied from it.
            h.syger(1.0, &jr, &jr, 1.0);
        }
        h.fill_upper_triangle_with_lower_triangle();
        (min_eigenvalue(&(h / inliers as Real)), covariance::pose_covariance(&h, rmse_m, self.rms_radius))
    }
}

fn fitness(p: &Pass) -> Real {
    if p.finite == 0 { 0.0 } else { p.inliers as Real / p.finite as Real }
}

fn rmse(p: &Pass) -> Real {
    if p.inliers == 0 { 0.0 } else { (p.sse / p.inliers as Real).sqrt() }
}
