//! The one-time model pipeline (paper Section II-C) as one object whose stages the caller runs
//! in order: P (voxel) → normals → Ball-Pivoting mesh → stroke path and contact poses.
//!
//! rt_core reads no clock, so stages are separate calls: the daemon times each one. Every
//! buffer, for every stage, is sized in [`ModelBuilder::new`] from [`ModelConfig`].

use crate::bpa::{BallPivoting, BpaConfig, BpaReport};
use crate::cloud::PointCloud;
use crate::dijkstra::{Dijkstra, DijkstraReport};
use crate::error::{Error, check_range};
use crate::graph::{Components, GraphReport, MeshGraph};
use crate::grid_index::GridIndex;
use crate::hand_pose::{ContactConfig, ContactPose, contact_poses};
use crate::mesh::TriMesh;
use crate::normals::{NormalConfig, NormalEstimator, NormalReport, NormalStatus};
use crate::path::{PathBuilder, PathConfig, PathReport, PathSample};
use crate::stroke_ends::{StrokeEnds, choose_ends};
use crate::voxel::{VoxelConfig, VoxelGrid, VoxelReport};
use crate::{Point, Real, Vector};

/// Column edge of the normals' neighbour grid, in voxels: measured fastest for kNN-30 and the
/// 2 cm hybrid search on the bench back at 5 and 10 mm (1: +10 %, 1.5: +5 %).
const GRID_CELL_VOXELS: Real = 2.0;

/// Everything the model pipeline needs, validated as a whole.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelConfig {
    /// Capacity for the raw (masked, deprojected) cloud.
    pub max_input_points: usize,
    /// Capacity for P after downsampling.
    pub max_model_points: usize,
    /// Voxel downsampling.
    pub voxel: VoxelConfig,
    /// Normal estimation.
    pub normals: NormalConfig,
    /// Ball-Pivoting.
    pub bpa: BpaConfig,
    /// Choice of S and G.
    pub ends: StrokeEnds,
    /// Path sampling.
    pub path: PathConfig,
    /// Ball contact geometry.
    pub contact: ContactConfig,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            max_input_points: 848 * 480,
            max_model_points: 60_000,
            voxel: VoxelConfig { voxel_size: 0.005 },
            normals: NormalConfig::default(),
            bpa: BpaConfig::for_voxel(0.005),
            ends: StrokeEnds::default(),
            path: PathConfig::default(),
            contact: ContactConfig::default(),
        }
    }
}

impl ModelConfig {
    /// Validates every section, naming the first bad key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("model.max_input_points", self.max_input_points as f64, 1.0, 1e7, "1..=10000000")?;
        check_range("model.max_model_points", self.max_model_points as f64, 1.0, 1e6, "1..=1000000")?;
        self.voxel.validate()?;
        self.normals.validate()?;
        self.bpa.validate()?;
        self.ends.validate()?;
        self.path.validate()?;
        self.contact.validate()
    }
}

/// The model: P, its normals, the mesh, the stroke path and the contact poses along it.
#[derive(Debug, Clone)]
pub struct Model {
    /// The initial cloud P (voxel centroids).
    pub points: PointCloud,
    /// Unit normals of P (zero where flagged).
    pub normals: Vec<Vector>,
    /// Whether each normal is valid.
    pub status: Vec<NormalStatus>,
    /// Ball-Pivoting mesh over P.
    pub mesh: TriMesh,
    /// Start vertex S and goal vertex G.
    pub ends: (u32, u32),
    /// Dijkstra vertex chain from S to G.
    pub chain: Vec<u32>,
    /// The resampled, smoothed stroke path.
    pub path: Vec<PathSample>,
    /// The ball's contact pose at every path sample.
    pub poses: Vec<ContactPose>,
}

/// Report of the path stage.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StrokeReport {
    /// Mesh graph size.
    pub graph: GraphReport,
    /// Connected components with at least one edge.
    pub components: usize,
    /// The Dijkstra search.
    pub dijkstra: DijkstraReport,
    /// Resampling and smoothing.
    pub path: PathReport,
}

/// Holds the working buffers of every stage.
#[derive(Debug)]
pub struct ModelBuilder {
    cfg: ModelConfig,
    voxel: VoxelGrid,
    grid: GridIndex,
    normals: NormalEstimator,
    valid: Vec<bool>,
    bpa: BallPivoting,
    graph: MeshGraph,
    components: Components,
    xs: Vec<Real>,
    dijkstra: Dijkstra,
    path: PathBuilder,
}

impl ModelBuilder {
    /// Validates `cfg` and sizes every buffer; returns the builder and an empty model to fill.
    pub fn new(cfg: &ModelConfig) -> Result<(Self, Model), Error> {
        cfg.validate()?;
        let n = cfg.max_model_points;
        let max_tri = cfg.bpa.triangles_per_point * n;
        let b = Self {
            cfg: cfg.clone(),
            voxel: VoxelGrid::new(&cfg.voxel, cfg.max_input_points)?,
            grid: GridIndex::new(n),
            normals: NormalEstimator::new(&cfg.normals)?,
            valid: Vec::with_capacity(n),
            bpa: BallPivoting::new(&cfg.bpa, n)?,
            graph: MeshGraph::new(n, max_tri),
            components: Components::new(n),
            xs: Vec::with_capacity(n),
            dijkstra: Dijkstra::new(n, 6 * max_tri),
            path: PathBuilder::new(&cfg.path)?,
        };
        let model = Model {
            points: PointCloud::with_capacity(n),
            normals: Vec::with_capacity(n),
            status: Vec::with_capacity(n),
            mesh: TriMesh::with_capacity(max_tri),
            ends: (0, 0),
            chain: Vec::with_capacity(n),
            path: Vec::with_capacity(cfg.path.max_samples),
            poses: Vec::with_capacity(cfg.path.max_samples),
        };
        Ok((b, model))
    }

    /// The configuration in use.
    pub fn config(&self) -> &ModelConfig {
        &self.cfg
    }

    /// Stage 1: P = voxel centroids of the raw cloud.
    pub fn voxelize(&mut self, raw: &[Point], model: &mut Model) -> Result<VoxelReport, Error> {
        let rep = self.voxel.step(raw, &mut model.points)?;
        if model.points.is_empty() {
            return Err(Error::Empty { what: "model cloud P" });
        }
        Ok(rep)
    }

    /// Stage 1 for input that already is P (a downsampled cloud from a file).
    pub fn set_points(&mut self, points: &[Point], model: &mut Model) -> Result<(), Error> {
        if points.len() > model.points.capacity() {
            return Err(Error::Capacity {
                what: "model points",
                got: points.len(),
                capacity: model.points.capacity(),
            });
        }
        if !points.iter().all(crate::cloud::is_finite) {
            return Err(Error::NonFinite { what: "model point" });
        }
        if points.is_empty() {
            return Err(Error::Empty { what: "model cloud P" });
        }
        model.points.clear();
        for p in points {
            let _ = model.points.push(*p);
        }
        Ok(())
    }

    /// Stage 2: PCA normals of P, oriented toward the camera.
    ///
    /// Neighbours come from the column grid (exact, the kd-tree's sets, ~4× faster on P); any
    /// [`crate::kdtree::NeighbourIndex`] works with [`NormalEstimator::step`] for other callers.
    pub fn estimate_normals(&mut self, model: &mut Model) -> Result<NormalReport, Error> {
        let pts = model.points.points();
        self.grid.build(pts, GRID_CELL_VOXELS * self.cfg.voxel.voxel_size)?;
        model.normals.clear();
        model.normals.resize(pts.len(), Vector::zeros());
        model.status.clear();
        model.status.resize(pts.len(), NormalStatus::Ok);
        self.normals.step(pts, &self.grid, &mut model.normals, &mut model.status)
    }

    /// Stage 3: the Ball-Pivoting mesh over the points with valid normals.
    pub fn mesh(&mut self, model: &mut Model) -> Result<BpaReport, Error> {
        self.valid.clear();
        self.valid.extend(model.status.iter().map(|s| *s == NormalStatus::Ok));
        let rep = self.bpa.step(model.points.points(), &model.normals, &self.valid, &mut model.mesh)?;
        if model.mesh.is_empty() {
            return Err(Error::Empty { what: "Ball-Pivoting mesh (no triangle)" });
        }
        Ok(rep)
    }

    /// Stage 4: graph, S and G, Dijkstra, resampled path and contact poses.
    pub fn stroke(&mut self, model: &mut Model) -> Result<StrokeReport, Error> {
        let pts = model.points.points();
        let graph = self.graph.build(pts, &model.mesh)?;
        let (s, g) = choose_ends(&self.cfg.ends, pts, &self.graph, &mut self.components, &mut self.xs)?;
        let components = self.components.size.len();
        model.ends = (s, g);
        let dijkstra = self.dijkstra.run(&self.graph, s, g, &mut model.chain)?;
        let path = self.path.build(pts, &model.normals, &model.chain, &mut model.path)?;
        contact_poses(&model.path, &self.cfg.contact, &mut model.poses)?;
        Ok(StrokeReport { graph, components, dijkstra, path })
    }
}
